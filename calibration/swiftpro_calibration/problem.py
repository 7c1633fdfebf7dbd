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
MAX_CHUNK_POSES = 50_000  # bounds the memory of the derivatives (about 1 kB per pose)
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


class Jacobian:
    """d residual / d unknown for N poses, kept by axis: (3, n_unknowns, N), every row whole.

    Poses last is the layout the model's reverse-mode derivatives come in, and the normal matrix
    J^T W J is then three matrix products with no copy of the whole Jacobian.
    """

    def __init__(self, by_axis: np.ndarray) -> None:
        self.by_axis = by_axis

    @property
    def n_unknowns(self) -> int:
        return self.by_axis.shape[1]

    def select(self, columns: np.ndarray | None) -> Jacobian:
        """Only these unknowns (a copy, so the products below run on contiguous rows)."""
        return self if columns is None else Jacobian(self.by_axis[:, columns])

    def normal(self, weights: np.ndarray) -> np.ndarray:
        """J^T W J, W the per-pose weights."""
        return sum(axis @ (weights * axis).T for axis in self.by_axis)

    def gradient(self, weights: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """J^T W r for residuals (N, 3)."""
        return sum(axis @ (weights * r) for axis, r in zip(self.by_axis, residual.T))

    def matrix(self) -> np.ndarray:
        """The dense (3N, n_unknowns) Jacobian (rows: every pose's x, then y, then z)."""
        return self.by_axis.transpose(0, 2, 1).reshape(-1, self.n_unknowns)

    def per_pose(self) -> np.ndarray:
        """(N, 3, n_unknowns) view."""
        return self.by_axis.transpose(2, 0, 1)


class Problem:
    """Residuals (predicted - measured, mm) and their Jacobian by every unknown, for a data set."""

    def __init__(self, data: PoseData, identify_tracker: bool = False) -> None:
        if data.points_mm is None:
            raise CalibrationError("calibration needs measured points (x_mm,y_mm,z_mm)")
        self.data = data
        self.identify_tracker = identify_tracker
        self.names: tuple[str, ...] = NAMES + (TRACKER_NAMES if identify_tracker else ())

    def predict(self, estimate: Estimate, data: PoseData | None = None,
                derivatives: bool = False) -> tuple[np.ndarray, Jacobian | None]:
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

        # Chunks bound the memory of the derivatives; numpy releases the GIL, so threads use both cores.
        parts = list(_POOL.map(solve, starts)) if len(starts) > 1 else [solve(0)]
        tool = np.concatenate([p.tool for p in parts]) if len(parts) > 1 else parts[0].tool
        rt = estimate.tracker_rotation.T
        points = (tool - estimate.tracker_translation_mm) @ rt.T
        if not derivatives:
            return points, None
        n_params = len(NAMES)
        d_tool = (np.concatenate([p.d_tool_by_axis[:, :n_params] for p in parts], axis=2) if len(parts) > 1
                  else parts[0].d_tool_by_axis[:, :n_params])
        if not self.identify_tracker:
            return points, Jacobian(np.tensordot(rt, d_tool, axes=(1, 0)) if np.any(rt != np.eye(3)) else d_tool)
        by_axis = np.empty((3, len(self.names), len(points)))
        by_axis[:, :n_params] = np.tensordot(rt, d_tool, axes=(1, 0))
        by_axis[:, n_params:n_params + 3] = -rt[:, :, None]
        by_axis[:, n_params + 3:] = skew(points).transpose(1, 2, 0) * DEG
        return points, Jacobian(by_axis)

    def residuals(self, estimate: Estimate, derivatives: bool = False) -> tuple[np.ndarray, Jacobian | None]:
        """(N, 3) residuals and, when asked, their Jacobian."""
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
