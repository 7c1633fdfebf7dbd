"""Timed trajectories as the driver streams them: sampled into short moves, checked before the
first one, and how far the tool was from where and when it should be.

A joint trajectory names the URDF's driven joints (``Joint1`` base, ``Joint2`` left arm,
``Joint5`` right-arm crank, radians, as in ``kinematics/joints.py``); a Cartesian path gives tool
points (mm here; the ROS message is in metres). Either becomes a ``TimedPath``: the tool point the
driver's model expects, and the point to send the firmware, every ``period`` seconds.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.errors import TrajectoryError, UnreachableError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.geometry import CRANK_ZERO_DEG
from swiftpro_ros.kinematics.vector_loop import DEG

DRIVEN_JOINTS = ("Joint1", "Joint2", "Joint5")  # base, left arm, right-arm crank
SAMPLE_PERIOD_S = 0.05  # one move per 50 ms: 2.5 mm at 50 mm/s, a 13 um chord error on a 60 mm circle
START_TOLERANCE_MM = 2.0  # a trajectory whose first point has no time must start this near the tool

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TimedPath:
    """The samples of a trajectory: times (s from its start), the tool points the model expects
    there and the points the firmware is sent for them (both mm)."""

    times: Array  # (N,)
    points: Array  # (N, 3)
    sent: Array  # (N, 3)

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def point_at(self, t: float) -> Array:
        """The expected tool point at time t (held at the ends)."""
        return np.array([np.interp(t, self.times, self.points[:, k]) for k in range(3)])

    def deviation(self, point: ArrayLike) -> float:
        """Distance (mm) from a point to the path (its polyline), whenever."""
        p = np.asarray(point, dtype=float)
        a, b = self.points[:-1], self.points[1:]
        ab = b - a
        length2 = np.einsum("ij,ij->i", ab, ab)
        u = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
        nearest = a + u[:, None] * ab
        return float(np.min(np.linalg.norm(nearest - p, axis=1))) if len(a) else \
            float(np.linalg.norm(self.points[0] - p))

    def lateness(self, t: float, point: ArrayLike, window_s: float = 0.5) -> float:
        """How late (s; negative: early) the tool is at time t: t less the time at which the path
        is nearest the point, within ``window_s`` of t."""
        times = np.linspace(t - window_s, t + window_s, 201)
        points = np.stack([np.interp(times, self.times, self.points[:, k]) for k in range(3)], axis=1)
        distances = np.linalg.norm(points - np.asarray(point, dtype=float), axis=1)
        return float(t - times[int(np.argmin(distances))])


def check_times(times: ArrayLike) -> Array:
    """Times from the start (s): finite, not negative, strictly increasing."""
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) == 0:
        raise TrajectoryError("the trajectory has no points")
    if not np.all(np.isfinite(t)) or t[0] < 0:
        raise TrajectoryError("time_from_start must be finite and not negative")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0)) + 1
        raise TrajectoryError(f"time_from_start must increase: point {k + 1} ({t[k]:g} s) is not after "
                              f"point {k} ({t[k - 1]:g} s)")
    return t


def drive_angles(model: ArmModel, joint_values_rad: ArrayLike) -> Array:
    """(N, 3) true drive joints B, L, R (deg) for URDF values of ``DRIVEN_JOINTS`` (rad), in the
    geometry the URDF is drawn in (the calibration's, else the nominal)."""
    g = model.geometry
    q = np.atleast_2d(np.asarray(joint_values_rad, dtype=float)) / DEG
    return np.stack([q[:, 0] + 90.0 - g["base_offset_deg"],
                     q[:, 1] - g["left_offset_deg"],
                     CRANK_ZERO_DEG - q[:, 2] - g["right_offset_deg"]], axis=1)


def urdf_values(model: ArmModel, joints_deg: ArrayLike) -> Array:
    """(N, 3) URDF values of ``DRIVEN_JOINTS`` (rad) of true drive joints B, L, R (deg): the inverse
    of ``drive_angles``."""
    g = model.geometry
    j = np.atleast_2d(np.asarray(joints_deg, dtype=float))
    return np.stack([j[:, 0] - 90.0 + g["base_offset_deg"], j[:, 1] + g["left_offset_deg"],
                     CRANK_ZERO_DEG - j[:, 2] - g["right_offset_deg"]], axis=1) * DEG


def joint_order(names: list[str], prefix: str = "") -> list[int]:
    """For each of ``DRIVEN_JOINTS``, its column in a trajectory with these joint names."""
    expected = [prefix + name for name in DRIVEN_JOINTS]
    unknown = [n for n in names if n not in expected]
    missing = [n for n in expected if n not in names]
    if unknown or missing or len(set(names)) != len(names):
        raise TrajectoryError(f"a joint trajectory names the driven joints {expected} once each, in any order "
                              f"(got {list(names)})")
    return [list(names).index(n) for n in expected]


def _resample(times: Array, values: Array, velocities: Array | None, period: float) -> tuple[Array, Array]:
    """Values at every ``period`` and at the last time: cubic Hermite with the velocities given,
    else straight between the points."""
    count = max(int(np.ceil(times[-1] / period)), 1)
    t = np.append(np.arange(count) * (times[-1] / count), times[-1]) if times[-1] > 0 else times[:1]
    if velocities is None:
        return t, np.stack([np.interp(t, times, values[:, k]) for k in range(values.shape[1])], axis=1)
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    h = times[k + 1] - times[k]
    s = (t - times[k]) / h
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    out = (h00[:, None] * values[k] + (h10 * h)[:, None] * velocities[k]
           + h01[:, None] * values[k + 1] + (h11 * h)[:, None] * velocities[k + 1])
    return t, out


def _with_start(times: Array, values: Array, velocities: Array | None, start: Array,
                distance: float) -> tuple[Array, Array, Array | None]:
    """A first point at t = 0 from where the arm is, when the trajectory's first point has a time;
    else the first point must be where the arm is."""
    if times[0] > 0:
        v = None if velocities is None else np.vstack([np.zeros((1, values.shape[1])), velocities])
        return np.append(0.0, times), np.vstack([start, values]), v
    if distance > START_TOLERANCE_MM:
        raise TrajectoryError(f"the trajectory starts {distance:.1f} mm from the tool at time 0: start it where "
                              f"the tool is, or give its first point a time to get there")
    return times, values, velocities


def joint_path(model: ArmModel, names: list[str], positions: ArrayLike, velocities: ArrayLike | None,
               times: ArrayLike, current_readings: ArrayLike, prefix: str = "",
               period: float = SAMPLE_PERIOD_S) -> TimedPath:
    """A joint trajectory (URDF radians) sampled for the driver; ``current_readings``: the drive
    angles the arm reports now (deg)."""
    order = joint_order(names, prefix)
    t = check_times(times)
    q = np.asarray(positions, dtype=float)
    if q.shape != (len(t), len(names)) or not np.all(np.isfinite(q)):
        raise TrajectoryError(f"each of the {len(t)} points needs a finite position for each of {len(names)} joints")
    q = q[:, order]
    qd = None
    if velocities is not None and len(np.asarray(velocities)):
        qd = np.asarray(velocities, dtype=float)
        if qd.shape != q.shape[:1] + (len(names),) or not np.all(np.isfinite(qd)):
            raise TrajectoryError("velocities, when given, need a finite value for every joint of every point")
        qd = qd[:, order]
    joints = drive_angles(model, q)
    qd_deg = None if qd is None else qd / DEG * np.array([1.0, 1.0, -1.0])  # the crank turns against R
    now_joints = model.joint_angles(*np.asarray(current_readings, dtype=float))
    first = _tool(model, _readings(model, joints[:1]))[0]
    here = model.tool_point(*np.asarray(current_readings, dtype=float))
    t, joints, qd_deg = _with_start(t, joints, qd_deg, now_joints, float(np.linalg.norm(first - here)))
    times, sampled = _resample(t, joints, qd_deg, period)
    readings = _readings(model, sampled)
    codes = model.kinematics.joint_reach(*readings.T)
    bad = np.flatnonzero(np.asarray(codes) != firmware.Reach.OK)
    if len(bad):
        k = int(bad[0])
        raise TrajectoryError(f"at {times[k]:.2f} s the trajectory needs drive angles "
                              f"{np.round(readings[k], 2).tolist()} deg: "
                              f"{model.kinematics.describe(int(np.atleast_1d(codes)[k]))}")
    sent = np.stack(model.kinematics.fk(*readings.T, model.mode), axis=1)
    return _checked(model, TimedPath(times, _tool(model, readings), sent))


def cartesian_path(model: ArmModel, points_mm: ArrayLike, times: ArrayLike, current_point_mm: ArrayLike,
                   period: float = SAMPLE_PERIOD_S) -> TimedPath:
    """Tool points (mm, the driver's frame) at times, straight between them, sampled for the driver."""
    t = check_times(times)
    p = np.asarray(points_mm, dtype=float)
    if p.shape != (len(t), 3) or not np.all(np.isfinite(p)):
        raise TrajectoryError(f"each of the {len(t)} points needs finite x, y, z")
    here = np.asarray(current_point_mm, dtype=float)
    t, p, _ = _with_start(t, p, None, here, float(np.linalg.norm(p[0] - here)))
    times, sampled = _resample(t, p, None, period)
    sent = np.empty_like(sampled)
    for k, point in enumerate(sampled):
        try:
            sent[k] = model.firmware_target(*point)
        except UnreachableError as error:
            raise TrajectoryError(f"at {times[k]:.2f} s: {error}") from None
    return _checked(model, TimedPath(times, sampled, sent))


def _readings(model: ArmModel, joints: Array) -> Array:
    """What the encoders read at true drive joints (deg), by the model's corrections."""
    return model.corrections.readings(joints) if model.calibrated else joints


def _tool(model: ArmModel, readings: Array) -> Array:
    """Tool points (mm) of drive-angle readings, by the model."""
    return np.stack([model.tool_point(*r) for r in readings])


def _checked(model: ArmModel, path: TimedPath) -> TimedPath:
    """Every point sent within the firmware's reach rules (checked before the first move)."""
    codes = np.atleast_1d(model.kinematics.reach(*path.sent.T, model.mode))
    bad = np.flatnonzero(codes != firmware.Reach.OK)
    if len(bad):
        k = int(bad[0])
        raise TrajectoryError(f"at {path.times[k]:.2f} s the tool would be at "
                              f"{np.round(path.points[k], 1).tolist()} mm: {model.kinematics.describe(int(codes[k]))}")
    return path
