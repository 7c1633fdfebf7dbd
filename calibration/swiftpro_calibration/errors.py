"""Errors of the calibration library: each is one clear line for the user."""
from swiftpro_ros.errors import SwiftproError


class CalibrationError(SwiftproError, ValueError):
    """Bad input data or a problem that cannot be solved; the message says which and why."""
