import pytest

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.planning import candidate_poses
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import drawn


@pytest.fixture(scope="session")
def truth():
    return perturbed_geometry(7)


@pytest.fixture(scope="session")
def poses(truth) -> PoseData:
    """A rigid arm's data: what the geometry alone must fit to the noise floor."""
    angles = candidate_poses(400, seed=11)
    return PoseData(angles, measured_points(truth, angles, 0.02, seed=5))


@pytest.fixture(scope="session")
def realistic_poses(truth) -> PoseData:
    """The simulator's default arm: its unmodelled errors too (encoders, compliance, tilt)."""
    angles = candidate_poses(400, seed=11)
    return PoseData(angles, measured_points(truth, angles, 0.02, seed=5, errors=drawn(7)))
