"""What the firmware's open-loop stepping does to the encoders' reading, learnt from the arm itself.

The firmware takes the encoders' reading as its position at start-up and at every ``M17``, then
steps open loop: a joint commanded to c reads r = c + k + e(c) once still, k the encoders' error
where it last read them (and the backlash of the approach), e their error here, a function of the
angle with harmonics once and twice per revolution. The steppers are the reference: after each move
(approached from the same side, so the backlash is the same) the driver has a pair (c, r), and the
relation is fitted per joint from those since the last reading. A calibration says which reading
puts the tool on target (its model is exact from readings to tool, however it splits the error
between encoders and geometry); this says which command gives that reading.

A pair can be false: on the maker's firmware 3.2.0 itself, one far-out pose read 0.35 deg off its
neighbours' relation in some runs and not in others (the arm stood elsewhere than the steps said),
and that one pair put the next targets 0.5 mm off. So the fit leaves out, one at a time, a pair the
fit without it (leave-one-out) misses by more than ``OUTLIER_COUNTS`` of the reading's 12-bit
counts and by more than ``OUTLIER_SPREADS`` of the pairs' own spread.
"""
from __future__ import annotations

import numpy as np

from swiftpro_ros.kinematics.firmware import ENCODER_STEP_DEG

# Per joint: how many pairs, and how wide a spread of angles, each harmonic needs before it is fitted.
FIRST_HARMONIC = (6, 45.0)
SECOND_HARMONIC = (12, 90.0)
MAX_PAIRS = 200  # the most recent ones
# A pair is left out when its leave-one-out miss is beyond both: six times the reading's own
# rounding (half a count), and this many of the pairs' spread (their median miss as a standard
# deviation). On 3.2.0 itself a good arm's pairs missed by at most 0.10 deg, a false one by 0.32-0.35.
OUTLIER_COUNTS = 3.0
OUTLIER_SPREADS = 3.0


def _columns(angles_deg: np.ndarray, harmonics: int) -> np.ndarray:
    rad = np.radians(angles_deg)
    columns = [np.ones_like(rad)]
    for order in range(1, harmonics + 1):
        columns += [np.cos(order * rad), np.sin(order * rad)]
    return np.stack(columns, axis=-1)


def _harmonics(commanded_deg: np.ndarray) -> int:
    """How many harmonics so many pairs over so wide a spread of angles can take."""
    harmonics = 0
    for order, (pairs, degrees) in enumerate((FIRST_HARMONIC, SECOND_HARMONIC), start=1):
        if len(commanded_deg) >= pairs and float(np.ptp(commanded_deg)) >= degrees:
            harmonics = order
    return harmonics


def _robust_fit(commanded_deg: np.ndarray, read_deg: np.ndarray) -> tuple[int, np.ndarray]:
    """One joint's relation (its harmonics and their coefficients), false pairs left out."""
    keep = np.ones(len(commanded_deg), dtype=bool)
    while True:
        c, offset = commanded_deg[keep], read_deg[keep] - commanded_deg[keep]
        harmonics = _harmonics(c)
        design = _columns(c, harmonics)
        coefficients, *_ = np.linalg.lstsq(design, offset, rcond=None)
        if len(c) <= design.shape[1] + 1:  # too few to tell a false pair from the rest
            return harmonics, coefficients
        leverage = np.einsum("ij,ji->i", design, np.linalg.pinv(design))
        miss = np.abs(offset - design @ coefficients) / np.maximum(1.0 - leverage, 1e-9)
        limit = max(OUTLIER_COUNTS * ENCODER_STEP_DEG, OUTLIER_SPREADS * 1.4826 * float(np.median(miss)))
        worst = int(np.argmax(miss))
        if miss[worst] <= limit:
            return harmonics, coefficients
        keep[np.flatnonzero(keep)[worst]] = False


class SteppingRelation:
    """Pairs of (commanded, read) angles (B, L, R, degrees) since the encoders were last read."""

    def __init__(self) -> None:
        self._commanded: list[np.ndarray] = []
        self._read: list[np.ndarray] = []
        self._fits: list[tuple[int, np.ndarray]] | None = None

    def clear(self) -> None:
        """The firmware read the encoders again: what was learnt holds no more."""
        self._commanded, self._read, self._fits = [], [], None

    def add(self, commanded_deg: np.ndarray, read_deg: np.ndarray) -> None:
        self._commanded = (self._commanded + [np.asarray(commanded_deg, dtype=float)])[-MAX_PAIRS:]
        self._read = (self._read + [np.asarray(read_deg, dtype=float)])[-MAX_PAIRS:]
        self._fits = None

    def __len__(self) -> int:
        return len(self._commanded)

    def _fitted(self) -> list[tuple[int, np.ndarray]]:
        if self._fits is None:
            commanded, read = np.array(self._commanded), np.array(self._read)
            self._fits = [_robust_fit(commanded[:, joint], read[:, joint]) for joint in range(3)]
        return self._fits

    def reading_of(self, commanded_deg: np.ndarray) -> np.ndarray:
        """What the encoders will read once the joints are commanded to ``commanded_deg``. Beyond
        the angles the pairs span, the harmonics are held at their edge value: fitted over part of
        a revolution, they are no guide outside it."""
        commanded = np.asarray(commanded_deg, dtype=float)
        seen = np.array(self._commanded)
        inside = np.clip(commanded, seen.min(axis=0), seen.max(axis=0))
        return commanded + np.array([_columns(inside[j], h) @ k for j, (h, k) in enumerate(self._fitted())])

    def command_for(self, reading_deg: np.ndarray) -> np.ndarray:
        """The command whose joints the encoders will read as ``reading_deg`` (without pairs: the
        reading itself, as the firmware's own position is after reading the encoders)."""
        reading = np.asarray(reading_deg, dtype=float)
        if not self._commanded:
            return reading.copy()
        command = reading.copy()
        for _ in range(6):  # the relation's slope is ~1e-2: a fixed point converges at once
            command = command - (self.reading_of(command) - reading)
        return command
