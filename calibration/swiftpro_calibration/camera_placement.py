"""What a calibrated camera gives: where it stands in the arm's frame, and where a pixel of its
picture lies on a surface of the calibration's setup (``camera_views.py`` fitted both)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from swiftpro_calibration.checking import CalibrationFrame
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.problem import rotation_from_vector
from swiftpro_calibration.setups import Setups

if TYPE_CHECKING:  # (OpenCV is loaded where pixels are used)
    from swiftpro_ros.camera.pinhole import Intrinsics

DEG = np.pi / 180.0


@dataclass(frozen=True)
class CameraPlacement:
    camera_to_base: np.ndarray  # 4x4: the optical frame to the model's (the firmware frame), mm
    sigma_position_mm: np.ndarray  # (3,) 1 sigma along the model's x, y, z, given the model
    sigma_rotation_deg: np.ndarray  # (3,) 1 sigma of a turn about the model's x, y, z
    setup: dict[str, float]  # the setup's fitted values (its surfaces' planes among them)
    setups: Setups  # what the surfaces file said of them (a surface above another)

    @classmethod
    def load(cls, calibration_file: str | Path, surfaces_file: str | Path | None = None) -> CameraPlacement:
        """``CalibrationError`` with the reason for a file that has no camera (not a calibration from views)."""
        frame = CalibrationFrame.load(calibration_file)
        try:
            block = (yaml.safe_load(Path(calibration_file).read_text()) or {}).get("camera")
        except (OSError, yaml.YAMLError, AttributeError) as error:
            raise CalibrationError(f"cannot read the calibration {calibration_file}: {error}") from None
        if not isinstance(block, dict):
            raise CalibrationError(f"{calibration_file} has no camera: calibrate from a camera's views "
                                   "(swiftpro collect with a camera plan, then swiftpro_calibrate fit)")
        try:
            pose = np.array(block["camera_to_base_mm"], dtype=float).reshape(4, 4)
            sigma_mm = np.array(block["sigma_position_mm"], dtype=float).reshape(3)
            sigma_deg = np.array(block["sigma_rotation_deg"], dtype=float).reshape(3)
        except (KeyError, TypeError, ValueError):
            raise CalibrationError(f"{calibration_file}: camera needs camera_to_base_mm (4x4), sigma_position_mm "
                                   "and sigma_rotation_deg") from None
        if not np.all(np.isfinite(pose)) or not np.allclose(pose[3], [0, 0, 0, 1]):
            raise CalibrationError(f"{calibration_file}: camera_to_base_mm is not a rigid motion")
        return cls(pose, sigma_mm, sigma_deg, frame.setup or {}, Setups.load(surfaces_file))

    def surface_plane(self, surface: str) -> tuple[np.ndarray, np.ndarray]:
        """A point on a fitted surface's plane and its unit normal (mm, the model's frame)."""
        try:
            slopes, height = self.setups.plane(surface, self.setup)
        except KeyError:
            known = sorted({n[:-len("_height_mm")] for n in self.setup if n.endswith("_height_mm")})
            raise CalibrationError(f"the calibration fitted no surface {surface!r} (it has: "
                                   f"{', '.join(known) or 'none'})") from None
        normal = np.array([-slopes[0], -slopes[1], 1.0]) / float(np.sqrt(1.0 + slopes @ slopes))
        return np.array([0.0, 0.0, height]), normal

    def point_on(self, intrinsics: Intrinsics, pixel: tuple[float, float], surface: str = "table",
                 tip_travel_mm: float = 0.0) -> tuple[np.ndarray, np.ndarray, float]:
        """For a pixel (u, v): the point the camera sees on the surface, where the tool goes to press
        it as a contact did (the fitted plane is the tip switch's, ``tip_travel_mm`` below the
        surface), both mm in the model's frame, and the seen point's 1-sigma across the surface
        from the camera pose's own (mm). ``CalibrationError`` for a ray that misses the surface."""
        from swiftpro_ros.camera.pinhole import pixel_on_plane

        switch, normal = self.surface_plane(surface)
        seen_plane = switch + tip_travel_mm * normal

        def seen_from(pose: np.ndarray) -> np.ndarray:
            return pixel_on_plane(intrinsics, pose, np.array([pixel], dtype=float), seen_plane, normal)[0]
        seen = seen_from(self.camera_to_base)
        if not np.all(np.isfinite(seen)):
            raise CalibrationError(f"the pixel ({pixel[0]:g}, {pixel[1]:g})'s ray does not meet {surface} in front "
                                   "of the camera")
        moved = []
        for k in range(6):  # the camera moved by one sigma of each of its six numbers
            pose = self.camera_to_base.copy()
            if k < 3:
                pose[k, 3] += self.sigma_position_mm[k]
            else:
                turn = np.zeros(3)
                turn[k - 3] = self.sigma_rotation_deg[k - 3] * DEG
                pose[:3, :3] = rotation_from_vector(turn) @ pose[:3, :3]
            moved.append(seen_from(pose) - seen)
        spread = np.array(moved)
        across = spread - np.outer(spread @ normal, normal)
        return seen, seen - tip_travel_mm * normal, float(np.sqrt(np.sum(across ** 2)))
