"""A simulated laser tracker: measures the simulated arm's true tool point in its own frame."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.sim.arm import SimulatedArm

DEFAULT_NOISE_MM = 0.02


def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation matrix from roll, pitch, yaw in radians (fixed axes x, y, z, as in REP 103 / URDF)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


@dataclass(frozen=True)
class TrackerPose:
    """The tracker's frame in the robot's frame: a point p_robot is R @ p_tracker + t."""

    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation_mm: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @classmethod
    def from_xyz_rpy(cls, xyz_mm: tuple[float, float, float], rpy_rad: tuple[float, float, float]) -> TrackerPose:
        return cls(rotation_rpy(*rpy_rad), np.asarray(xyz_mm, dtype=float))

    def to_tracker(self, points_robot_mm: np.ndarray) -> np.ndarray:
        return (np.asarray(points_robot_mm) - self.translation_mm) @ self.rotation


@dataclass(frozen=True)
class Measurement:
    time_s: float  # the arm's simulated time of the measurement
    point_mm: np.ndarray  # tool point in the tracker frame, mm


class LaserTracker:
    """Measures where the tool truly is, with Gaussian noise of ``noise_mm`` per axis."""

    def __init__(self, arm: SimulatedArm, pose: TrackerPose | None = None,
                 noise_mm: float = DEFAULT_NOISE_MM, seed: int | None = None) -> None:
        if noise_mm < 0:
            raise ValueError("tracker noise must not be negative")
        self.arm = arm
        self.pose = pose or TrackerPose()
        self.noise_mm = noise_mm
        self._rng = np.random.default_rng(seed)

    def measure(self) -> Measurement | None:
        """None while the true mechanism cannot close its loops at the joints' angles: the firmware
        checks only a move's end, so on the way the arm can pass poses where the rigid linkage of an
        imperfect arm would bind; the simulation has no point for the tool there."""
        try:
            truth = self.pose.to_tracker(self.arm.true_tool_point())
        except LoopClosureError:
            return None
        return Measurement(self.arm.now(), truth + self._rng.normal(0.0, self.noise_mm, 3))
