"""A geometry is refused when no Swift Pro can be it: out of its tolerances, or unable to close its
loops where the firmware lets the arm go."""
import pytest

from swiftpro_ros.kinematics import plausibility
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim.truth import perturbed_geometry


@pytest.mark.parametrize("mode", list(Mode))
def test_nominal_arms_of_every_mode_are_plausible(mode):
    assert plausibility.problems(Geometry.nominal(mode), mode) == []


def test_manufactured_arms_even_twice_as_far_off_as_usual_are_plausible():
    assert all(plausibility.problems(perturbed_geometry(seed, scale=2.0)) == [] for seed in range(30))


def test_an_angle_fitted_in_radians_read_as_degrees_is_refused_by_name():
    found = plausibility.problems(Geometry.nominal().with_values(left_offset_deg=28.6))
    assert len(found) == 1 and found[0].startswith("left_offset_deg = 28.600 is +28.600 from nominal")


def test_a_geometry_whose_loops_cannot_close_in_the_workspace_is_refused_naming_the_loop():
    short_rod = Geometry.nominal().with_values(connecting_rod_mm=Geometry.nominal()["connecting_rod_mm"] - 7.0)
    found = plausibility.problems(short_rod)
    assert len(found) == 1 and "loops cannot close" in found[0] and "loop '" in found[0]


def test_the_workspace_grid_is_what_the_firmware_allows():
    poses = plausibility.workspace_poses()
    assert len(poses) > 200
    assert poses[:, 1].min() == 0.0 and poses[:, 1].max() > 120.0
