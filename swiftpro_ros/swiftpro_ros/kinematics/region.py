"""The sampled region: where recorded poses sampled the arm, so where a calibration's held-out
figure holds; beyond it the calibration extrapolates. The calibration file keeps it
(``to_dict``), and the driver says when a move goes beyond it.

A pose is in the region when its arm angles (L, R) lie within the span of the recorded poses' and
within ``EXTRAPOLATION_DEG`` of one of them. The base angle does not count: it turns the arm's
plane as a whole, and the mechanism's errors turn with it. Both conditions matter. Measured on
40-pose data sets of the simulated arm (benchmarks/bench_calibration.py): the largest errors on
new poses were at the arm angles' extremes the 40 poses had not reached (L of 127-130 deg where
the poses stopped at 117: 0.2-0.5 mm against 0.05 mm elsewhere), errors no held-out pose can show,
since every held-out pose lies where the data are; scored in the region the held-out figure was
within 25 % of the true error on 96-97 % of 153 arms (sd 9-10 %), on all new poses on 78-86 %.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from swiftpro_ros.errors import RegionError

# A pose whose arm angles (L, R) are farther than this from every recorded pose's is outside the
# sampled region.
EXTRAPOLATION_DEG = 15.0
# Planned poses (``planning.candidate_poses``) and the workspace the accuracy is mapped over
# (``accuracy.reachable_poses``) keep this from the joints' limits: no recorded pose reaches a limit,
# so a map that did would have its rows at the limits outside the region for every data set.
LIMIT_MARGIN_DEG = 3.0
# Distances are between cells of this size, recorded and asked poses each rounded to theirs (so the
# edge is sharp to about 1.4 cells): any number of poses costs the same.
CELL_DEG = 1.0
SPAN_LIMIT_DEG = 360.0  # arm angles spread wider than this are no drive angles (radians or garbage)


@dataclass(frozen=True)
class SampledRegion:
    low_deg: np.ndarray  # (2,) the recorded poses' least L and R
    high_deg: np.ndarray  # (2,) ... and greatest
    near: np.ndarray  # (cells L, cells R) bool over the span: within EXTRAPOLATION_DEG of a recorded pose

    @classmethod
    def of(cls, recorded_deg: np.ndarray) -> SampledRegion:
        """The region of recorded drive angles (N, 3) (base, left, right)."""
        arms = np.atleast_2d(np.asarray(recorded_deg, dtype=float))[:, 1:]
        if not len(arms):
            return cls(np.full(2, np.inf), np.full(2, -np.inf), np.zeros((0, 0), dtype=bool))
        if not np.all(np.isfinite(arms)):
            raise RegionError("a recorded arm angle is not a number: no sampled region")
        low, high = arms.min(axis=0), arms.max(axis=0)
        if np.any(high - low > SPAN_LIMIT_DEG):
            raise RegionError(f"recorded arm angles span {np.max(high - low):.0f} deg: no drive angles in degrees")
        shape = tuple(int(n) for n in np.rint((high - low) / CELL_DEG).astype(int) + 1)
        occupied = np.zeros(shape, dtype=bool)
        occupied[tuple(_cells(arms, low, shape).T)] = True
        return cls(low, high, _near_cells(occupied, EXTRAPOLATION_DEG / CELL_DEG))

    def contains(self, poses_deg: np.ndarray) -> np.ndarray:
        """(N,) bool: which of the drive angles (N, 3) lie in the region."""
        arms = np.atleast_2d(np.asarray(poses_deg, dtype=float))[:, 1:]
        inside = np.all((arms >= self.low_deg) & (arms <= self.high_deg), axis=1)
        cells = _cells(arms[inside], self.low_deg, self.near.shape)
        inside[inside] = self.near[cells[:, 0], cells[:, 1]]
        return inside

    def to_dict(self) -> dict:
        """The region as the calibration file keeps it: the span, and per row of L cells the runs
        of R cells near a recorded pose ([row, first, last], cells of ``CELL_DEG`` from the span's
        least angles)."""
        runs = []
        for row, cells in enumerate(self.near):
            edges = np.flatnonzero(np.diff(np.concatenate([[False], cells, [False]]).astype(np.int8)))
            runs += [[row, int(first), int(last) - 1] for first, last in zip(edges[::2], edges[1::2])]
        return {"left_deg": [float(self.low_deg[0]), float(self.high_deg[0])],
                "right_deg": [float(self.low_deg[1]), float(self.high_deg[1])],
                "within_deg_of_a_recorded_pose": EXTRAPOLATION_DEG, "cell_deg": CELL_DEG, "near_runs": runs}

    @classmethod
    def from_dict(cls, values: Any) -> SampledRegion:  # parsed YAML of any shape: checked below
        """The region ``to_dict`` wrote; ``RegionError`` for anything else."""
        try:
            low = np.array([values["left_deg"][0], values["right_deg"][0]], dtype=float)
            high = np.array([values["left_deg"][1], values["right_deg"][1]], dtype=float)
            runs = np.array(values["near_runs"], dtype=int).reshape(-1, 3)
            cell = float(values["cell_deg"])
        except (TypeError, KeyError, IndexError, ValueError) as error:
            raise RegionError(f"'sampled_region:' is not a region ({type(error).__name__}: {error})") from None
        if cell != CELL_DEG or not np.all(np.isfinite(low) & np.isfinite(high)) or np.any(high < low) \
                or np.any(high - low > SPAN_LIMIT_DEG):
            raise RegionError(f"'sampled_region:' spans L {low[0]}..{high[0]}, R {low[1]}..{high[1]} deg in cells of "
                              f"{cell} deg: no region of drive angles")
        shape = tuple(int(n) for n in np.rint((high - low) / CELL_DEG).astype(int) + 1)
        near = np.zeros(shape, dtype=bool)
        inside = (runs[:, 0] >= 0) & (runs[:, 0] < shape[0]) & (runs[:, 1] >= 0) & (runs[:, 1] <= runs[:, 2]) \
            & (runs[:, 2] < shape[1])
        if not inside.all():
            raise RegionError(f"'sampled_region:' has a run of cells beyond its span: {runs[~inside][0].tolist()}")
        for row, first, last in runs:
            near[row, first:last + 1] = True
        return cls(low, high, near)

    def span(self) -> str:
        return (f"L {self.low_deg[0]:.0f}..{self.high_deg[0]:.0f} deg, R {self.low_deg[1]:.0f}.."
                f"{self.high_deg[1]:.0f} deg")


def _cells(arms: np.ndarray, low: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """(N, 2) the cells of arm angles within the span starting at ``low``."""
    return np.clip(np.rint((arms - low) / CELL_DEG).astype(int), 0, np.array(shape) - 1)


def _near_cells(occupied: np.ndarray, radius: float) -> np.ndarray:
    """Cells whose centre is within ``radius`` cells of an occupied one's: per row offset, a run of
    columns found by prefix sums (a disk as a stack of runs)."""
    rows, columns = occupied.shape
    prefix = np.zeros((rows, columns + 1), dtype=np.int64)
    np.cumsum(occupied, axis=1, out=prefix[:, 1:])
    column = np.arange(columns)
    near = np.zeros_like(occupied)
    reach = int(np.floor(radius))
    for dy in range(-reach, reach + 1):
        if abs(dy) >= rows:
            continue
        half = int(np.floor(np.sqrt(radius ** 2 - dy ** 2)))
        hit = prefix[:, np.minimum(column + half + 1, columns)] - prefix[:, np.maximum(column - half, 0)] > 0
        if dy >= 0:  # cell (i, j) is near when row i + dy has an occupied cell within ``half`` columns of j
            near[:rows - dy] |= hit[dy:]
        else:
            near[-dy:] |= hit[:rows + dy]
    return near
