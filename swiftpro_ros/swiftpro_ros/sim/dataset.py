"""Synthetic measurement sets from a simulated arm: exact drive angles, tracker points with noise.

What a recording of the simulator gives, minus the encoders' quantisation, for benchmarks and
tests of the calibration at scale.
"""
from __future__ import annotations

import numpy as np

from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim.tracker import DEFAULT_NOISE_MM, TrackerPose
from swiftpro_ros.sim.unmodelled import NONE, UnmodelledErrors


def measured_points(truth: Geometry, angles_deg: np.ndarray, noise_mm: float = DEFAULT_NOISE_MM,
                    seed: int = 0, tracker: TrackerPose | None = None,
                    errors: UnmodelledErrors = NONE) -> np.ndarray:
    """(N, 3) tracker measurements (mm, tracker frame) of the true tool point at each pose;
    ``angles_deg`` are what the encoders read (with ``errors``, not quite the joints' angles)."""
    readings = np.asarray(angles_deg, dtype=float)
    if errors.any:  # the encoders sit on the joints: backlash shows in their readings already
        points = errors.tool_points(truth, errors.joint_from_reading(readings))
    else:
        points = vector_loop.tool_point(truth, *readings.T)
    points = (tracker or TrackerPose()).to_tracker(points)
    return points + np.random.default_rng(seed).normal(0.0, noise_mm, points.shape)
