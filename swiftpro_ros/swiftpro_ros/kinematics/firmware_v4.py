"""Firmware 4.10.0's kinematics and reach rule (SwiftProForArduino tag V4.10.0), vectorised over poses.

The arms, the angle convention (``P2200``: B base, 90 straight ahead; L lower arm up from
horizontal; R upper arm down from horizontal) and the frame are those of 3.2.0, so this module calls
``kinematics/firmware.py`` for the arm-plane geometry. What 4.x changes (``uarm_coord_convert.[ch]``,
``uarm_common.h``): the shoulder sits 0.8 mm higher (``Z_BASIC`` 107.4 against 3.2.0's
``MATH_L1`` 106.6), so the same angles give a tool point 0.8 mm higher; the joint limits differ
(``is_angle_legal``); there is no minimum radius, no endstop and no path rule; a point behind the
base (x < 0) has no base angle at all; and the per-mode tool offsets are 4.x's (pen: 43 mm high).
"""
from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Reach, ToolOffset

Array = NDArray[np.float64]

SHOULDER_HEIGHT_MM = 107.4  # uarm_coord_convert.h: Z_BASIC
Z_SHIFT_MM = SHOULDER_HEIGHT_MM - firmware.SHOULDER_HEIGHT_MM  # 4.x z minus 3.2.0 z for the same angles

# is_angle_legal's limits (uarm_coord_convert.h, Swift Pro branch), degrees.
LEFT_MIN_DEG, LEFT_MAX_DEG = -4.0, 135.6  # ARMA_MIN/MAX_ANGLE
RIGHT_MIN_DEG, RIGHT_MAX_DEG = -4.0, 119.9  # ARMB_MIN/MAX_ANGLE
ELBOW_INNER_MIN_DEG, ELBOW_INNER_MAX_DEG = 10.0, 151.0  # ARMA_ARMB_MIN/MAX_ANGLE, on 180 - L - R
BASE_MIN_DEG, BASE_MAX_DEG = 0.0, 180.0  # BASE_MIN/MAX_ANGLE -90..90, on the protocol's 0..180


class WorkMode(IntEnum):
    """4.x's work modes (``M2400 S<n>``, ``uarm_common.h:uarm_work_mode_e``); 0..3 are 3.2.0's."""

    NORMAL = 0
    LASER = 1
    PRINT_3D = 2
    PEN = 3
    STEPPER_FLAT = 4
    STEPPER_STANDARD = 5
    TOUCH_PEN = 6
    USER = 7  # offsets from EEPROM, set by M2410/M2411/M2413
    CLAW_JAW = 8
    STEERING_GEAR = 9
    CLAMP = 10
    TEST = 11  # M2400 reaches it only through the character ';' (which the line filter removes)


# uarm_common.h, Swift Pro branch: DEFAULT_<mode>_HEIGHT / _FRONT. USER has no default.
MODE_OFFSETS: dict[WorkMode, ToolOffset] = {
    WorkMode.NORMAL: ToolOffset(74.55, 56.65),
    WorkMode.LASER: ToolOffset(51.04, 64.4),
    WorkMode.PRINT_3D: ToolOffset(74.43, 56.5),
    WorkMode.PEN: ToolOffset(43.0, 69.5),  # 3.2.0: 74.43
    WorkMode.STEPPER_FLAT: ToolOffset(39.0, 76.5),
    WorkMode.STEPPER_STANDARD: ToolOffset(73.4, 76.0),
    WorkMode.TOUCH_PEN: ToolOffset(77.2, 54.5),
    WorkMode.CLAW_JAW: ToolOffset(0.0, 0.0),
    WorkMode.STEERING_GEAR: ToolOffset(74.55, 56.65),
    WorkMode.CLAMP: ToolOffset(74.55, 56.65),
    WorkMode.TEST: ToolOffset(25.49, 44.5),
}

Tool = int | ToolOffset  # a work mode (3.2.0's Mode values included) or explicit offsets

REACH_MESSAGES: dict[Reach, str] = {
    Reach.OK: "reachable",
    Reach.OUT_OF_REACH: "farther than the two arms can stretch (or too close to fold)",
    Reach.LEFT_LIMIT: f"left motor angle L outside {LEFT_MIN_DEG}..{LEFT_MAX_DEG} deg",
    Reach.RIGHT_LIMIT: f"right motor angle R outside {RIGHT_MIN_DEG}..{RIGHT_MAX_DEG} deg",
    Reach.LEFT_PLUS_RIGHT: f"180 - L - R below {ELBOW_INNER_MIN_DEG} deg (arms stretched too far)",
    Reach.ELBOW_INNER: f"180 - L - R above {ELBOW_INNER_MAX_DEG} deg (arms folded too far)",
    Reach.BASE_LIMIT: f"base angle B outside {BASE_MIN_DEG}..{BASE_MAX_DEG} deg (or behind the base, x < 0)",
}


def tool_offset(tool: Tool) -> ToolOffset:
    """A work mode's offsets (4.x's table), or explicit offsets."""
    return tool if isinstance(tool, ToolOffset) else MODE_OFFSETS[WorkMode(int(tool))]


def describe(code: int) -> str:
    return REACH_MESSAGES[Reach(int(code))]


def _direction_rad(x: Array, y: Array) -> Array:
    """The base direction of a point as 4.x takes it (coord_arm2effect, coord_to_angle): atan(y/x);
    +-90 deg on the y axis by the sign of y (y = 0 counts as negative); NaN behind the base (x < 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        angle = np.arctan(y / x)
    on_axis = np.where(y > 0, np.pi / 2, -np.pi / 2)
    return np.where(x == 0, on_axis, np.where(x < 0, np.nan, angle))


def fk(base_deg: ArrayLike, left_deg: ArrayLike, right_deg: ArrayLike,
       mode: Tool = WorkMode.NORMAL) -> tuple[Array, Array, Array]:
    """Tool point (x, y, z) in mm from angles in degrees (angle_to_coord + coord_arm2effect): 3.2.0's
    formula with the higher shoulder."""
    x, y, z = firmware.fk(base_deg, left_deg, right_deg, tool_offset(mode))
    return x, y, z + Z_SHIFT_MM


def ik(x: ArrayLike, y: ArrayLike, z: ArrayLike,
       mode: Tool = WorkMode.NORMAL) -> tuple[Array, Array, Array]:
    """Angles (B, L, R) in degrees for a tool point in mm (coord_effect2arm + coord_to_angle); NaN
    where out of reach, and all three NaN behind the base (x < 0). No limit is checked (``reach``)."""
    x, y, z = (np.asarray(v, dtype=np.float64) for v in np.broadcast_arrays(x, y, z))
    offset = tool_offset(mode)
    # coord_effect2arm: the front offset comes off along the tool point's own direction.
    toward = _direction_rad(x, y)
    # On the y axis the offset runs along it (the firmware's float cos(90 deg) keeps x at +0).
    wrist_x = np.where(x == 0, 0.0, x - offset.front_mm * np.cos(toward))
    wrist_y = y - offset.front_mm * np.sin(toward)
    base = np.degrees(_direction_rad(wrist_x, wrist_y)) + 90.0
    # The arm-plane solution is 3.2.0's law of cosines (the same elbow-up branch as 4.x's closed
    # form), given the wrist point with the 4.x shoulder height.
    _, left, right = firmware.ik(wrist_x, wrist_y, z + offset.height_mm - Z_SHIFT_MM, ToolOffset(0.0, 0.0))
    return base, left, right


def joint_reach(base_deg: ArrayLike, left_deg: ArrayLike, right_deg: ArrayLike) -> NDArray[np.int8]:
    """is_angle_legal, per pose: a ``Reach`` code (0 = allowed). The firmware refuses the same poses;
    the code names the first rule broken, in its order (L, R, 180 - L - R, base)."""
    base, left, right = (np.asarray(v, dtype=np.float64) for v in np.broadcast_arrays(base_deg, left_deg, right_deg))
    inner = 180.0 - left - right
    code = np.zeros(base.shape, dtype=np.int8)
    with np.errstate(invalid="ignore"):
        rules = [
            (~np.isfinite(left) | ~np.isfinite(right), Reach.OUT_OF_REACH),
            (~np.isfinite(base), Reach.BASE_LIMIT),  # behind the base
            ((left < LEFT_MIN_DEG) | (left > LEFT_MAX_DEG), Reach.LEFT_LIMIT),
            ((right < RIGHT_MIN_DEG) | (right > RIGHT_MAX_DEG), Reach.RIGHT_LIMIT),
            (inner > ELBOW_INNER_MAX_DEG, Reach.ELBOW_INNER),
            (inner < ELBOW_INNER_MIN_DEG, Reach.LEFT_PLUS_RIGHT),
            ((base < BASE_MIN_DEG) | (base > BASE_MAX_DEG), Reach.BASE_LIMIT),
        ]
    for broken, reason in reversed(rules):  # last-to-first, so the first rule broken wins
        code[broken] = reason
    return code


def reach(x: ArrayLike, y: ArrayLike, z: ArrayLike, mode: Tool = WorkMode.NORMAL) -> NDArray[np.int8]:
    """4.x's whole rule for a Cartesian target (mc_line, M2222): the joint limits of its angles, and
    nothing else (no minimum radius, no endstops). A ``Reach`` code per point, 0 = reachable."""
    x, y, z = (np.asarray(v, dtype=np.float64) for v in np.broadcast_arrays(x, y, z))
    code = joint_reach(*ik(x, y, z, mode))
    code[x < 0] = Reach.BASE_LIMIT  # every angle is NaN there; name the cause
    return code
