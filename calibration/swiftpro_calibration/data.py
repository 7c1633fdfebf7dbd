"""Pose data: drive angles as the firmware reports them, and what was measured at each pose.

CSV columns carry their units: angles ``base_deg,left_deg,right_deg`` (or ``_rad``), points
``x_mm,y_mm,z_mm`` (or ``_m``). Anything else, NaN, duplicated poses and unit mix-ups (millimetre
values in ``_m`` columns) are refused with a one-line reason.

Without a tracker a pose can instead say what the tool touched (``setups.py``): a ``surface``
column names the surface of a contact (the point itself unknown); with ``grid_x_mm,grid_y_mm`` and
``template`` it is a template's hole the tip was seated in (the hole's coordinates in the template,
the template lying on that surface, which placement of the template). A row is one of the three
kinds: a point, a contact, or a hole; the cells of the others are empty.
"""
from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swiftpro_calibration.errors import CalibrationError

ANGLE_COLUMNS = {"deg": ("base_deg", "left_deg", "right_deg"), "rad": ("base_rad", "left_rad", "right_rad")}
POINT_COLUMNS = {"mm": ("x_mm", "y_mm", "z_mm"), "m": ("x_m", "y_m", "z_m")}
# The arm reaches about 350 mm: metre values are below 1, millimetre values mostly far above.
METRES_PLAUSIBLE_MAX = 1.0
RADIANS_PLAUSIBLE_MAX = 2 * np.pi


SETUP_COLUMNS = ("surface", "grid_x_mm", "grid_y_mm", "template")


@dataclass(frozen=True)
class PoseData:
    angles_deg: np.ndarray  # (N, 3) B, L, R as the firmware reports them
    points_mm: np.ndarray | None = None  # (N, 3) measured tool points (tracker or robot frame); NaN: none
    surface: tuple[str, ...] | None = None  # per pose: the surface touched or under the template ("": none)
    grid_mm: np.ndarray | None = None  # (N, 2) the hole's x, y in its template, mm (NaN: not a hole)
    template: tuple[str, ...] | None = None  # per pose: which placement of the template ("": none)

    def __post_init__(self) -> None:
        if self.angles_deg.ndim != 2 or self.angles_deg.shape[1] != 3:
            raise CalibrationError("angles must be an N x 3 array")
        if self.points_mm is not None and self.points_mm.shape != self.angles_deg.shape:
            raise CalibrationError("there must be one measured point per pose")
        n = len(self.angles_deg)
        if any(v is not None and len(v) != n for v in (self.surface, self.grid_mm, self.template)):
            raise CalibrationError("surface, grid and template need one entry per pose")

    def __len__(self) -> int:
        return len(self.angles_deg)

    @property
    def has_setups(self) -> bool:
        """Whether any pose is a contact or a hole (not a measured point)."""
        return self.surface is not None and any(self.surface)

    @property
    def is_point(self) -> np.ndarray:
        if self.points_mm is None:
            return np.zeros(len(self), dtype=bool)
        return np.isfinite(self.points_mm).all(axis=1)

    @property
    def is_hole(self) -> np.ndarray:
        return np.zeros(len(self), dtype=bool) if self.grid_mm is None else np.isfinite(self.grid_mm).all(axis=1)

    @property
    def is_contact(self) -> np.ndarray:
        if self.surface is None:
            return np.zeros(len(self), dtype=bool)
        return np.array([bool(s) for s in self.surface]) & ~self.is_hole

    @property
    def measurements(self) -> int:
        """Measured coordinates: three per point or hole, one per contact (its height on the surface)."""
        return int(3 * np.sum(self.is_point | self.is_hole) + np.sum(self.is_contact))

    def subset(self, index: np.ndarray) -> PoseData:
        def pick(values):
            if values is None:
                return None
            return values[index] if isinstance(values, np.ndarray) else tuple(values[i] for i in np.atleast_1d(index))
        return PoseData(self.angles_deg[index], pick(self.points_mm), pick(self.surface), pick(self.grid_mm),
                        pick(self.template))

    def joined(self, other: PoseData) -> PoseData:
        """These poses, then ``other``'s (a column one of them lacks: none for its poses)."""
        n, m = len(self), len(other)

        def points(d: PoseData, k: int) -> np.ndarray:
            return d.points_mm if d.points_mm is not None else np.full((k, 3), np.nan)
        return PoseData(np.vstack([self.angles_deg, other.angles_deg]),
                        None if self.points_mm is None and other.points_mm is None
                        else np.vstack([points(self, n), points(other, m)]),
                        tuple(self.surface or ("",) * n) + tuple(other.surface or ("",) * m),
                        np.vstack([self.grid_mm if self.grid_mm is not None else np.full((n, 2), np.nan),
                                   other.grid_mm if other.grid_mm is not None else np.full((m, 2), np.nan)]),
                        tuple(self.template or ("",) * n) + tuple(other.template or ("",) * m))

    def to_csv(self) -> str:
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        header = list(ANGLE_COLUMNS["deg"]) + (list(POINT_COLUMNS["mm"]) if self.points_mm is not None else [])
        setups = self.has_setups
        writer.writerow(header + (list(SETUP_COLUMNS) if setups else []))

        def number(v: float) -> str:
            return f"{v:.6f}" if np.isfinite(v) else ""
        for i in range(len(self)):
            row = list(self.angles_deg[i]) + (list(self.points_mm[i]) if self.points_mm is not None else [])
            cells = [number(v) for v in row]
            if setups:
                assert self.surface is not None  # has_setups
                grid = self.grid_mm[i] if self.grid_mm is not None else (np.nan, np.nan)
                cells += [self.surface[i], number(grid[0]), number(grid[1]),
                          self.template[i] if self.template is not None else ""]
            writer.writerow(cells)
        return out.getvalue()


def _pick(header: list[str], options: Mapping[str, tuple[str, ...]], what: str, source: str) -> tuple[str, list[int]]:
    found = [(unit, cols) for unit, cols in options.items() if all(c in header for c in cols)]
    if len(found) > 1:
        raise CalibrationError(f"{source}: {what} are given twice, in {' and '.join(u for u, _ in found)}")
    if not found:
        expected = " or ".join(",".join(cols) for cols in options.values())
        raise CalibrationError(f"{source}: no {what} columns; expected {expected} (found {','.join(header)})")
    unit, cols = found[0]
    return unit, [header.index(c) for c in cols]


def csv_rows(path: str | Path) -> tuple[list[str], list[list[str]]]:
    """A CSV file's header (stripped) and its non-empty rows; ``CalibrationError`` if unreadable or empty."""
    try:
        text = Path(path).read_text()
    except OSError as error:
        raise CalibrationError(f"cannot read {path}: {error.strerror}") from None
    rows = [row for row in csv.reader(io.StringIO(text)) if row and any(cell.strip() for cell in row)]
    if not rows:
        raise CalibrationError(f"{path} is empty")
    return [cell.strip() for cell in rows[0]], rows


def read_csv(path: str | Path, need_points: bool = True) -> PoseData:
    """Read pose data; ``CalibrationError`` names the first problem (file, row, column)."""
    source = str(path)
    header, rows = csv_rows(path)
    angle_unit, angle_index = _pick(header, ANGLE_COLUMNS, "angle", source)
    setups = need_points and "surface" in header
    if need_points and not setups and any(c in header for c in SETUP_COLUMNS):
        raise CalibrationError(f"{source}: grid_x_mm, grid_y_mm and template need a surface column")
    with_points = need_points and (not setups or any(c in header for cols in POINT_COLUMNS.values() for c in cols))
    point_unit, point_index = _pick(header, POINT_COLUMNS, "point", source) if with_points else (None, [])
    column = {name: header.index(name) for name in SETUP_COLUMNS if name in header}
    angles, points, surfaces, grids, templates = [], [], [], [], []
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise CalibrationError(f"{source} row {number}: {len(row)} values for {len(header)} columns")
        where = f"{source} row {number}"
        angles.append(numbers_in(row, angle_index, where, required=True))
        points.append(numbers_in(row, point_index, where, required=not setups) if with_points else [])
        if setups:
            text_of = lambda name: row[column[name]].strip() if name in column else ""  # noqa: E731
            grid_index = [column[c] for c in ("grid_x_mm", "grid_y_mm") if c in column]
            grid = numbers_in(row, grid_index, where, required=False) if len(grid_index) == 2 else [np.nan, np.nan]
            surfaces.append(text_of("surface"))
            grids.append(grid)
            templates.append(text_of("template"))
            _check_kind(where, bool(np.isfinite(points[-1]).all()) if with_points else False, surfaces[-1],
                        bool(np.isfinite(grid).all()), templates[-1])
    if not angles:
        raise CalibrationError(f"{source} has a header but no poses")
    angles_array = np.array(angles)
    if angle_unit == "rad":
        if np.abs(angles_array).max() > RADIANS_PLAUSIBLE_MAX:
            raise CalibrationError(f"{source}: values up to {np.abs(angles_array).max():.1f} in _rad columns look "
                                   "like degrees; name the columns base_deg,left_deg,right_deg")
        angles_array = np.degrees(angles_array)
    points_array = None
    if with_points:
        points_array = np.array(points, dtype=float).reshape(-1, 3)
        measured = np.isfinite(points_array).all(axis=1)
        if point_unit == "m":
            if measured.any() and np.abs(points_array[measured]).max() > METRES_PLAUSIBLE_MAX:
                raise CalibrationError(f"{source}: values up to {np.abs(points_array[measured]).max():.1f} in _m "
                                       "columns look like millimetres; name the columns x_mm,y_mm,z_mm")
            points_array = points_array * 1000.0
        elif measured.any() and np.abs(points_array[measured]).max() < METRES_PLAUSIBLE_MAX:
            raise CalibrationError(f"{source}: all values in _mm columns are below 1 mm: they look like metres; "
                                   "name the columns x_m,y_m,z_m")
        # The same pose twice among the measured points is a copy, not a measurement (a contact
        # probed twice at one spot can read the same 12-bit angles, and counts twice).
        rows_measured = np.flatnonzero(measured)
        _, first, counts = np.unique(np.round(angles_array[rows_measured], 9), axis=0, return_index=True,
                                     return_counts=True)
        if np.any(counts > 1):
            duplicate = int(rows_measured[sorted(first[counts > 1])[0]])
            raise CalibrationError(f"{source} row {duplicate + 2}: the same pose appears {counts.max()} times")
    if not setups:
        return PoseData(angles_array, points_array)
    return PoseData(angles_array, points_array, tuple(surfaces), np.array(grids, dtype=float), tuple(templates))


def numbers_in(row: list[str], index: list[int], where: str, required: bool) -> list[float]:
    """The cells as numbers; all empty gives NaNs where that is allowed."""
    cells = [row[i].strip() for i in index]
    if not required and all(not c for c in cells):
        return [np.nan] * len(index)
    try:
        values = [float(c) for c in cells]
    except ValueError:
        raise CalibrationError(f"{where}: a value is not a number") from None
    if not all(math.isfinite(v) for v in values):  # (per row: numpy's per-call cost was a quarter of a 1e4-pose fit)
        raise CalibrationError(f"{where}: NaN or infinite value")
    return values


def _check_kind(where: str, point: bool, surface: str, hole: bool, template: str) -> None:
    kinds = {"a measured point": point and not surface and not hole and not template,
             "a contact": bool(surface) and not point and not hole and not template,
             "a hole": hole and bool(surface) and bool(template) and not point}
    if not any(kinds.values()):
        raise CalibrationError(f"{where}: a row is a measured point (x, y, z), a contact (surface) or a hole "
                               "(surface, grid_x_mm, grid_y_mm, template), with the other cells empty")
