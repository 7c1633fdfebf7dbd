"""Collecting a calibration data set from a pose plan: the plan's rows, when a pose counts as still
and settled, the collection folder (complete after every pose, resumable), and the progress line.

A plan row is one of three kinds, by the cells it fills:
- a tracked pose: ``x_mm,y_mm,z_mm`` (a target; the measuring device gives the point);
- a contact: ``x_mm,y_mm,z_mm`` and ``surface`` (probe from that point down onto the surface);
- a hole: ``surface,grid_x_mm,grid_y_mm,template`` (seat the tip there by hand, motors off);
- a camera's view: ``x_mm,y_mm,z_mm`` and ``wrist_deg`` (go there, turn the wrist, take the marker
  as the camera node measures it).

No ROS here: ``swiftpro collect`` feeds it what the topics and services bring.
"""
from __future__ import annotations

import csv
import fcntl
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swiftpro_calibration.data import VIEW_COLUMNS, VIEW_COVARIANCE_COLUMNS, VIEW_STAMP_COLUMN, csv_rows, numbers_in
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.pairing import STILL_TOLERANCE_DEG
from swiftpro_ros.files import write_atomic

POSES = "poses.csv"
PLAN = "plan.csv"
BAG = "recording"
LOCK = ".collect.lock"
COLUMNS = ("plan_row", "base_deg", "left_deg", "right_deg", "x_mm", "y_mm", "z_mm", "surface", "grid_x_mm",
           "grid_y_mm", "template")
# A collection with a camera's views has these too (the others' cells empty); one collected before
# the pictures' times were kept has all but the last, and goes on without them.
VIEW_CELLS = VIEW_COLUMNS + VIEW_COVARIANCE_COLUMNS + (VIEW_STAMP_COLUMN,)


@dataclass(frozen=True)
class PlanRow:
    kind: str  # "point", "contact", "hole" or "view"
    target_mm: np.ndarray | None  # where to go (a contact: where its descent starts), firmware frame
    surface: str = ""
    grid_mm: np.ndarray | None = None  # a hole's coordinates in its template
    template: str = ""
    wrist_deg: float | None = None  # a view's wrist angle (90: straight ahead)

    def describe(self) -> str:
        if self.kind == "hole":
            assert self.grid_mm is not None  # a hole has its grid
            return f"hole ({self.grid_mm[0]:g}, {self.grid_mm[1]:g}) mm of template {self.template} on {self.surface}"
        assert self.target_mm is not None  # a point or a contact has its target
        x, y, z = self.target_mm
        if self.kind == "view":
            return f"view at ({x:.1f}, {y:.1f}, {z:.1f}), wrist {self.wrist_deg:g} deg"
        return (f"contact on {self.surface} below ({x:.1f}, {y:.1f}, {z:.1f})" if self.kind == "contact"
                else f"pose at ({x:.1f}, {y:.1f}, {z:.1f})")


def read_plan_rows(path: str | Path) -> list[PlanRow]:
    """The rows of a plan CSV (``swiftpro_calibrate plan``); ``CalibrationError`` names the first bad one."""
    header, lines = csv_rows(path)
    known = {"x_mm", "y_mm", "z_mm", "base_deg", "left_deg", "right_deg", "surface", "grid_x_mm", "grid_y_mm",
             "template", "wrist_deg"}
    if not ({"x_mm", "y_mm", "z_mm"} <= set(header)
            or {"surface", "grid_x_mm", "grid_y_mm", "template"} <= set(header)):
        raise CalibrationError(f"{path}: no plan columns; expected x_mm,y_mm,z_mm (and surface for contacts) or "
                               f"surface,grid_x_mm,grid_y_mm,template (found {','.join(header)})")
    unknown = [c for c in header if c not in known]
    if unknown:
        raise CalibrationError(f"{path}: unknown column(s) {', '.join(unknown)}")
    rows = []
    for number, cells in enumerate(lines[1:], start=2):
        if len(cells) != len(header):
            raise CalibrationError(f"{path} row {number}: {len(cells)} values for {len(header)} columns")
        cell = {name: value.strip() for name, value in zip(header, cells)}

        def numbers(*names: str) -> np.ndarray | None:
            """The named cells as numbers; None when all of them are empty (or absent)."""
            if not any(cell.get(n, "") for n in names):
                return None
            return np.array(numbers_in([cell.get(n, "") for n in names], list(range(len(names))),
                                       f"{path} row {number}", required=True))
        numbers("base_deg", "left_deg", "right_deg")  # not used (the target is), but a plan says them right
        target, grid = numbers("x_mm", "y_mm", "z_mm"), numbers("grid_x_mm", "grid_y_mm")
        wrist = numbers("wrist_deg")
        surface, template = cell.get("surface", ""), cell.get("template", "")
        if wrist is not None:
            if target is None or grid is not None or surface or template or not 0.0 <= wrist[0] <= 180.0:
                raise CalibrationError(f"{path} row {number}: a view is a target (x, y, z) and a wrist_deg in "
                                       "0..180, the other cells empty")
            rows.append(PlanRow("view", target, wrist_deg=float(wrist[0])))
        elif grid is not None and surface and template and target is None:
            rows.append(PlanRow("hole", None, surface, grid, template))
        elif target is not None and grid is None and not template:
            rows.append(PlanRow("contact" if surface else "point", target, surface))
        else:
            raise CalibrationError(f"{path} row {number}: a row is a target (x, y, z), a contact (x, y, z and "
                                   "surface) or a hole (surface, grid_x_mm, grid_y_mm, template)")
    if not rows:
        raise CalibrationError(f"{path} has a header but no rows")
    return rows


@dataclass(frozen=True)
class Settling:
    """When a pose is taken: over the last ``window_s`` the angles stood still and the measured
    point no longer drifted."""

    window_s: float = 0.5  # s
    still_deg: float = STILL_TOLERANCE_DEG  # every reading within this of the others, deg
    min_points: int = 6  # measurements in the window at least
    drift_mm: float = 0.005  # the window's halves may differ by this beyond their noise, mm


@dataclass(frozen=True)
class Reading:
    angles_deg: np.ndarray  # (3,) B, L, R (a tracked pose: the mean over the window)
    point_mm: np.ndarray | None  # (3,) mean measured point over the window; None: a contact or a hole
    # A camera's view: the marker's centre in the camera's frame (3,) and its covariance's upper
    # triangle (6,), mm and mm^2 (``data.VIEW_COVARIANCE_COLUMNS``' order)
    view: tuple[np.ndarray, np.ndarray] | None = None
    stamp_s: float | None = None  # a view's picture: when it was taken (its header's stamp, s)


def settled_reading(angles: np.ndarray, points: np.ndarray, since_s: float, now_s: float,
                    settling: Settling = Settling()) -> Reading | None:
    """The pose's reading once it has settled, else None.

    ``angles`` rows (t, B, L, R) and ``points`` rows (t, x, y, z mm), both received since ``since_s``
    (the end of the move). The halves of the window are compared with a margin of three standard
    errors, so a noisy tracker that has settled passes and one still drifting does not.
    """
    held = still_angles(angles, since_s, now_s, settling)
    if held is None:
        return None
    start = now_s - settling.window_s
    p = points[points[:, 0] >= start] if len(points) else np.empty((0, 4))
    if len(p) < settling.min_points:
        return None
    middle = start + settling.window_s / 2
    first, second = p[p[:, 0] < middle, 1:], p[p[:, 0] >= middle, 1:]
    if len(first) < 2 or len(second) < 2:
        return None
    error = np.sqrt(first.var(axis=0, ddof=1) / len(first) + second.var(axis=0, ddof=1) / len(second))
    if np.any(np.abs(first.mean(axis=0) - second.mean(axis=0)) > settling.drift_mm + 3.0 * error):
        return None
    return Reading(held, p[:, 1:].mean(axis=0))


def still_angles(angles: np.ndarray, since_s: float, now_s: float,
                 settling: Settling = Settling()) -> np.ndarray | None:
    """The mean angles over the last ``window_s`` if the arm stood still through it (rows (t, B, L, R)
    received since ``since_s``), else None."""
    start = now_s - settling.window_s
    if start < since_s:
        return None
    a = angles[angles[:, 0] >= start, 1:] if len(angles) else np.empty((0, 3))
    if len(a) < 2 or np.ptp(a, axis=0).max() > settling.still_deg:
        return None
    return a.mean(axis=0)


class CollectionFolder:
    """``DIR/poses.csv`` (one row per recorded pose, with its plan row), ``DIR/plan.csv`` (the plan it
    was collected from) and one rosbag2 recording per session (``recording``, ``recording-2``, ...)."""

    def __init__(self, folder: str | Path, plan_text: str) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise CalibrationError(f"{self.folder} is not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)
        # Held while the folder is open: two collections into one folder would overwrite each other's rows.
        self._lock = (self.folder / LOCK).open("w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise CalibrationError(f"another collection is writing to {self.folder}") from None
        try:
            self._open(plan_text)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        self._lock.close()

    def __enter__(self) -> CollectionFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _open(self, plan_text: str) -> None:
        plan = self.folder / PLAN
        if plan.exists() and plan.read_text() != plan_text:
            raise CalibrationError(f"{self.folder} was collected from another plan ({plan}); choose another --out")
        self.rows: list[tuple[int, list[str]]] = self._read() if (self.folder / POSES).exists() else []
        if not plan.exists():
            write_atomic(plan, plan_text)

    @property
    def done(self) -> set[int]:
        return {row for row, _ in self.rows}

    def _read(self) -> list[tuple[int, list[str]]]:
        path = self.folder / POSES
        lines = [row for row in csv.reader(io.StringIO(path.read_text())) if row]
        if not lines or tuple(lines[0]) not in (COLUMNS, COLUMNS + VIEW_CELLS, COLUMNS + VIEW_CELLS[:-1]):
            raise CalibrationError(f"{path} is not a collection's poses.csv (expected the columns {','.join(COLUMNS)}, "
                                   "and with a camera's views theirs)")
        width = len(lines[0])
        rows = []
        for number, row in enumerate(lines[1:], start=2):
            try:
                if len(row) != width:
                    raise ValueError(row)
                [float(v) for v in row[len(COLUMNS):] if v]
                angles = np.array(row[1:4], dtype=float)
                point = [float(v) for v in row[4:7] if v]
                if not np.isfinite(angles).all() or not np.isfinite(point).all() or len(point) not in (0, 3):
                    raise ValueError(row)
                rows.append((int(row[0]), row[1:] + [""] * (len(COLUMNS) + len(VIEW_CELLS) - width)))
            except ValueError:
                raise CalibrationError(f"{path} row {number} is damaged; move the file away to start again") from None
        return rows

    def record(self, plan_row: int, reading: Reading, row: PlanRow | None = None) -> Path:
        """Add a pose (a contact's or a hole's with what its plan row says it touched); the file on
        disk is complete after every call (atomic rewrite)."""
        if plan_row in self.done:
            raise CalibrationError(f"plan row {plan_row} is recorded already")
        point = [f"{v:.6f}" for v in reading.point_mm] if reading.point_mm is not None else ["", "", ""]
        grid = [f"{v:g}" for v in row.grid_mm] if row is not None and row.grid_mm is not None else ["", ""]
        setup = [row.surface if row is not None else "", *grid, row.template if row is not None else ""]
        view = [""] * len(VIEW_CELLS)
        if reading.view is not None:
            if row is None or row.wrist_deg is None:
                raise CalibrationError(f"plan row {plan_row}: a view needs its plan row's wrist angle")
            centre, upper = reading.view
            stamp = f"{reading.stamp_s:.6f}" if reading.stamp_s is not None else ""
            view = [*(f"{v:.6f}" for v in centre), f"{row.wrist_deg:g}", *(f"{v:.9g}" for v in upper), stamp]
        self.rows.append((plan_row, [f"{v:.6f}" for v in reading.angles_deg] + point + setup + view))
        views = any(any(cells[len(COLUMNS) - 1:]) for _, cells in self.rows)
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(COLUMNS + VIEW_CELLS if views else COLUMNS)
        for number, cells in self.rows:
            writer.writerow([number, *(cells if views else cells[:len(COLUMNS) - 1])])
        return write_atomic(self.folder / POSES, out.getvalue())

    def new_bag(self) -> Path:
        """A recording folder no earlier session used."""
        path, k = self.folder / BAG, 1
        while path.exists():
            k += 1
            path = self.folder / f"{BAG}-{k}"
        return path


def duration(seconds: float) -> str:
    seconds = int(round(max(seconds, 0.0)))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else f"{rest // 60}:{rest % 60:02d}"


def progress_line(done: int, total: int, elapsed_s: float, done_this_session: int, width: int = 24) -> str:
    """``[#####-----] 12/80 poses, 0:41 elapsed, about 2:20 left`` (the estimate from this session's pace)."""
    filled = int(width * done / total) if total else width
    line = f"[{'#' * filled}{'-' * (width - filled)}] {done}/{total} poses, {duration(elapsed_s)} elapsed"
    if done_this_session:
        line += f", about {duration(elapsed_s / done_this_session * (total - done))} left"
    return line
