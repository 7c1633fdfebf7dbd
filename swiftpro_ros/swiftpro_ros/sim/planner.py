"""A motion planner's look-ahead, as both firmwares' planners do it: consecutive moves are joined
without a halt where the junction allows, and the last move queued always ends at rest.

Each move is a block: a path length in the planner's own units (joint degrees on 3.2.0, planner
units on 4.x), a cruise speed, an acceleration and the highest speed it may be entered with (the
junction rule of the firmware's planner: Marlin's jerk on 3.2.0, Grbl's junction deviation on 4.x).
Entry and exit speeds are planned over the queue backward (each block must be able to stop by the
end of the queue) and forward (each block can only gain what its acceleration allows), as both
planners' ``recalculate`` do; a block that has started keeps its speed now.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Profile:
    """Accelerate from ``entry`` to ``peak``, cruise, decelerate to ``exit`` over ``length``."""

    length: float
    entry: float
    peak: float
    exit: float
    accel: float

    @staticmethod
    def plan(length: float, entry: float, nominal: float, exit: float, accel: float) -> Profile:
        """The fastest profile within ``nominal`` that joins the two speeds (exit lowered if the
        length cannot brake to it from ``entry``)."""
        exit = min(exit, math.sqrt(entry * entry + 2.0 * accel * length))
        exit = max(exit, math.sqrt(max(entry * entry - 2.0 * accel * length, 0.0)))  # it cannot brake harder
        peak = min(max(nominal, entry, exit), math.sqrt((2.0 * accel * length + entry * entry + exit * exit) / 2.0))
        peak = max(peak, entry, exit)
        return Profile(length, entry, peak, exit, accel)

    @property
    def _ramps(self) -> tuple[float, float, float]:
        """Seconds accelerating, cruising and decelerating."""
        up = (self.peak - self.entry) / self.accel
        down = (self.peak - self.exit) / self.accel
        ramp_length = (self.peak ** 2 - self.entry ** 2 + self.peak ** 2 - self.exit ** 2) / (2.0 * self.accel)
        cruise = max(self.length - ramp_length, 0.0) / self.peak if self.peak > 0 else 0.0
        return up, cruise, down

    @property
    def duration(self) -> float:
        return sum(self._ramps)

    def distance_at(self, t: float) -> float:
        up, cruise, down = self._ramps
        t = min(max(t, 0.0), up + cruise + down)
        a = self.accel
        if t <= up:
            return self.entry * t + 0.5 * a * t * t
        done = self.entry * up + 0.5 * a * up * up
        if t <= up + cruise:
            return done + self.peak * (t - up)
        done += self.peak * cruise
        s = t - up - cruise
        return min(done + self.peak * s - 0.5 * a * s * s, self.length)

    def speed_at(self, t: float) -> float:
        up, cruise, down = self._ramps
        if t <= 0:
            return self.entry
        if t <= up:
            return self.entry + self.accel * t
        if t <= up + cruise:
            return self.peak
        return max(self.peak - self.accel * (t - up - cruise), self.exit)


@dataclass(frozen=True)
class Block:
    """What the planner knows of a move."""

    length: float
    nominal: float  # cruise speed, length units per second
    accel: float  # length units per second squared
    max_entry: float  # the junction rule's limit with the block before it


def entry_speeds(blocks: list[Block], first_entry: float) -> list[float]:
    """Each block's entry speed (the next one's is its exit; the last block ends at rest), with the
    first block's entry fixed (it has started, or the arm stands still before it)."""
    n = len(blocks)
    entries = [0.0] * (n + 1)  # entries[n]: the rest the queue ends in
    for k in range(n - 1, 0, -1):  # backward: every block can still stop by the end of the queue
        b = blocks[k]
        # A junction is never passed faster than either block's own speed.
        entries[k] = min(b.max_entry, b.nominal, blocks[k - 1].nominal,
                         math.sqrt(entries[k + 1] ** 2 + 2.0 * b.accel * b.length))
    entries[0] = first_entry
    for k in range(n):  # forward: a block only gains what its acceleration allows
        b = blocks[k]
        entries[k + 1] = min(entries[k + 1], math.sqrt(entries[k] ** 2 + 2.0 * b.accel * b.length))
    return entries


def deviation_junction_speed(previous: np.ndarray, direction: np.ndarray, accel: float, deviation: float,
                             nominal: float) -> float:
    """Grbl's junction rule (4.x): the speed at which a circle ``deviation`` from the corner,
    tangent to both moves, is followed at the acceleration; straight on: the cruise speed."""
    cos_theta = -float(np.dot(_unit(previous), _unit(direction)))  # theta: the angle at the corner
    if cos_theta > 0.999999:
        return 0.0  # a full reversal
    if cos_theta < -0.999999:
        return nominal
    sin_half = math.sqrt(0.5 * (1.0 - cos_theta))
    return min(nominal, math.sqrt(accel * deviation * sin_half / (1.0 - sin_half)))


def jerk_junction_speed(previous: np.ndarray, direction: np.ndarray, nominal: float, jerk: float) -> float:
    """Marlin's junction rule (3.2.0, three joint axes): the highest common speed at which the
    velocity of the first two axes together, and of the third, jump by no more than ``jerk``."""
    jump = _unit(direction) - _unit(previous)  # per unit of speed
    largest = max(float(np.hypot(jump[0], jump[1])), abs(float(jump[2])))
    return nominal if largest <= 1e-12 else min(nominal, jerk / largest)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    return np.asarray(v, dtype=float) / norm if norm > 0 else np.zeros_like(np.asarray(v, dtype=float))
