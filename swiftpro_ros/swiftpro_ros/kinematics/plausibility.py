"""Whether a geometry can be this arm: within the mechanism's physical tolerances of nominal, and
able to close its loops wherever the firmware lets the arm go (to ``vector_loop.TOGGLE_SLACK_MM``).
A calibration that is not (radians read as degrees, a fit that ran away) is refused before anything
uses it."""
from __future__ import annotations

import numpy as np

from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.corrections import NONE, Corrections
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.geometry import NAMES, Geometry, kind_of

# How far from nominal a real Swift Pro's parameter can be: ten times and more the manufacturing
# deviations the simulator draws (a few tenths of a mm, a quarter degree), and room for the user's
# own tool on the effector.
LENGTH_TOLERANCE_MM = 8.0
ANGLE_TOLERANCE_DEG = 10.0
TOOL_TOLERANCE_MM = 60.0
# A non-geometric correction (encoder harmonic, compliance, tilt) of a real arm is a few tenths of
# a degree; ten times that is a fit gone wrong.
CORRECTION_TOLERANCE_DEG = 3.0


_TOLERANCE_OF_KIND = {"angle": ANGLE_TOLERANCE_DEG, "tool": TOOL_TOLERANCE_MM, "axis": LENGTH_TOLERANCE_MM,
                      "length": LENGTH_TOLERANCE_MM}


def tolerance(name: str) -> float:
    """The largest plausible deviation from nominal, in the units of the name."""
    return _TOLERANCE_OF_KIND[kind_of(name)]


def workspace_poses(step_deg: float = 6.0) -> np.ndarray:
    """(N, 3) drive angles on a grid over everything the firmware lets the arm reach (the base at
    its centre: the base angle does not change the planar loops)."""
    left, right = np.meshgrid(np.arange(0.0, firmware.LEFT_MAX_DEG + 1e-9, step_deg),
                              np.arange(0.0, firmware.RIGHT_MAX_DEG + 1e-9, step_deg), indexing="ij")
    base = np.full(left.size, 90.0)
    poses = np.stack([base, left.ravel(), right.ravel()], axis=1)
    return poses[firmware.joint_reach(*poses.T) == firmware.Reach.OK]


def problems(geometry: Geometry, mode: Mode = Mode.NORMAL, corrections: Corrections = NONE,
             toggle_slack_mm: float = vector_loop.TOGGLE_SLACK_MM) -> list[str]:
    """Why ``geometry`` with ``corrections`` cannot be this arm (empty: it can). A calibrated model
    may extrapolate ``toggle_slack_mm`` past a toggle; a real arm (a drawn truth) 0: it would jam."""
    nominal = Geometry.nominal(mode)
    found = [f"{name} = {value:.3f} deg is beyond the {CORRECTION_TOLERANCE_DEG:g} deg a real arm's correction is "
             f"within" for name, value in corrections.values.items() if abs(value) > CORRECTION_TOLERANCE_DEG]
    for name, value, reference in zip(NAMES, geometry.values, nominal.values):
        if abs(value - reference) > tolerance(name):
            found.append(f"{name} = {value:.3f} is {value - reference:+.3f} from nominal {reference:.3f} "
                         f"(a real arm is within {tolerance(name):g})")
    if found:
        return found
    poses = workspace_poses()
    try:
        base, left, right = corrections.joints(poses).T
        vector_loop.tool_point(geometry, base, left, right, toggle_slack_mm=toggle_slack_mm)
    except LoopClosureError as error:
        first = poses[error.poses[0]] if error.poses else poses[0]
        found.append(f"its loops cannot close at {len(error.poses)} of {len(poses)} reachable poses "
                     f"(first B {first[0]:.0f} L {first[1]:.0f} R {first[2]:.0f} deg): {error}")
    return found
