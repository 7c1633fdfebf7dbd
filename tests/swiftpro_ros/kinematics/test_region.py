"""The sampled region: within the recorded arm angles' span and near a recorded pose."""
import numpy as np
import pytest

from swiftpro_ros.errors import RegionError
from swiftpro_ros.kinematics.region import EXTRAPOLATION_DEG, SampledRegion


def poses(*arms: tuple[float, float], base: float = 90.0) -> np.ndarray:
    return np.array([[base, left, right] for left, right in arms])


def test_a_pose_beyond_the_recorded_span_is_outside_even_next_to_a_recorded_pose():
    region = SampledRegion.of(poses((40.0, 30.0), (60.0, 50.0), (80.0, 40.0)))
    assert region.contains(poses((78.0, 40.0)))[0]
    assert not region.contains(poses((83.0, 40.0)))[0]  # 3 deg from a recorded pose, but past the greatest L
    assert not region.contains(poses((60.0, 52.0)))[0]  # past the greatest R


def test_a_pose_in_a_gap_of_the_span_far_from_every_recorded_pose_is_outside():
    region = SampledRegion.of(poses((10.0, 10.0), (100.0, 100.0)))
    assert not region.contains(poses((55.0, 55.0)))[0]  # within the span, 64 deg from either
    assert region.contains(poses((20.0, 15.0), (92.0, 95.0))).all()


def test_the_base_angle_does_not_count():
    region = SampledRegion.of(poses((40.0, 30.0), (60.0, 50.0), base=20.0))
    assert region.contains(poses((50.0, 40.0), base=160.0))[0]


def test_the_region_agrees_with_exact_distances_but_within_one_and_a_half_degrees_of_its_edge():
    rng = np.random.default_rng(5)
    recorded = np.column_stack([rng.uniform(15, 165, 60), rng.uniform(0, 130, 60), rng.uniform(0, 115, 60)])
    queries = np.column_stack([rng.uniform(15, 165, 4000), rng.uniform(-5, 140, 4000), rng.uniform(-5, 125, 4000)])
    distance = np.sqrt(np.min(np.sum((queries[:, None, 1:] - recorded[None, :, 1:]) ** 2, axis=2), axis=1))
    span = np.all((queries[:, 1:] >= recorded[:, 1:].min(axis=0)) & (queries[:, 1:] <= recorded[:, 1:].max(axis=0)),
                  axis=1)
    clear = np.abs(distance - EXTRAPOLATION_DEG) > 1.5  # each side rounded to its 1-degree cell: sqrt(2) at most
    inside = SampledRegion.of(recorded).contains(queries)
    assert 0.2 < inside.mean() < 0.95  # both kinds were asked about
    assert np.array_equal(inside[clear], (span & (distance <= EXTRAPOLATION_DEG))[clear])


def test_no_recorded_pose_samples_nothing_and_one_samples_its_own_angles():
    assert not SampledRegion.of(np.zeros((0, 3))).contains(poses((50.0, 50.0))).any()
    one = SampledRegion.of(poses((50.0, 40.0)))
    assert one.contains(poses((50.0, 40.0)))[0] and not one.contains(poses((51.0, 40.0)))[0]
    assert one.span() == "L 50..50 deg, R 40..40 deg"


def test_angles_that_are_no_drive_angles_in_degrees_are_refused_in_one_line():
    with pytest.raises(RegionError, match="not a number"):
        SampledRegion.of(poses((50.0, float("nan"))))
    with pytest.raises(RegionError, match="no drive angles in degrees"):
        SampledRegion.of(poses((0.0, 10.0), (1e5, 10.0)))


def test_one_pose_may_be_asked_about_as_a_single_row():
    assert SampledRegion.of(poses((50.0, 40.0))).contains(np.array([90.0, 50.0, 40.0])).tolist() == [True]


def test_the_region_the_file_keeps_is_the_region():
    rng = np.random.default_rng(2)
    recorded = np.column_stack([rng.uniform(15, 165, 40), rng.uniform(0, 130, 40), rng.uniform(0, 115, 40)])
    region = SampledRegion.of(recorded)
    again = SampledRegion.from_dict(region.to_dict())
    assert np.array_equal(again.near, region.near) and np.array_equal(again.low_deg, region.low_deg)
    queries = np.column_stack([rng.uniform(15, 165, 2000), rng.uniform(0, 135, 2000), rng.uniform(0, 120, 2000)])
    assert np.array_equal(again.contains(queries), region.contains(queries))


@pytest.mark.parametrize("broken", [
    None, {"left_deg": [10.0, 20.0]},
    {"left_deg": [10.0, 20.0], "right_deg": [5.0, 9.0], "cell_deg": 1.0, "near_runs": [[0, 0, 30]]},  # beyond the span
    {"left_deg": [20.0, 10.0], "right_deg": [5.0, 9.0], "cell_deg": 1.0, "near_runs": []},
    {"left_deg": [0.0, 1e5], "right_deg": [5.0, 9.0], "cell_deg": 1.0, "near_runs": []},
])
def test_a_stored_region_that_is_none_is_refused(broken):
    with pytest.raises(RegionError, match="'sampled_region:'"):
        SampledRegion.from_dict(broken)
