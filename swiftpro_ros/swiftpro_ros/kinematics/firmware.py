"""The firmware's kinematics (SwiftProForArduino 3.2.0), exactly, vectorised over poses.

Angles are the firmware's (degrees, the convention of ``P2200``): B base (90 = straight ahead),
L left motor (lower arm, up from horizontal), R right motor (upper arm, down from horizontal).
Points are millimetres in the firmware frame (x forward at B = 90, z up).
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swiftpro_ros.errors import UnreachableError

ENCODER_STEP_DEG = 360.0 / 4096.0  # the AS5600 angle sensors' 12-bit count: every angle the firmware reads
LOWER_ARM_MM = 142.07
UPPER_ARM_MM = 158.81
SHOULDER_FORWARD_MM = 13.2
SHOULDER_HEIGHT_MM = 106.6

# Joint limits the firmware enforces on moves (degrees).
LEFT_MAX_DEG = 135.6
RIGHT_MAX_DEG = 119.9
LEFT_PLUS_RIGHT_MAX_DEG = 170.0
ELBOW_INNER_MAX_DEG = 151.0  # 180 - L - R must not exceed this
ENDSTOP_MM = 350.0

Array = NDArray[np.float64]


class Mode(IntEnum):
    """The firmware's end-effector modes (``M2400 S<n>``)."""

    NORMAL = 0
    LASER = 1
    PRINT_3D = 2
    PEN = 3


@dataclass(frozen=True)
class ToolOffset:
    """Where a mode's tool point sits relative to the wrist point, millimetres."""

    height_mm: float  # below the wrist point
    front_mm: float  # ahead of the wrist point


MODE_OFFSETS: dict[Mode, ToolOffset] = {
    Mode.NORMAL: ToolOffset(74.55, 56.65),
    Mode.LASER: ToolOffset(51.04, 64.4),
    Mode.PRINT_3D: ToolOffset(74.43, 56.5),
    Mode.PEN: ToolOffset(74.43, 69.5),
}


class Reach(IntEnum):
    """Why the firmware refuses a target (0 = reachable)."""

    OK = 0
    OUT_OF_REACH = 1
    LEFT_LIMIT = 2
    RIGHT_LIMIT = 3
    LEFT_PLUS_RIGHT = 4
    ELBOW_INNER = 5
    BASE_LIMIT = 6
    MIN_RADIUS = 7
    ENDSTOP = 8


REACH_MESSAGES: dict[Reach, str] = {
    Reach.OK: "reachable",
    Reach.OUT_OF_REACH: "farther than the two arms can stretch (or too close to fold)",
    Reach.LEFT_LIMIT: f"left motor angle L outside 0..{LEFT_MAX_DEG} deg",
    Reach.RIGHT_LIMIT: f"right motor angle R outside 0..{RIGHT_MAX_DEG} deg",
    Reach.LEFT_PLUS_RIGHT: f"L + R above {LEFT_PLUS_RIGHT_MAX_DEG} deg",
    Reach.ELBOW_INNER: f"180 - L - R above {ELBOW_INNER_MAX_DEG} deg (arms folded too far)",
    Reach.BASE_LIMIT: "base angle B outside 0..180 deg",
    Reach.MIN_RADIUS: "inside the minimum radius around the base",
    Reach.ENDSTOP: f"beyond the software endstops (|x|, |y|, |z| <= {ENDSTOP_MM} mm)",
}


Tool = Mode | ToolOffset


def tool_offset(tool: Tool) -> ToolOffset:
    """A mode's offsets, or explicit offsets (``M2410``/``M2411`` change them on the arm)."""
    return tool if isinstance(tool, ToolOffset) else MODE_OFFSETS[Mode(tool)]


def describe(code: int) -> str:
    return REACH_MESSAGES[Reach(int(code))]


def _arrays(*values: ArrayLike) -> list[Array]:
    return [np.asarray(v, dtype=np.float64) for v in np.broadcast_arrays(*values)]


def arm_plane_fk(left_deg: ArrayLike, right_deg: ArrayLike) -> tuple[Array, Array]:
    """Wrist point in the arm plane: (stretch from the base axis, height), mm, without tool offset."""
    left, right = np.radians(left_deg), np.radians(right_deg)
    stretch = LOWER_ARM_MM * np.cos(left) + UPPER_ARM_MM * np.cos(right) + SHOULDER_FORWARD_MM
    height = LOWER_ARM_MM * np.sin(left) - UPPER_ARM_MM * np.sin(right) + SHOULDER_HEIGHT_MM
    return stretch, height


def fk(base_deg: ArrayLike, left_deg: ArrayLike, right_deg: ArrayLike,
       mode: Tool = Mode.NORMAL) -> tuple[Array, Array, Array]:
    """Tool point (x, y, z) in mm from firmware angles in degrees."""
    base, left, right = _arrays(base_deg, left_deg, right_deg)
    offset = tool_offset(mode)
    stretch, height = arm_plane_fk(left, right)
    stretch = stretch + offset.front_mm
    b = np.radians(base)
    return stretch * np.sin(b), -stretch * np.cos(b), height - offset.height_mm


def ik(x: ArrayLike, y: ArrayLike, z: ArrayLike,
       mode: Tool = Mode.NORMAL) -> tuple[Array, Array, Array]:
    """Firmware angles (B, L, R) in degrees for a tool point in mm; NaN where out of reach.

    The closed-form inverse of ``fk`` (law of cosines on the two arms, elbow up).
    """
    x, y, z = _arrays(x, y, z)
    offset = tool_offset(mode)
    base = np.degrees(np.arctan2(x, -y))
    s = np.hypot(x, y) - offset.front_mm - SHOULDER_FORWARD_MM
    h = z + offset.height_mm - SHOULDER_HEIGHT_MM
    d2 = s * s + h * h
    d = np.sqrt(d2)
    cos_inner = (LOWER_ARM_MM**2 + d2 - UPPER_ARM_MM**2) / (2.0 * LOWER_ARM_MM * d)
    with np.errstate(invalid="ignore"):
        left = np.arctan2(h, s) + np.arccos(cos_inner)
    ex, ez = LOWER_ARM_MM * np.cos(left), LOWER_ARM_MM * np.sin(left)
    right = np.arctan2(ez - h, s - ex)
    return base, np.degrees(left), np.degrees(right)


def polar_from_cartesian(x: ArrayLike, y: ArrayLike, z: ArrayLike) -> tuple[Array, Array, Array]:
    """(stretch S mm, rotation R deg, height H mm) as in ``G2201``/``P2221``: x = S sin R, y = -S cos R."""
    x, y, z = _arrays(x, y, z)
    return np.hypot(x, y), np.degrees(np.arctan2(x, -y)), z.copy()


def cartesian_from_polar(stretch: ArrayLike, rotation_deg: ArrayLike,
                         height: ArrayLike) -> tuple[Array, Array, Array]:
    s, r, h = _arrays(stretch, rotation_deg, height)
    rad = np.radians(r)
    return s * np.sin(rad), -s * np.cos(rad), h.copy()


def joint_path_deg(start: ArrayLike, target: ArrayLike, mode: Tool = Mode.NORMAL, step_mm: float = 2.0) -> float:
    """Degrees the three drive joints travel together (the Euclidean length in joint space) when the
    tool goes straight from ``start`` to ``target`` (mm)."""
    a, b = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    u = np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b - a) / step_mm) + 2))[:, None]
    points = a + u * (b - a)
    path = np.stack(ik(points[:, 0], points[:, 1], points[:, 2], mode), axis=1)
    # Points the arm cannot reach (a line past the base's minimum radius) have no angles: the
    # firmware skips them and goes on from the last reachable one, so their neighbours are joined.
    path = path[np.all(np.isfinite(path), axis=1)]
    if len(path) < 2:
        return float("nan")
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


# 3.2.0's G0 (line_to_destination): Cartesian segments of 1/100 s at F, each queued with
# buffer_line(..., F/60) in joint degrees. The AVR computes each segment's IK while the steppers run
# the one before, so its planner holds only about 1.18 segments ahead, and a block may only go as
# fast as it could still stop within them: v = sqrt(2 a 1.18 d + 1.7^2) for segments of d degrees,
# below F/60 from a few degrees a second on. Measured on the firmware itself (the emulated board,
# benchmarks/bench_firmware_timing.py): within 3 % on moves of 2-70 joint degrees at F 1000-20000,
# where F/60 was off by up to 4x.
G0_SEGMENTS_PER_S = 100.0  # SEGMENTS_PER_SECOND (Configuration.h)
G0_LOOKAHEAD_SEGMENTS = 1.18  # measured
G0_START_SPEED_DEG_S = 1.7  # measured: what a block reaches with nothing queued behind it
MAX_FEED_DEG_S = 2000.0  # DEFAULT_MAX_FEEDRATE, per axis
ACCELERATION_DEG_S2 = {Mode.NORMAL: 200.0, Mode.LASER: 25.0, Mode.PRINT_3D: 25.0, Mode.PEN: 25.0}  # set_acceleration


def g0_segments(cartesian_mm: float, feed: float) -> int:
    """How many segments line_to_destination cuts a G0 of ``cartesian_mm`` at F ``feed`` into."""
    return max(1, int(G0_SEGMENTS_PER_S * cartesian_mm / (feed / 60.0)))


def g0_joint_speed(joint_deg: float, cartesian_mm: float, feed: float, mode: Mode = Mode.NORMAL) -> float:
    """The joint-space speed (degrees/s) a 3.2.0 G0 of ``joint_deg`` along ``cartesian_mm`` reaches at F."""
    segment_deg = joint_deg / g0_segments(cartesian_mm, feed)
    reached = np.sqrt(2.0 * ACCELERATION_DEG_S2[mode] * G0_LOOKAHEAD_SEGMENTS * segment_deg + G0_START_SPEED_DEG_S**2)
    return float(min(feed / 60.0, MAX_FEED_DEG_S, reached))


def g0_feed(joint_deg: float, cartesian_mm: float, joint_speed_deg_s: float, mode: Mode = Mode.NORMAL) -> float:
    """The F (degrees/min) at which such a G0 reaches ``joint_speed_deg_s`` (at most a few per cent
    more, what whole segments leave), or as near as its length allows."""
    if cartesian_mm <= 1e-9 or joint_deg <= 0.0:
        return float(min(60.0 * joint_speed_deg_s, 60.0 * MAX_FEED_DEG_S))
    needed_deg = (joint_speed_deg_s**2 - G0_START_SPEED_DEG_S**2) / \
        (2.0 * ACCELERATION_DEG_S2[mode] * G0_LOOKAHEAD_SEGMENTS)
    per_f = G0_SEGMENTS_PER_S * 60.0 * cartesian_mm  # segments = int(per_f / F)
    # the most segments that are long enough to reach the speed and whose F is no slower than it
    segments = int(per_f / (60.0 * joint_speed_deg_s) - 0.5)
    if needed_deg > 0.0:
        segments = min(segments, int(joint_deg / needed_deg))
    segments = max(segments, int(np.ceil(per_f / (60.0 * MAX_FEED_DEG_S) - 0.5)))  # F within the maximum
    if segments < 1:  # one segment: any F above per_f / 2 gives it
        return float(min(max(60.0 * joint_speed_deg_s, per_f / 1.5), 60.0 * MAX_FEED_DEG_S))
    # F mid-way in the range int() maps to that many segments: no rounding can change the count
    return float(per_f / (segments + 0.5))


@dataclass(frozen=True)
class G0Choice:
    """An F for a 3.2.0 G0 and how long its motion takes at the speed it reaches (ramps aside)."""

    feed: float  # degrees/min
    duration_s: float


def g0_choices(start: ArrayLike, target: ArrayLike, speed_mm_min: float, mode: Tool = Mode.NORMAL) -> list[G0Choice]:
    """``joint_feed``'s F, which reaches the speed (a little more: whole segments), and the F with
    one segment more, which falls a little short: a stream of short moves alternates them to keep
    its time, where either alone would run early or late by up to a third on a move of a few segments."""
    a, b = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    distance = float(np.linalg.norm(b - a))
    path = joint_path_deg(a, b, mode) if distance >= 1e-6 else float("nan")
    if not np.isfinite(path) or path <= 0.0:
        return [G0Choice(speed_mm_min, distance / (speed_mm_min / 60.0))]
    acceleration_mode = mode if isinstance(mode, Mode) else Mode.NORMAL
    fast = g0_feed(path, distance, speed_mm_min / 60.0 * path / distance, acceleration_mode)  # joint_feed's
    feeds = [fast]
    segments = g0_segments(distance, fast)
    slower = 60.0 * G0_SEGMENTS_PER_S * distance / (segments + 1.5)
    if slower / 60.0 > G0_START_SPEED_DEG_S:
        feeds.append(slower)
    return [G0Choice(f, path / g0_joint_speed(path, distance, f, acceleration_mode)) for f in feeds]


def joint_feed(start: ArrayLike, target: ArrayLike, speed_mm_min: float, mode: Tool = Mode.NORMAL) -> float:
    """The F (degrees/min of the joint-space vector, what 3.2.0's planner makes of F) at which the
    tool goes from ``start`` to ``target`` at ``speed_mm_min`` (as far as the firmware can: ``g0_feed``)."""
    distance = float(np.linalg.norm(np.asarray(target, dtype=float) - np.asarray(start, dtype=float)))
    path = joint_path_deg(start, target, mode) if distance >= 1e-6 else float("nan")
    if not np.isfinite(path) or path <= 0.0:  # no move, or none the firmware can plan
        return speed_mm_min
    acceleration_mode = mode if isinstance(mode, Mode) else Mode.NORMAL
    return g0_feed(path, distance, speed_mm_min / 60.0 * path / distance, acceleration_mode)


def min_radius_mm(z: ArrayLike) -> Array:
    """The firmware's minimum reach around the base axis at *wrist* height z (mm: the tool's z plus
    the mode's height offset, as ``inverse_kinematics`` adds it before ``get_radius_from_height``);
    -inf where none applies."""
    z = np.asarray(z, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        high = np.sqrt(158.8**2 - (215.87 - z) ** 2) - 33.26 - 44.5
        low = np.sqrt(225.0**2 - (z + 20.88) ** 2) - 97.45 - 44.5
    r = np.where(z > 111.70, high, low)
    return np.where(np.isnan(r), -np.inf, r)


def joint_reach(base_deg: ArrayLike, left_deg: ArrayLike, right_deg: ArrayLike) -> NDArray[np.int8]:
    """The firmware's joint-limit rules, per pose: a ``Reach`` code (0 = allowed)."""
    base, left, right = _arrays(base_deg, left_deg, right_deg)
    code = np.zeros(base.shape, dtype=np.int8)
    # Checked last-to-first so the first rule in this list wins, as the firmware reports it.
    rules = [
        (~np.isfinite(left) | ~np.isfinite(right), Reach.OUT_OF_REACH),
        ((left < 0) | (left > LEFT_MAX_DEG), Reach.LEFT_LIMIT),
        ((right < 0) | (right > RIGHT_MAX_DEG), Reach.RIGHT_LIMIT),
        (left + right > LEFT_PLUS_RIGHT_MAX_DEG, Reach.LEFT_PLUS_RIGHT),
        (180.0 - left - right > ELBOW_INNER_MAX_DEG, Reach.ELBOW_INNER),
        ((base < 0) | (base > 180), Reach.BASE_LIMIT),
    ]
    for broken, reason in reversed(rules):
        code[broken] = reason
    return code


def reach(x: ArrayLike, y: ArrayLike, z: ArrayLike, mode: Tool = Mode.NORMAL) -> NDArray[np.int8]:
    """Every firmware rule for a Cartesian target, per pose: a ``Reach`` code (0 = reachable)."""
    x, y, z = _arrays(x, y, z)
    base, left, right = ik(x, y, z, mode)
    code = joint_reach(base, left, right)
    offset = tool_offset(mode)
    inside = (np.hypot(x, y) - offset.front_mm < min_radius_mm(z + offset.height_mm)) & (code == Reach.OK)
    code[inside] = Reach.MIN_RADIUS
    beyond = (np.maximum(np.abs(x), np.maximum(np.abs(y), np.abs(z))) > ENDSTOP_MM) & (code == Reach.OK)
    code[beyond] = Reach.ENDSTOP
    return code


def within_limits(base_deg: ArrayLike, left_deg: ArrayLike, right_deg: ArrayLike,
                  margin_deg: float = 0.0) -> NDArray[np.bool_]:
    """Per pose, whether the firmware accepts the drive angles with ``margin_deg`` to spare (the arm
    angles moved together by it either way still allowed) and their tool point as a target."""
    base, left, right = _arrays(base_deg, left_deg, right_deg)
    ok = joint_reach(base, left, right) == Reach.OK
    for shift in (margin_deg, -margin_deg):
        ok &= joint_reach(base, left + shift, right + shift) == Reach.OK
    return ok & (reach(*fk(base, left, right)) == Reach.OK)


WRIST_TOP_MM = 215.87  # the wrist height where the upper circle of the minimum radius is widest
PATH_RADIUS_AT_TOP_MM = 158.8 - 44.5


def path_crosses_min_radius(start: ArrayLike, target: ArrayLike, mode: Tool = Mode.NORMAL) -> NDArray[np.bool_]:
    """The firmware's path rule for straight moves (``routine_valid``, E26), per move: the XY line
    from start to target passes the base axis closer than the larger minimum radius of the two
    wrist heights (the top circle's radius if the move spans its top) and enters and leaves that
    circle within the segment. Unlike the target rule, no front offset is taken off."""
    start, target = np.atleast_2d(np.asarray(start, float)), np.atleast_2d(np.asarray(target, float))
    height = tool_offset(mode).height_mm
    z0, z1 = start[:, 2] + height, target[:, 2] + height
    radius = np.maximum(min_radius_mm(z0), min_radius_mm(z1))
    spans_top = (np.minimum(z0, z1) <= WRIST_TOP_MM) & (np.maximum(z0, z1) >= WRIST_TOP_MM)
    radius = np.where(spans_top, PATH_RADIUS_AT_TOP_MM, radius)
    p, d = start[:, :2], target[:, :2] - start[:, :2]
    a = np.einsum("ij,ij->i", d, d)
    b = 2.0 * np.einsum("ij,ij->i", p, d)
    c = np.einsum("ij,ij->i", p, p) - np.where(np.isfinite(radius), radius, 0.0) ** 2
    disc = b * b - 4.0 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        t0, t1 = (-b - root) / (2.0 * a), (-b + root) / (2.0 * a)
    crosses = (disc > 0) & (a > 0) & np.isfinite(radius) & (radius > 0) & \
        (t0 >= 0) & (t0 <= 1) & (t1 >= 0) & (t1 <= 1)
    return crosses


def check_reachable(x: float, y: float, z: float, mode: Tool = Mode.NORMAL) -> None:
    """Raise ``UnreachableError`` naming the broken rule if the firmware would refuse the target."""
    code = int(reach(x, y, z, mode))
    if code != Reach.OK:
        raise UnreachableError(f"target ({x:.2f}, {y:.2f}, {z:.2f}) mm is unreachable: {describe(code)}")
