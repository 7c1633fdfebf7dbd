"""What the firmware's open-loop stepping does to the encoders' reading, learnt from the arm itself.

The firmware takes the encoders' reading as its position at start-up and at every ``M17``, then
steps open loop: a joint commanded to c reads r = c + k + e(c) once still, k the encoders' error
where it last read them (and the backlash of the approach), e their error here, a function of the
angle with harmonics once and twice per revolution. The steppers are the reference: after each move
(approached from the same side, so the backlash is the same) the driver has a pair (c, r), and the
relation is fitted per joint from those since the last reading. A calibration says which reading
puts the tool on target (its model is exact from readings to tool, however it splits the error
between encoders and geometry); this says which command gives that reading.
"""
from __future__ import annotations

import numpy as np

# Per joint: how many pairs, and how wide a spread of angles, each harmonic needs before it is fitted.
FIRST_HARMONIC = (6, 45.0)
SECOND_HARMONIC = (12, 90.0)
MAX_PAIRS = 200  # the most recent ones


def _columns(angles_deg: np.ndarray, harmonics: int) -> np.ndarray:
    rad = np.radians(angles_deg)
    columns = [np.ones_like(rad)]
    for order in range(1, harmonics + 1):
        columns += [np.cos(order * rad), np.sin(order * rad)]
    return np.stack(columns, axis=-1)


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
            self._fits = []
            for joint in range(3):
                c = commanded[:, joint]
                spread = float(np.ptp(c))
                harmonics = 0
                for order, (pairs, degrees) in enumerate((FIRST_HARMONIC, SECOND_HARMONIC), start=1):
                    if len(c) >= pairs and spread >= degrees:
                        harmonics = order
                coefficients, *_ = np.linalg.lstsq(_columns(c, harmonics), read[:, joint] - c, rcond=None)
                self._fits.append((harmonics, coefficients))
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
