"""The identification problem: predicted tracker points from drive angles, and their Jacobian.

Unknowns: the 24 vector-loop parameters, and optionally the tracker's 6-DOF frame. A measured
point is p_tracker = R^T (p_robot - t); the rotation is updated multiplicatively (R <- R exp(dw)),
so its three unknowns are small rotations in degrees about the tracker's axes.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.geometry import NAMES, Geometry

TRACKER_NAMES = ("tracker_x_mm", "tracker_y_mm", "tracker_z_mm", "tracker_rx_deg", "tracker_ry_deg", "tracker_rz_deg")
DEG = np.pi / 180.0
MAX_CHUNK_POSES = 50_000  # bounds the memory of the tangents (about 25 kB per pose)
WORKERS = min(4, os.cpu_count() or 1)
_POOL = ThreadPoolExecutor(WORKERS, thread_name_prefix="calibration")


def skew(v: np.ndarray) -> np.ndarray:
    """(N, 3) vectors -> (N, 3, 3) matrices [v]x with [v]x w = v x w."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def rotation_from_vector(w_rad: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(w_rad))
    if angle < 1e-15:
        return np.eye(3)
    k = skew((w_rad / angle)[None])[0]
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def rotation_to_vector(rotation: np.ndarray) -> np.ndarray:
    angle = np.arccos(np.clip((np.trace(rotation) - 1) / 2, -1.0, 1.0))
    if angle < 1e-12:
        return np.zeros(3)
    axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]])
    return axis / (2 * np.sin(angle)) * angle


def kabsch(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t minimising |R source + t - target| (rows are points)."""
    cs, ct = source.mean(axis=0), target.mean(axis=0)
    u, _, vt = np.linalg.svd((source - cs).T @ (target - ct))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return rotation, ct - rotation @ cs


@dataclass(frozen=True)
class Estimate:
    """A geometry and the tracker's frame in the robot frame (identity when not identified)."""

    geometry: Geometry
    tracker_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    tracker_translation_mm: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def vector(self, with_tracker: bool) -> np.ndarray:
        """Values in the units of the names: the tracker rotation as a rotation vector in degrees."""
        values = self.geometry.values
        if not with_tracker:
            return values.copy()
        return np.concatenate([values, self.tracker_translation_mm,
                               np.degrees(rotation_to_vector(self.tracker_rotation))])


class Problem:
    """Residuals (predicted - measured, mm) and their Jacobian by every unknown, for a data set."""

    def __init__(self, data: PoseData, identify_tracker: bool = False) -> None:
        if data.points_mm is None:
            raise CalibrationError("calibration needs measured points (x_mm,y_mm,z_mm)")
        self.data = data
        self.identify_tracker = identify_tracker
        self.names: tuple[str, ...] = NAMES + (TRACKER_NAMES if identify_tracker else ())

    def predict(self, estimate: Estimate, data: PoseData | None = None, derivatives: bool = False):
        data = data or self.data
        angles = data.angles_deg
        chunk = min(MAX_CHUNK_POSES, max(2048, -(-len(angles) // WORKERS)))
        starts = range(0, len(angles), chunk)

        def solve(start: int):
            b, l, r = angles[start:start + chunk].T
            try:
                return vector_loop.solve(estimate.geometry, b, l, r, derivatives=derivatives)
            except LoopClosureError as error:
                pose = start + error.poses[0]
                raise CalibrationError(f"the model cannot close for pose {pose} (data row {pose + 2}): {error}") from None

        # Chunks bound the memory of the tangents; numpy releases the GIL, so threads use both cores.
        parts = list(_POOL.map(solve, starts)) if len(starts) > 1 else [solve(0)]
        tool = np.concatenate([p.tool for p in parts])
        rt = estimate.tracker_rotation.T
        points = (tool - estimate.tracker_translation_mm) @ rt.T
        if not derivatives:
            return points, None
        d_tool = np.concatenate([p.d_tool_d_params for p in parts]) if len(parts) > 1 else parts[0].d_tool_d_params
        jac = np.einsum("ij,njk->nik", rt, d_tool) if self.identify_tracker else d_tool
        if self.identify_tracker:
            d_translation = np.broadcast_to(-rt, (len(points), 3, 3))
            d_rotation = skew(points) * DEG
            jac = np.concatenate([jac, d_translation, d_rotation], axis=2)
        return points, jac

    def residuals(self, estimate: Estimate, derivatives: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """(N, 3) residuals and (N, 3, n_unknowns) Jacobian."""
        points, jac = self.predict(estimate, derivatives=derivatives)
        return points - self.data.points_mm, jac

    def step(self, estimate: Estimate, delta: np.ndarray) -> Estimate:
        """Apply an update given in the units of the names."""
        n = len(NAMES)
        geometry = Geometry(estimate.geometry.values + delta[:n])
        if not self.identify_tracker:
            return replace(estimate, geometry=geometry)
        rotation = estimate.tracker_rotation @ rotation_from_vector(delta[n + 3:n + 6] * DEG)
        return Estimate(geometry, rotation, estimate.tracker_translation_mm + delta[n:n + 3])

    def initial_estimate(self, geometry: Geometry | None = None) -> Estimate:
        """Nominal geometry; with tracker identification, the frame that best aligns the nominal model."""
        geometry = geometry or Geometry.nominal()
        if not self.identify_tracker:
            return Estimate(geometry)
        robot_points, _ = self.predict(Estimate(geometry))
        rotation, translation = kabsch(self.data.points_mm, robot_points)
        return Estimate(geometry, rotation, translation)
