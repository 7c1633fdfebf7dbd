"""Pose data: drive angles as the firmware reports them, and what was measured at each pose.

CSV columns carry their units: angles ``base_deg,left_deg,right_deg`` (or ``_rad``), points
``x_mm,y_mm,z_mm`` (or ``_m``). Anything else, NaN, duplicated poses and unit mix-ups (millimetre
values in ``_m`` columns) are refused with a one-line reason.

Without a tracker a pose can instead say what the tool touched (``setups.py``): a ``surface``
column names the surface of a contact (the point itself unknown); with ``grid_x_mm,grid_y_mm`` and
``template`` it is a template's hole the tip was seated in (the hole's coordinates in the template,
the template lying on that surface, which placement of the template). A row is one of the three
kinds: a point, a contact, or a hole; the cells of the others are empty.

A camera's view of the marker on the tool is a fourth kind (``camera_views.py`` makes them from
detections): the marker's centre in the camera's optical frame, ``marker_x_mm,marker_y_mm,
marker_z_mm`` (z along the line of sight); ``wrist_deg``, the wrist servo's angle as sent (90:
straight ahead), which turns the marker about the tool point; and the centre's covariance's upper
triangle, ``marker_xx_mm2,marker_xy_mm2,marker_xz_mm2,marker_yy_mm2,marker_yz_mm2,marker_zz_mm2``
(depth is far noisier than the image plane, and the covariance says so). An optional
``view_stamp_s`` says when each view's picture was taken (s, any one clock): the views' order in
time, for the test of a camera that moved between them (``camera_moved.py``).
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
VIEW_COLUMNS = ("marker_x_mm", "marker_y_mm", "marker_z_mm", "wrist_deg")
VIEW_COVARIANCE_COLUMNS = ("marker_xx_mm2", "marker_xy_mm2", "marker_xz_mm2", "marker_yy_mm2", "marker_yz_mm2",
                           "marker_zz_mm2")
# When each view's picture was taken (s, any clock): the views' order in time, whatever the rows'
# order, for the test of a camera that moved between them (``camera_moved``). Optional.
VIEW_STAMP_COLUMN = "view_stamp_s"
_UPPER = (np.array([0, 0, 0, 1, 1, 2]), np.array([0, 1, 2, 1, 2, 2]))


def covariance_from_upper(upper: np.ndarray) -> np.ndarray:
    """(N, 6) upper triangles (xx, xy, xz, yy, yz, zz) -> (N, 3, 3) symmetric matrices."""
    out = np.zeros((len(upper), 3, 3))
    out[:, _UPPER[0], _UPPER[1]] = upper
    out[:, _UPPER[1], _UPPER[0]] = upper
    return out


def upper_of(covariance: np.ndarray) -> np.ndarray:
    """(N, 3, 3) -> (N, 6): the upper triangle in the columns' order."""
    return covariance[:, _UPPER[0], _UPPER[1]]


@dataclass(frozen=True)
class PoseData:
    angles_deg: np.ndarray  # (N, 3) B, L, R as the firmware reports them
    points_mm: np.ndarray | None = None  # (N, 3) measured tool points (tracker or robot frame); NaN: none
    surface: tuple[str, ...] | None = None  # per pose: the surface touched or under the template ("": none)
    grid_mm: np.ndarray | None = None  # (N, 2) the hole's x, y in its template, mm (NaN: not a hole)
    template: tuple[str, ...] | None = None  # per pose: which placement of the template ("": none)
    view_mm: np.ndarray | None = None  # (N, 3) the marker's centre in the camera's frame, mm (NaN: not a view)
    view_covariance_mm2: np.ndarray | None = None  # (N, 6) its covariance's upper triangle, mm^2
    wrist_deg: np.ndarray | None = None  # (N,) the wrist servo's angle as sent at a view, deg (90: ahead)
    view_stamp_s: np.ndarray | None = None  # (N,) when a view's picture was taken, s (NaN: not said)

    def __post_init__(self) -> None:
        if self.angles_deg.ndim != 2 or self.angles_deg.shape[1] != 3:
            raise CalibrationError("angles must be an N x 3 array")
        if self.points_mm is not None and self.points_mm.shape != self.angles_deg.shape:
            raise CalibrationError("there must be one measured point per pose")
        n = len(self.angles_deg)
        if any(v is not None and len(v) != n for v in (self.surface, self.grid_mm, self.template, self.view_mm,
                                                       self.view_covariance_mm2, self.wrist_deg, self.view_stamp_s)):
            raise CalibrationError("surface, grid, template and the camera's views need one entry per pose")
        if not ((self.view_mm is None) == (self.view_covariance_mm2 is None) == (self.wrist_deg is None)):
            raise CalibrationError("a camera's view needs the marker's position, its covariance and the wrist's angle")

    def __len__(self) -> int:
        return len(self.angles_deg)

    @property
    def has_setups(self) -> bool:
        """Whether any pose is a contact, a hole or a camera's view (not a measured point)."""
        return (self.surface is not None and any(self.surface)) or bool(self.is_view.any())

    @property
    def is_point(self) -> np.ndarray:
        if self.points_mm is None:
            return np.zeros(len(self), dtype=bool)
        return np.isfinite(self.points_mm).all(axis=1)

    @property
    def is_hole(self) -> np.ndarray:
        return np.zeros(len(self), dtype=bool) if self.grid_mm is None else np.isfinite(self.grid_mm).all(axis=1)

    @property
    def is_view(self) -> np.ndarray:
        if self.view_mm is None or self.view_covariance_mm2 is None or self.wrist_deg is None:
            return np.zeros(len(self), dtype=bool)
        return (np.isfinite(self.view_mm).all(axis=1) & np.isfinite(self.view_covariance_mm2).all(axis=1)
                & np.isfinite(self.wrist_deg))

    @property
    def is_contact(self) -> np.ndarray:
        if self.surface is None:
            return np.zeros(len(self), dtype=bool)
        return np.array([bool(s) for s in self.surface]) & ~self.is_hole

    @property
    def measurements(self) -> int:
        """Measured coordinates: three per point, hole or view, one per contact (its height on the surface)."""
        return int(3 * np.sum(self.is_point | self.is_hole | self.is_view) + np.sum(self.is_contact))

    def subset(self, index: np.ndarray) -> PoseData:
        def pick(values):
            if values is None:
                return None
            return values[index] if isinstance(values, np.ndarray) else tuple(values[i] for i in np.atleast_1d(index))
        return PoseData(self.angles_deg[index], pick(self.points_mm), pick(self.surface), pick(self.grid_mm),
                        pick(self.template), pick(self.view_mm), pick(self.view_covariance_mm2),
                        pick(self.wrist_deg), pick(self.view_stamp_s))

    def joined(self, other: PoseData) -> PoseData:
        """These poses, then ``other``'s (a column one of them lacks: none for its poses)."""
        n, m = len(self), len(other)

        def points(d: PoseData, k: int) -> np.ndarray:
            return d.points_mm if d.points_mm is not None else np.full((k, 3), np.nan)

        def views(d: PoseData, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            if d.view_mm is None or d.view_covariance_mm2 is None or d.wrist_deg is None:
                return np.full((k, 3), np.nan), np.full((k, 6), np.nan), np.full(k, np.nan)
            return d.view_mm, d.view_covariance_mm2, d.wrist_deg
        with_views = self.view_mm is not None or other.view_mm is not None
        with_stamps = self.view_stamp_s is not None or other.view_stamp_s is not None

        def stamps(d: PoseData, k: int) -> np.ndarray:
            return d.view_stamp_s if d.view_stamp_s is not None else np.full(k, np.nan)
        (mine, my_cov, my_wrist), (theirs, their_cov, their_wrist) = views(self, n), views(other, m)
        return PoseData(np.vstack([self.angles_deg, other.angles_deg]),
                        None if self.points_mm is None and other.points_mm is None
                        else np.vstack([points(self, n), points(other, m)]),
                        tuple(self.surface or ("",) * n) + tuple(other.surface or ("",) * m),
                        np.vstack([self.grid_mm if self.grid_mm is not None else np.full((n, 2), np.nan),
                                   other.grid_mm if other.grid_mm is not None else np.full((m, 2), np.nan)]),
                        tuple(self.template or ("",) * n) + tuple(other.template or ("",) * m),
                        np.vstack([mine, theirs]) if with_views else None,
                        np.vstack([my_cov, their_cov]) if with_views else None,
                        np.concatenate([my_wrist, their_wrist]) if with_views else None,
                        np.concatenate([stamps(self, n), stamps(other, m)]) if with_stamps else None)

    @property
    def view_order(self) -> np.ndarray | None:
        """The views (indices among them, in row order) in the order their pictures were taken;
        None when a view's time is not said (the rows' order is no evidence of time)."""
        if self.view_stamp_s is None:
            return None
        stamps = self.view_stamp_s[self.is_view]
        if not np.isfinite(stamps).all():
            return None
        return np.argsort(stamps, kind="stable")

    def to_csv(self) -> str:
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        header = list(ANGLE_COLUMNS["deg"]) + (list(POINT_COLUMNS["mm"]) if self.points_mm is not None else [])
        setups = self.has_setups
        views = self.view_mm is not None and self.view_covariance_mm2 is not None and self.wrist_deg is not None
        stamped = views and self.view_stamp_s is not None
        writer.writerow(header + (list(SETUP_COLUMNS) if setups else [])
                        + (list(VIEW_COLUMNS + VIEW_COVARIANCE_COLUMNS) if views else [])
                        + ([VIEW_STAMP_COLUMN] if stamped else []))

        def number(v: float) -> str:
            return f"{v:.6f}" if np.isfinite(v) else ""
        for i in range(len(self)):
            row = list(self.angles_deg[i]) + (list(self.points_mm[i]) if self.points_mm is not None else [])
            cells = [number(v) for v in row]
            if setups:
                grid = self.grid_mm[i] if self.grid_mm is not None else (np.nan, np.nan)
                cells += [self.surface[i] if self.surface is not None else "", number(grid[0]), number(grid[1]),
                          self.template[i] if self.template is not None else ""]
            if views:
                assert self.view_mm is not None and self.view_covariance_mm2 is not None  # views
                assert self.wrist_deg is not None  # views
                cells += [f"{v:.9g}" if np.isfinite(v) else "" for v in (*self.view_mm[i], self.wrist_deg[i],
                                                                          *self.view_covariance_mm2[i])]
            if stamped:
                assert self.view_stamp_s is not None  # stamped
                cells.append(f"{self.view_stamp_s[i]:.6f}" if np.isfinite(self.view_stamp_s[i]) else "")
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
    view_columns = VIEW_COLUMNS + VIEW_COVARIANCE_COLUMNS
    with_views = need_points and all(c in header for c in view_columns)
    if need_points and not with_views and any(c in header for c in view_columns):
        raise CalibrationError(f"{source}: a camera's views need all of {','.join(view_columns)}")
    view_index = [header.index(c) for c in view_columns] if with_views else []
    stamp_index = [header.index(VIEW_STAMP_COLUMN)] if with_views and VIEW_STAMP_COLUMN in header else []
    stamps: list[float] = []
    views: list[list[float]] = []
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
        if with_views:
            views.append(numbers_in(row, view_index, where, required=False))
            if stamp_index:
                stamps.extend(numbers_in(row, stamp_index, where, required=False))
        if setups:
            text_of = lambda name: row[column[name]].strip() if name in column else ""  # noqa: E731
            grid_index = [column[c] for c in ("grid_x_mm", "grid_y_mm") if c in column]
            grid = numbers_in(row, grid_index, where, required=False) if len(grid_index) == 2 else [np.nan, np.nan]
            surfaces.append(text_of("surface"))
            grids.append(grid)
            templates.append(text_of("template"))
            _check_kind(where, bool(np.isfinite(points[-1]).all()) if with_points else False, surfaces[-1],
                        bool(np.isfinite(grid).all()), templates[-1],
                        bool(np.isfinite(views[-1]).all()) if with_views else False)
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
    if with_views and not setups:
        raise CalibrationError(f"{source}: a camera's views come with the setup columns ({','.join(SETUP_COLUMNS)}), "
                               "as swiftpro collect writes them")
    if not setups:
        return PoseData(angles_array, points_array)
    view_array = np.array(views, dtype=float).reshape(-1, len(view_columns)) if with_views else None
    if view_array is not None:
        _check_covariances(source, view_array[:, len(VIEW_COLUMNS):])
    return PoseData(angles_array, points_array, tuple(surfaces), np.array(grids, dtype=float), tuple(templates),
                    None if view_array is None else view_array[:, :3],
                    None if view_array is None else view_array[:, len(VIEW_COLUMNS):],
                    None if view_array is None else view_array[:, 3],
                    np.array(stamps, dtype=float) if stamp_index else None)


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


def _check_kind(where: str, point: bool, surface: str, hole: bool, template: str, view: bool = False) -> None:
    kinds = {"a measured point": point and not surface and not hole and not template and not view,
             "a contact": bool(surface) and not point and not hole and not template and not view,
             "a hole": hole and bool(surface) and bool(template) and not point and not view,
             "a camera's view": view and not point and not surface and not hole and not template}
    if not any(kinds.values()):
        raise CalibrationError(f"{where}: a row is a measured point (x, y, z), a contact (surface), a hole "
                               "(surface, grid_x_mm, grid_y_mm, template) or a camera's view (marker_x_mm... and "
                               "its covariance), with the other cells empty")


def _check_covariances(source: str, uppers: np.ndarray) -> None:
    """Every view's covariance symmetric positive definite (else its weight is no weight)."""
    rows = np.flatnonzero(np.isfinite(uppers).all(axis=1))
    if not len(rows):
        return
    smallest = np.linalg.eigvalsh(covariance_from_upper(uppers[rows]))[:, 0]
    bad = rows[smallest <= 0.0]
    if len(bad):
        raise CalibrationError(f"{source} row {int(bad[0]) + 2}: the marker's covariance is not positive definite")
