"""Pose data: drive angles as the firmware reports them, and the measured tool point.

CSV columns carry their units: angles ``base_deg,left_deg,right_deg`` (or ``_rad``), points
``x_mm,y_mm,z_mm`` (or ``_m``). Anything else, NaN, duplicated poses and unit mix-ups (millimetre
values in ``_m`` columns) are refused with a one-line reason.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swiftpro_calibration.errors import CalibrationError

ANGLE_COLUMNS = {"deg": ("base_deg", "left_deg", "right_deg"), "rad": ("base_rad", "left_rad", "right_rad")}
POINT_COLUMNS = {"mm": ("x_mm", "y_mm", "z_mm"), "m": ("x_m", "y_m", "z_m")}
# The arm reaches about 350 mm: metre values are below 1, millimetre values mostly far above.
METRES_PLAUSIBLE_MAX = 1.0
RADIANS_PLAUSIBLE_MAX = 2 * np.pi


@dataclass(frozen=True)
class PoseData:
    angles_deg: np.ndarray  # (N, 3) B, L, R as the firmware reports them
    points_mm: np.ndarray | None = None  # (N, 3) measured tool points (tracker or robot frame)

    def __post_init__(self) -> None:
        if self.angles_deg.ndim != 2 or self.angles_deg.shape[1] != 3:
            raise CalibrationError("angles must be an N x 3 array")
        if self.points_mm is not None and self.points_mm.shape != self.angles_deg.shape:
            raise CalibrationError("there must be one measured point per pose")

    def __len__(self) -> int:
        return len(self.angles_deg)

    def subset(self, index: np.ndarray) -> PoseData:
        return PoseData(self.angles_deg[index], None if self.points_mm is None else self.points_mm[index])

    def to_csv(self) -> str:
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        header = list(ANGLE_COLUMNS["deg"]) + (list(POINT_COLUMNS["mm"]) if self.points_mm is not None else [])
        writer.writerow(header)
        for i in range(len(self)):
            row = list(self.angles_deg[i]) + (list(self.points_mm[i]) if self.points_mm is not None else [])
            writer.writerow([f"{v:.6f}" for v in row])
        return out.getvalue()


def _pick(header: list[str], options: dict[str, tuple[str, ...]], what: str, source: str) -> tuple[str, list[int]]:
    found = [(unit, cols) for unit, cols in options.items() if all(c in header for c in cols)]
    if len(found) > 1:
        raise CalibrationError(f"{source}: {what} are given twice, in {' and '.join(u for u, _ in found)}")
    if not found:
        expected = " or ".join(",".join(cols) for cols in options.values())
        raise CalibrationError(f"{source}: no {what} columns; expected {expected} (found {','.join(header)})")
    unit, cols = found[0]
    return unit, [header.index(c) for c in cols]


def read_csv(path: str | Path, need_points: bool = True) -> PoseData:
    """Read pose data; ``CalibrationError`` names the first problem (file, row, column)."""
    source = str(path)
    try:
        text = Path(path).read_text()
    except OSError as error:
        raise CalibrationError(f"cannot read {source}: {error.strerror}") from None
    rows = [row for row in csv.reader(io.StringIO(text)) if row and any(cell.strip() for cell in row)]
    if not rows:
        raise CalibrationError(f"{source} is empty")
    header = [cell.strip() for cell in rows[0]]
    angle_unit, angle_index = _pick(header, ANGLE_COLUMNS, "angle", source)
    point_unit, point_index = (_pick(header, POINT_COLUMNS, "point", source) if need_points
                               else (None, []))
    values = []
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise CalibrationError(f"{source} row {number}: {len(row)} values for {len(header)} columns")
        try:
            values.append([float(row[i]) for i in angle_index + point_index])
        except ValueError:
            raise CalibrationError(f"{source} row {number}: a value is not a number") from None
    if not values:
        raise CalibrationError(f"{source} has a header but no poses")
    array = np.array(values)
    bad = np.flatnonzero(~np.isfinite(array).all(axis=1))
    if bad.size:
        raise CalibrationError(f"{source} row {bad[0] + 2}: NaN or infinite value")
    angles = array[:, :3]
    if angle_unit == "rad":
        if np.abs(angles).max() > RADIANS_PLAUSIBLE_MAX:
            raise CalibrationError(f"{source}: values up to {np.abs(angles).max():.1f} in _rad columns look like "
                                   "degrees; name the columns base_deg,left_deg,right_deg")
        angles = np.degrees(angles)
    points = None
    if need_points:
        points = array[:, 3:6]
        if point_unit == "m":
            if np.abs(points).max() > METRES_PLAUSIBLE_MAX:
                raise CalibrationError(f"{source}: values up to {np.abs(points).max():.1f} in _m columns look like "
                                       "millimetres; name the columns x_mm,y_mm,z_mm")
            points = points * 1000.0
        elif np.abs(points).max() < METRES_PLAUSIBLE_MAX:
            raise CalibrationError(f"{source}: all values in _mm columns are below 1 mm: they look like metres; "
                                   "name the columns x_m,y_m,z_m")
    _, first, counts = np.unique(np.round(angles, 9), axis=0, return_index=True, return_counts=True)
    if np.any(counts > 1):
        duplicate = int(sorted(first[counts > 1])[0])
        raise CalibrationError(f"{source} row {duplicate + 2}: the same pose appears {counts.max()} times")
    return PoseData(angles, points)
