"""URDF joint positions (Joint1..Joint9, radians) of solved poses, for /joint_states and the URDF.

Joint frames are those of ``urdf/swiftpro.urdf.xacro``: Joint1 turns the base about z (0 at B = 90,
the arm pointing along +x); every other joint turns about -y, so a positive value lifts its link.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swiftpro_ros.kinematics.geometry import CRANK_ZERO_DEG, Geometry
from swiftpro_ros.kinematics.vector_loop import DEG, LoopSolution

JOINT_NAMES = ("Joint1", "Joint2", "Joint3", "Joint4", "Joint5", "Joint6", "Joint7", "Joint8", "Joint9")
# What each joint is: the table in docs/kinematics.md.


def joint_positions(geometry: Geometry, solution: LoopSolution, base_deg: ArrayLike,
                    left_deg: ArrayLike, right_deg: ArrayLike) -> NDArray[np.float64]:
    """(N, 9) joint positions in radians, in the order of ``JOINT_NAMES``."""

    base, left, right = (np.atleast_1d(np.asarray(a, dtype=np.float64))
                         for a in np.broadcast_arrays(base_deg, left_deg, right_deg))
    d = solution.dependent
    theta_l = (left + geometry["left_offset_deg"]) * DEG
    theta_c = (CRANK_ZERO_DEG - right - geometry["right_offset_deg"]) * DEG
    joints = np.stack([
        (base + geometry["base_offset_deg"] - 90.0) * DEG,
        theta_l,
        d["upper_arm"] - theta_l,
        d["effector_tilt"] - d["upper_arm"],
        theta_c,
        d["connecting_rod"] - theta_c,
        d["rear_rod"],
        d["plate"] - theta_l,
        d["front_rod"] - d["plate"],
    ], axis=1)
    # Same physical angle, smallest representation: keeps RViz sliders and joint limits sane.
    return np.arctan2(np.sin(joints), np.cos(joints))
