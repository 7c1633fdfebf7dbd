"""Pairing the arm's reported angles with tracker points by time, keeping only still poses."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError

STILL_TOLERANCE_DEG = 0.02  # angles within this of the segment's first reading count as still
MIN_STILL_S = 0.4  # a pose must hold this long
EDGE_S = 0.1  # tracker samples this close to a segment's ends are not used (the arm settles)


@dataclass(frozen=True)
class Samples:
    """Time-stamped readings: angle rows (t, B, L, R) and tracker rows (t, x, y, z) in mm."""

    angles: np.ndarray  # (n, 4)
    points: np.ndarray  # (m, 4)


def still_segments(angles: np.ndarray, tolerance_deg: float = STILL_TOLERANCE_DEG,
                   min_duration_s: float = MIN_STILL_S) -> list[tuple[float, float, np.ndarray]]:
    """(start, end, mean angles) of every stretch where the angles did not move."""
    segments = []
    start = 0
    for i in range(1, len(angles) + 1):
        moved = i == len(angles) or np.abs(angles[i, 1:] - angles[start, 1:]).max() > tolerance_deg
        if moved:
            t0, t1 = angles[start, 0], angles[i - 1, 0]
            if t1 - t0 >= min_duration_s:
                segments.append((float(t0), float(t1), angles[start:i, 1:].mean(axis=0)))
            start = i
    return segments


def pair(samples: Samples, tolerance_deg: float = STILL_TOLERANCE_DEG, min_duration_s: float = MIN_STILL_S,
         edge_s: float = EDGE_S) -> PoseData:
    """One pose per still segment: the mean reported angles and the mean tracker point within it."""
    if len(samples.angles) == 0 or len(samples.points) == 0:
        raise CalibrationError("the recording has no angle readings or no tracker points")
    angle_rows = samples.angles[np.argsort(samples.angles[:, 0])]
    point_rows = samples.points[np.argsort(samples.points[:, 0])]
    angles, points = [], []
    for t0, t1, mean_angles in still_segments(angle_rows, tolerance_deg, min_duration_s):
        inside = (point_rows[:, 0] >= t0 + edge_s) & (point_rows[:, 0] <= t1 - edge_s)
        if inside.sum() >= 3:
            angles.append(mean_angles)
            points.append(point_rows[inside, 1:].mean(axis=0))
    if not angles:
        raise CalibrationError("no pose where the arm stood still with tracker points "
                               f"(still for at least {min_duration_s} s)")
    return PoseData(np.array(angles), np.array(points))
