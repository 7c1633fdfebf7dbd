"""The predicted accuracy: the tool-position uncertainty the parameters' covariance implies, over
the reachable workspace, and where the calibration extrapolates."""
import numpy as np
import pytest

from swiftpro_calibration.accuracy import EXTRAPOLATION_DEG, predicted_accuracy, without_rigid_motion
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.planning import candidate_poses
from swiftpro_calibration.solver import fit
from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.truth import perturbed_geometry


def calibrated(seed: int, count: int, angles=None):
    truth = perturbed_geometry(seed)
    angles = candidate_poses(count, seed=seed) if angles is None else angles
    result = fit(PoseData(angles, measured_points(truth, angles, 0.02, seed=seed)))
    return truth, angles, result


@pytest.mark.parametrize("seed, count", [(3, 40), (5, 300)])
def test_the_predicted_uncertainty_is_the_size_of_the_model_error_over_the_workspace(seed, count):
    truth, angles, result = calibrated(seed, count)
    accuracy = predicted_accuracy(result, angles)
    poses = accuracy.workspace_poses
    error = vector_loop.tool_point(result.estimate.geometry, *poses.T) - vector_loop.tool_point(truth, *poses.T)
    true_rms = np.sqrt(np.mean(np.sum(error ** 2, axis=1)))
    predicted_rms = np.sqrt(np.mean(accuracy.workspace_mm ** 2))
    assert 0.5 < predicted_rms / true_rms < 2.0


def test_more_poses_predict_a_smaller_uncertainty():
    few = predicted_accuracy(calibrated(3, 40)[2], candidate_poses(40, seed=3))
    many = predicted_accuracy(calibrated(3, 400)[2], candidate_poses(400, seed=3))
    assert np.median(many.workspace_mm) < np.median(few.workspace_mm) / 2


def test_poses_from_one_corner_leave_the_rest_of_the_workspace_extrapolated():
    angles = candidate_poses(800, seed=4)
    corner = angles[(angles[:, 0] < 80) & (angles[:, 1] > 60)][:120]
    _, _, result = calibrated(4, 0, corner)
    accuracy = predicted_accuracy(result, corner)
    assert accuracy.outside.mean() > 0.4
    assert np.median(accuracy.workspace_mm[accuracy.outside]) > np.median(accuracy.workspace_mm[~accuracy.outside])
    text = "\n".join(accuracy.lines())
    assert f"farther than {EXTRAPOLATION_DEG:g} deg" in text
    assert f"beyond the recorded span, {accuracy.region.span()}" in text
    # the region's own test of each workspace pose
    assert np.array_equal(accuracy.outside, ~accuracy.region.contains(accuracy.workspace_poses))


def test_what_a_rigid_motion_of_all_points_does_is_removed_and_a_stretch_is_not():
    points = np.random.default_rng(1).uniform(-200.0, 300.0, (50, 3))
    rotation_about_z = np.cross([0.0, 0.0, 1.0], points)  # d(point)/d(angle) of a turn about z
    translation = np.tile([1.0, -2.0, 0.5], (50, 1))
    stretch = points - points.mean(axis=0)  # every point away from the centre: no rigid motion
    j = np.stack([rotation_about_z + translation, stretch], axis=2)  # (N, 3, 2)
    left = without_rigid_motion(j, points)
    assert np.abs(left[:, :, 0]).max() < 1e-9 * np.abs(j[:, :, 0]).max()
    assert np.linalg.norm(left[:, :, 1]) == pytest.approx(np.linalg.norm(stretch), rel=1e-9)


def test_the_workspace_map_keeps_the_planner_s_margin_so_many_planned_poses_leave_none_of_it_outside():
    from swiftpro_calibration.accuracy import reachable_poses
    from swiftpro_ros.kinematics import firmware
    from swiftpro_ros.kinematics.region import LIMIT_MARGIN_DEG, SampledRegion

    workspace = reachable_poses()
    assert firmware.within_limits(*workspace.T, LIMIT_MARGIN_DEG).all()
    assert SampledRegion.of(candidate_poses(2000, seed=1)).contains(workspace).all()
