"""Errors of the pure core; each says what failed in words a user can act on."""
from __future__ import annotations


class SwiftproError(Exception):
    """Base of every error this package raises on purpose."""


class UnreachableError(SwiftproError, ValueError):
    """A target breaks one of the firmware's reachability rules."""


class LoopClosureError(SwiftproError, ValueError):
    """The vector-loop model cannot close for some poses (outside the mechanism's range, singular)."""

    def __init__(self, message: str, poses: list[int]) -> None:
        super().__init__(message)
        self.poses = poses


class GeometryFileError(SwiftproError, ValueError):
    """A geometry or calibration file is missing, malformed or names unknown parameters."""


class RegionError(SwiftproError, ValueError):
    """Angles that cannot make a sampled region (not numbers, or no degrees), or a stored region that is none."""


class SimulatorError(SwiftproError):
    """The simulated arm cannot be served as asked (its link's place is taken or missing)."""


class ProbeError(SwiftproError):
    """A probing move touched nothing within its depth (the arm is back where it started)."""


class TrajectoryError(SwiftproError, ValueError):
    """A trajectory the driver cannot follow: bad times or names, or a point out of reach."""


class SpeedError(SwiftproError, ValueError):
    """A speed outside the range a move may have, or too slow for the move to end within its timeout."""
