"""Checking a calibration on the arm: each pose visited with the calibrated driver against what the
measuring device says there (``swiftpro check``).

- a tracked pose: the tool was sent to its target; the error is the tracker's point (in the arm's
  frame, through the calibration's tracker frame where it has one) less the target;
- a contact: the probe closed the tip switch; the error is the height of the model's tool point
  above the surface's plane (the calibration's fitted plane, else the surfaces file's ``z_mm``);
- a hole: the tip was seated; the error is the model's tool point less the hole's point on its
  fitted template placement.

No ROS here: the command feeds it the collection's rows and the driver's model.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from swiftpro_calibration.collecting import PlanRow
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.problem import rotation_from_vector
from swiftpro_calibration.setups import Setups

DEG = np.pi / 180.0


@dataclass(frozen=True)
class CheckedPose:
    row: int  # the plan row, from 0
    kind: str  # "point", "contact" or "hole"
    what: str  # the plan row in words
    error_mm: np.ndarray  # measured less expected: (3,) for points and holes, (1,) for a contact's height

    @property
    def size_mm(self) -> float:
        return float(np.linalg.norm(self.error_mm))

    def line(self) -> str:
        if self.kind == "contact":
            return f"  {self.what}: the tool {self.error_mm[0]:+.3f} mm above the surface"
        dx, dy, dz = self.error_mm
        return f"  {self.what}: off by {self.size_mm:.3f} mm (x {dx:+.3f}, y {dy:+.3f}, z {dz:+.3f})"


@dataclass(frozen=True)
class CalibrationFrame:
    """What a calibration file says of the setup around the arm: its tracker frame and fitted setup values."""

    tracker_rotation: np.ndarray | None = None  # p_arm = R p_tracker + t
    tracker_translation_mm: np.ndarray | None = None
    setup: dict[str, float] | None = None

    @classmethod
    def load(cls, path: str | Path | None) -> CalibrationFrame:
        if not path:
            return cls()
        try:
            document = yaml.safe_load(Path(path).read_text()) or {}
        except (OSError, yaml.YAMLError) as error:
            raise CalibrationError(f"cannot read the calibration {path}: {error}") from None
        frame = document.get("tracker_frame")
        rotation = translation = None
        if isinstance(frame, dict):
            try:
                rotation = rotation_from_vector(np.array(frame["rotation_vector_deg"], dtype=float) * DEG)
                translation = np.array(frame["translation_mm"], dtype=float).reshape(3)
            except (KeyError, TypeError, ValueError):
                raise CalibrationError(f"{path}: tracker_frame needs translation_mm and rotation_vector_deg") from None
        setup = document.get("setup")
        return cls(rotation, translation,
                   {str(k): float(v) for k, v in setup.items()} if isinstance(setup, dict) else None)

    def to_arm(self, tracker_mm: np.ndarray) -> np.ndarray:
        if self.tracker_rotation is None or self.tracker_translation_mm is None:
            return np.asarray(tracker_mm, dtype=float)
        return self.tracker_rotation @ np.asarray(tracker_mm, dtype=float) + self.tracker_translation_mm


def setup_values(setups: Setups, frame: CalibrationFrame) -> dict[str, float]:
    """The surfaces' and templates' values: the calibration's fitted ones, else a surface's ``z_mm``
    from the surfaces file as a level plane."""
    values: dict[str, float] = {}
    for name in setups.surfaces:
        spec = setups.surface(name)
        if spec.on is None and spec.z_mm is not None:
            values.update({f"{name}_height_mm": spec.z_mm, f"{name}_slope_x_deg": 0.0, f"{name}_slope_y_deg": 0.0})
    values.update(frame.setup or {})
    return values


def check_poses(rows: list[PlanRow], recorded: list[tuple[int, list[str]]],
                tool_point: Callable[[float, float, float], np.ndarray], frame: CalibrationFrame,
                setups: Setups | None) -> list[CheckedPose]:
    """Each recorded pose's error, in plan order. ``recorded``: a collection's rows (plan row, the
    cells after it in ``poses.csv``); ``tool_point``: the driver's model, from the reported angles."""
    values = setup_values(setups, frame) if setups is not None else {}
    checked = []
    for k, cells in sorted(recorded, key=lambda r: r[0]):
        row = rows[k]
        angles = np.array(cells[0:3], dtype=float)
        if row.kind == "point":
            error = frame.to_arm(np.array(cells[3:6], dtype=float)) - row.target_mm
        else:
            if setups is None:
                raise CalibrationError(f"{row.describe()}: contacts and holes are checked against their surfaces: "
                                       "give the surfaces file (--surfaces)")
            tool = np.ravel(tool_point(*angles))
            try:
                if row.kind == "contact":
                    slopes, height = setups.plane(row.surface, values)
                    above = tool[2] - (height + slopes @ tool[:2])
                    error = np.array([above / np.sqrt(1.0 + slopes @ slopes)])
                else:
                    error = tool - setups.hole(row.surface, row.template, np.array([row.grid_mm]), values)[0]
            except KeyError as missing:
                raise CalibrationError(f"{row.describe()}: neither the calibration nor the surfaces file gives "
                                       f"{missing.args[0]} (a surface's z_mm, or a calibration fitted with it)") \
                    from None
        checked.append(CheckedPose(k, row.kind, row.describe(), np.asarray(error, dtype=float)))
    return checked


def summary(checked: list[CheckedPose]) -> list[str]:
    """One line per kind: the RMS and the largest error."""
    names = {"point": "tracked poses (tracker point less target)", "contact": "contacts (height above the surface)",
             "hole": "holes (tool point less hole)"}
    lines = []
    for kind, name in names.items():
        sizes = np.array([c.size_mm for c in checked if c.kind == kind])
        if len(sizes):
            lines.append(f"{name}: RMS {rms_mm(checked, kind):.3f} mm, largest {sizes.max():.3f} mm ({len(sizes)})")
    return lines


def rms_mm(checked: list[CheckedPose], kind: str | None = None) -> float:
    """The RMS of the errors' sizes (of one kind); NaN for none."""
    sizes = np.array([c.size_mm for c in checked if kind is None or c.kind == kind])
    return float(np.sqrt(np.mean(sizes ** 2))) if len(sizes) else float("nan")
