"""The physical truth of a simulated arm: a geometry that differs from nominal like a real one does."""
from __future__ import annotations

import numpy as np

from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.geometry import NAMES, Geometry, kind_of

# One standard deviation of the manufacturing deviation per kind of parameter: a few tenths of a mm
# on lengths, fractions of a degree on angles (clipped at 3 sigma).
LENGTH_SIGMA_MM = 0.2
AXIS_OFFSET_SIGMA_MM = 0.25  # where the right motor's axis and the levelling pivots really are
ANGLE_SIGMA_DEG = 0.25
TOOL_SIGMA_MM = 0.25


_SIGMA_OF_KIND = {"angle": ANGLE_SIGMA_DEG, "tool": TOOL_SIGMA_MM, "axis": AXIS_OFFSET_SIGMA_MM,
                  "length": LENGTH_SIGMA_MM}
SIGMAS = np.array([_SIGMA_OF_KIND[kind_of(name)] for name in NAMES])


def perturbed_geometry(seed: int, mode: Mode = Mode.NORMAL, scale: float = 1.0) -> Geometry:
    """A realistic manufactured arm: every parameter off nominal by a clipped normal deviation.

    The four-bars stop being parallelograms (their links get independent errors), so the upper
    arm's angle and the effector's tilt depart from what the firmware assumes.
    """
    rng = np.random.default_rng(seed)
    deviation = np.clip(rng.standard_normal(len(NAMES)), -3.0, 3.0) * SIGMAS * scale
    return Geometry(Geometry.nominal(mode).values + deviation)
