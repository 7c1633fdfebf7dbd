"""Where the camera is in the arm's frame, and where the marker sits on the tool, from views of the
marker at known tool positions: the corners' pixels fitted (not the per-view poses, whose depth is
poor), with the uncertainty of what was fitted.

The marker's frame to the base frame at view i is Rz(heading_i) M + (tool_i), M the marker's fixed
pose on the tool (its rotation and its offset from the tool point, in the tool's frame: x forward,
along the arm's reach, z up), ``heading_i`` the tool's heading about the vertical (the base angle,
plus the wrist's turn where the marker turns with it). Unknowns: the camera's pose (6) and M (5).

The tool turns about the vertical only: raising the marker on its holder and the camera by the same
height changes no picture. The marker's height above the tool point is therefore measured (a
ruler, to half a millimetre) and given, not fitted; the height error goes one for one into the
camera's height (and so into every table point a pixel is taken to)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from swiftpro_ros.camera.detection import CORNER_NOISE_PX, Detection
from swiftpro_ros.camera.marker import MarkerSpec
from swiftpro_ros.camera.pinhole import Intrinsics, about_z, apply, inverse, project, rotation_from_vector, transform
from swiftpro_ros.errors import SwiftproError

MIN_VIEWS = 6
AGREEING_PX = 1.0  # corners' rms beyond which the views cannot be of one camera standing still


class HandEyeError(SwiftproError, ValueError):
    """The views cannot give the camera's pose (the message says why, and what to do)."""


@dataclass(frozen=True)
class View:
    tool_mm: np.ndarray  # (3,) the tool point in the base frame, as the arm's model gives it
    heading_rad: float
    detection: Detection | None  # None: the marker was not found in this view's picture


@dataclass(frozen=True)
class HandEye:
    camera_to_base: np.ndarray  # 4x4, the optical frame to the base frame, mm
    marker_on_tool: np.ndarray  # 4x4, the marker's frame to the tool's, mm
    # 11x11 over (camera x, y, z mm; camera rotation about the base's x, y, z, rad; the marker's
    # offset x, y in the tool's frame, mm; its rotation about the tool's x, y, z, rad)
    covariance: np.ndarray
    residual_px: float  # the corners' rms against the fit
    views_used: int

    @property
    def camera_sigma_mm(self) -> np.ndarray:
        return np.sqrt(np.diag(self.covariance)[:3])

    @property
    def camera_sigma_deg(self) -> np.ndarray:
        return np.degrees(np.sqrt(np.diag(self.covariance)[3:6]))


UNKNOWNS = 11


def _poses(x: np.ndarray, start: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(camera to base, marker on tool) from the 11 unknowns: small changes to ``start``'s, the
    rotations multiplied on the left (about the base's axes, about the tool's)."""
    camera, marker = start
    camera_to_base = transform(rotation_from_vector(x[3:6]) @ camera[:3, :3], camera[:3, 3] + x[0:3])
    marker_on_tool = transform(rotation_from_vector(x[8:11]) @ marker[:3, :3], marker[:3, 3] + [x[6], x[7], 0.0])
    return camera_to_base, marker_on_tool


def tool_frame(tool_mm: np.ndarray, heading_rad: float) -> np.ndarray:
    """The tool's frame to the base frame: at the tool point, x along the heading, z up."""
    return transform(about_z(heading_rad), tool_mm)


def _start(views: list[View], marker_height_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """The camera from the per-view positions against the tool points (Kabsch: the marker's offset,
    some centimetres, left for the fit), the marker's rotation from the first view."""
    seen = np.array([v.detection.marker_in_camera[:3, 3] for v in views if v.detection is not None])
    tools = np.array([v.tool_mm for v in views])
    seen_mid, tools_mid = seen.mean(axis=0), tools.mean(axis=0)
    u, _, vt = np.linalg.svd((seen - seen_mid).T @ (tools - tools_mid))
    rotation = (u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt).T
    camera_to_base = transform(rotation, tools_mid - rotation @ seen_mid)
    first = views[0]
    assert first.detection is not None  # the caller keeps only views with a detection
    marker_in_base = camera_to_base @ first.detection.marker_in_camera
    marker_on_tool = inverse(tool_frame(first.tool_mm, first.heading_rad)) @ marker_in_base
    return camera_to_base, transform(marker_on_tool[:3, :3], np.array([0.0, 0.0, marker_height_mm]))


def fit_hand_eye(views: list[View], intrinsics: Intrinsics, spec: MarkerSpec,
                 marker_height_mm: float) -> HandEye:
    """The camera's pose and the marker's on the tool (its centre ``marker_height_mm`` above the
    tool point: below, negative), by least squares on every corner seen; ``HandEyeError`` when the
    views cannot give them."""
    seen = [v for v in views if v.detection is not None]
    if not seen:
        raise HandEyeError(f"the marker ({spec.dictionary} id {spec.marker_id}) was found in none of the "
                           f"{len(views)} pictures: is it in view, facing the camera, and the one printed?")
    if len(seen) < MIN_VIEWS:
        raise HandEyeError(f"the marker was found in {len(seen)} of {len(views)} pictures: at least {MIN_VIEWS} "
                           "views, spread over the working volume, are needed")
    corners = np.concatenate([v.detection.corners_px for v in seen if v.detection is not None])
    start = _start(seen, marker_height_mm)
    objects = spec.corners_mm()

    def residual(x: np.ndarray) -> np.ndarray:
        camera_to_base, marker_on_tool = _poses(x, start)
        base_to_camera = inverse(camera_to_base)
        predicted = np.concatenate([
            project(intrinsics, base_to_camera, apply(tool_frame(v.tool_mm, v.heading_rad) @ marker_on_tool, objects))
            for v in seen])
        return np.nan_to_num((predicted - corners).ravel(), nan=1e4) / CORNER_NOISE_PX

    solution = least_squares(residual, np.zeros(UNKNOWNS), x_scale="jac", method="lm", xtol=1e-12, ftol=1e-12)
    camera_to_base, marker_on_tool = _poses(solution.x, start)
    scaled = solution.fun * CORNER_NOISE_PX
    rms = float(np.sqrt(np.mean(scaled ** 2)))
    if rms > AGREEING_PX:
        raise HandEyeError(f"the views do not agree with one camera standing still: the corners are {rms:.1f} px "
                           f"rms off the fit (a sharp view: {CORNER_NOISE_PX} px). Did the camera move, or the "
                           "marker on its holder? Start the views again")
    jacobian = solution.jac * CORNER_NOISE_PX  # pixels per unit of the unknowns
    dof = max(len(scaled) - UNKNOWNS, 1)
    sigma2 = max(CORNER_NOISE_PX ** 2, float(np.sum(scaled ** 2)) / dof)
    covariance = sigma2 * np.linalg.pinv(jacobian.T @ jacobian)
    return HandEye(camera_to_base, marker_on_tool, covariance, rms, len(seen))
