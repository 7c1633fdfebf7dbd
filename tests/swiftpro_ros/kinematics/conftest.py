import numpy as np
import pytest

from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.geometry import NAMES, Geometry


@pytest.fixture(scope="session")
def reachable_angles() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random drive angles spread over the whole range the firmware accepts."""
    rng = np.random.default_rng(2026)
    base, left, right = rng.uniform(0, 180, 40000), rng.uniform(0, 136, 40000), rng.uniform(0, 120, 40000)
    ok = firmware.joint_reach(base, left, right) == firmware.Reach.OK
    return base[ok], left[ok], right[ok]


@pytest.fixture(scope="session")
def perturbed_geometry() -> Geometry:
    """A geometry off nominal by a few tenths of a mm / degree on every parameter."""
    rng = np.random.default_rng(7)
    return Geometry(Geometry.nominal().values + rng.normal(0.0, 0.3, len(NAMES)))
