"""What a real Swift Pro does that no rigid-link geometry holds: the simulated arm's errors outside
the calibration's 24 parameters. All zero (``NONE``) is the rigid model's world; ``drawn(seed)``
gives a realistic arm.

Magnitudes, one sigma unless said (our reading of the sources; not measured on a Swift Pro):
- magnetic encoder eccentricity: a once-per-revolution error of the reading, amplitude ~0.2 deg
  (a 12-bit magnetic encoder's integral non-linearity with a magnet slightly off its axis is a few
  tenths of a degree; the AS5600 class states up to about 1 deg uncorrected);
- drive backlash: a dead band of ~0.15 deg per joint (belt and gear drives of hobby-grade arms,
  0.1-0.5 deg): the joint lags the motor by half of it, against the direction of its last move;
- gravity sag: the tool drops ~0.3 mm at full reach, growing with the reach squared (the compliance
  of joints and links under the arm's own weight, the dominant non-geometric error of small arms in
  the non-geometric calibration literature, e.g. Judd and Knasinski 1990);
- a base not quite level: its axis leans ~0.1 deg about x and about y (seen by the tracker as a
  tilt of the whole arm; the tracker-frame option absorbs it, the geometry alone cannot).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FULL_REACH_MM = 350.0


@dataclass(frozen=True)
class UnmodelledErrors:
    encoder_amplitude_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # once-per-revolution error (B, L, R)
    encoder_phase_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    backlash_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # dead band of each drive
    sag_mm: float = 0.0  # how far the tool drops at full reach (grows with reach squared)
    base_tilt_deg: tuple[float, float] = (0.0, 0.0)  # the base axis' lean about x and y

    def encoder_error_deg(self, joint_deg: np.ndarray) -> np.ndarray:
        """What each encoder adds to the true joint angle (degrees), for angles (..., 3)."""
        amplitude, phase = np.asarray(self.encoder_amplitude_deg), np.asarray(self.encoder_phase_deg)
        return amplitude * np.sin(np.radians(np.asarray(joint_deg, dtype=float) + phase))

    def joint_from_reading(self, reading_deg: np.ndarray) -> np.ndarray:
        """The true joint angles whose encoder readings are ``reading_deg`` (a few fixed-point steps)."""
        reading = np.asarray(reading_deg, dtype=float)
        joint = reading.copy()
        for _ in range(4):  # the error's slope is ~1e-3 per degree: converges at once
            joint = reading - self.encoder_error_deg(joint)
        return joint

    def backlash_lag_deg(self, last_direction: np.ndarray) -> np.ndarray:
        """What the joints lag behind the motors, given the sign of each joint's last move."""
        return -0.5 * np.asarray(self.backlash_deg) * np.sign(last_direction)

    def deform(self, points_mm: np.ndarray) -> np.ndarray:
        """Where the tool really is, from where the rigid mechanism would put it: sag, then the tilt."""
        points = np.array(points_mm, dtype=float, copy=True)
        reach = np.hypot(points[..., 0], points[..., 1])
        points[..., 2] -= self.sag_mm * (reach / FULL_REACH_MM) ** 2
        ax, ay = np.radians(self.base_tilt_deg)
        rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
        ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
        return points @ (ry @ rx).T

    @property
    def any(self) -> bool:
        return self != NONE


NONE = UnmodelledErrors()


def drawn(seed: int, scale: float = 1.0) -> UnmodelledErrors:
    """A realistic arm's unmodelled errors (see the module's magnitudes), from a seed."""
    rng = np.random.default_rng(10_000 + seed)
    return UnmodelledErrors(
        encoder_amplitude_deg=tuple(np.abs(rng.normal(0.2, 0.07, 3)) * scale),
        encoder_phase_deg=tuple(rng.uniform(0.0, 360.0, 3)),
        backlash_deg=tuple(np.abs(rng.normal(0.15, 0.05, 3)) * scale),
        sag_mm=float(abs(rng.normal(0.3, 0.1)) * scale),
        base_tilt_deg=tuple(rng.normal(0.0, 0.1, 2) * scale),
    )
