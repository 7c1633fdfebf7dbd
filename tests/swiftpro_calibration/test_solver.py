import numpy as np
import pytest

from helpers.calibration import refit_from_off_the_truth, seen_by_the_data
from swiftpro_calibration import solver
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.planning import candidate_poses
from swiftpro_calibration.problem import PRIOR_SCALE_MM, PRIOR_SIGMA, prior_alone_std
from swiftpro_calibration.report import PRIOR_HELD_SHARE, held_by_prior
from swiftpro_calibration.solver import FitOptions, fit
from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.geometry import NAMES, Geometry, kind_of
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.tracker import TrackerPose
from swiftpro_ros.sim.truth import perturbed_geometry


@pytest.fixture(scope="module")
def result(poses):
    return fit(poses)


def test_fit_brings_the_residual_down_to_the_tracker_noise(result):
    assert result.converged
    assert result.rms_before_mm > 0.5
    assert result.rms_after_mm < 0.02 * np.sqrt(3) * 1.1
    assert result.sigma_mm == pytest.approx(0.02, rel=0.15)


def test_identified_parameters_are_within_3_sigma_of_the_truth(result, poses, truth):
    start, refit = refit_from_off_the_truth(poses, truth)
    assert min(abs(z) for z in start.values()) > 3.0  # a fit that barely moved would fail
    assert len(refit) >= 8  # much of the geometry is the data's
    assert max(abs(z) for z in refit.values()) < 3.0, refit


def test_parameters_outside_every_null_direction_match_the_truth_directly(result, truth):
    nominal = Geometry.nominal()
    for name in ("lower_arm_mm", "upper_arm_mm", "left_offset_deg", "connecting_rod_mm", "base_offset_deg"):
        assert abs(result.values[name] - truth[name]) < 3 * result.std[name], name
        assert abs(nominal[name] - truth[name]) > 3 * result.std[name], name  # the fit had to move it


def test_uncertainty_is_sigma_squared_times_the_inverse_normal_matrix_with_the_prior(result, poses):
    # Computed here from the model's derivatives at the solution: sigma^2 = SSR / (m - n) over the
    # poses' residuals, and covariance sigma^2 (J^T J + P^T P)^-1 with P the prior's rows.
    free = result.free
    assert free == list(NAMES)  # every parameter is identified: the prior holds what the data do not see
    solution = vector_loop.solve(result.estimate.geometry, *poses.angles_deg.T, derivatives=True)
    jac = solution.d_tool_d_params.reshape(-1, len(NAMES))
    residual = (solution.tool - poses.points_mm).ravel()
    sigma2 = residual @ residual / (residual.size - len(free))
    prior = np.diag([PRIOR_SCALE_MM / PRIOR_SIGMA[kind_of(n)] for n in NAMES])
    covariance = sigma2 * np.linalg.inv(jac.T @ jac + prior.T @ prior)
    std = np.sqrt(np.diag(covariance))
    assert result.sigma_mm == pytest.approx(np.sqrt(sigma2), rel=1e-9)
    assert np.array([result.std[n] for n in free]) == pytest.approx(std, rel=1e-6)
    rho = covariance / np.outer(std, std)
    strong = {(free[a], free[b]): rho[a, b] for a in range(len(free)) for b in range(a + 1, len(free))
              if abs(rho[a, b]) > 0.9}
    assert strong  # the weakly identified parameters are strongly correlated
    assert {(a, b): r for a, b, r in result.correlations} == pytest.approx(strong, rel=1e-6)


def test_what_the_data_cannot_see_is_known_as_well_as_the_prior_alone_knows_it(result):
    held = held_by_prior(result)
    # The effector frame's turn is invisible to any data (the thesis's b12/b13 merge).
    assert {"effector_forward_mm", "effector_up_mm"} & set(held)
    assert "lower_arm_mm" not in held and "upper_arm_mm" not in held  # these the data see
    for name, prior in held.items():
        assert PRIOR_HELD_SHARE * prior < result.std[name] <= prior * (1 + 1e-9)


def test_reported_standard_deviations_match_the_scatter_of_refits_on_fresh_noise(truth):
    angles = candidate_poses(60, seed=23)
    exact = vector_loop.tool_point(truth, *angles.T)
    rng = np.random.default_rng(1)

    def noisy() -> PoseData:
        return PoseData(angles, exact + rng.normal(0.0, 0.02, exact.shape))

    first = fit(noisy())
    # Where the data, not the prior, know a parameter (its std a tenth of the prior's alone or less),
    # the estimate's scatter is what the covariance says; where the prior holds it, the prior's pull
    # shrinks the scatter below the posterior's std, as it should.
    seen = [n for n in first.free if first.std[n] < 0.1 * prior_alone_std(n, first.sigma_mm)]
    assert len(seen) >= 6
    refits = [fit(noisy(), start=truth) for _ in range(100)]
    deviations = np.array([[r.values[n] - truth[n] for n in seen] for r in refits])
    deviations -= deviations.mean(axis=0)  # the prior's (small) bias is no scatter
    reported = np.array([[r.std[n] for n in seen] for r in refits]).mean(axis=0)
    scatter = np.sqrt(np.mean(deviations ** 2, axis=0) * 100 / 99)
    # From 100 refits the scatter is known to about 7 % (one sigma): a reported std off by a factor
    # sqrt(2) (sigma^2 off by 2) is outside these bounds by more than 4 sigma.
    ratio = dict(zip(seen, np.round(scatter / reported, 3)))
    assert all(0.8 < r < 1.25 for r in ratio.values()), ratio


def test_converges_from_a_poor_start_with_damping(poses):
    # Three times the manufacturing deviations, in a different direction than the truth's.
    poor = Geometry(Geometry.nominal().values + np.random.default_rng(3).normal(0, 0.7, 24))
    result = fit(poses, start=poor)  # the start is not the prior's nominal
    assert result.rms_after_mm < 0.04


def test_too_few_poses_for_the_parameters_is_refused(poses):
    with pytest.raises(CalibrationError, match="too few for 24 parameters: measure at least 9 poses"):
        fit(poses.subset(np.arange(6)))


def test_robust_loss_lists_the_outlier_poses(poses):
    points = poses.points_mm.copy()
    bad = [7, 100, 250]
    points[bad] += [3.0, -2.0, 4.0]
    result = fit(PoseData(poses.angles_deg, points), FitOptions(robust=True))
    assert set(bad) <= set(result.outliers)
    assert len(result.outliers) <= 6
    plain = fit(PoseData(poses.angles_deg, points))
    clean = np.setdiff1d(np.arange(len(points)), bad)
    assert np.sqrt(np.mean(result.residual_norms_after[clean] ** 2)) \
        < np.sqrt(np.mean(plain.residual_norms_after[clean] ** 2))


def test_tracker_frame_is_identified_with_the_geometry(truth):
    angles = candidate_poses(300, seed=21)
    pose = TrackerPose.from_xyz_rpy((600.0, -250.0, 40.0), (0.02, -0.03, 2.5))
    data = PoseData(angles, measured_points(truth, angles, 0.02, seed=9, tracker=pose))
    result = fit(data, FitOptions(identify_tracker=True))
    assert result.rms_after_mm < 0.04
    assert np.allclose(result.estimate.tracker_rotation, pose.rotation, atol=2e-3)
    # The base offset is a turn of the tracker about the base axis, the shoulder height a vertical
    # shift of it: the data see only the pairs' sums, and the prior holds the arm's of each pair.
    held = held_by_prior(result)
    assert "base_offset_deg" in held and "shoulder_height_mm" in held


def test_thesis_gauss_newton_two_iterations_nearly_suffice(poses):
    result = fit(poses, FitOptions(max_iterations=2))
    assert result.cost_history[2] < 1e-2 * result.cost_history[0]


def test_chord_corrections_reach_the_minimum_in_a_few_jacobians(poses, result, monkeypatch):
    assert result.iterations <= 4
    # Restarted at the solution, nothing is left to gain.
    again = fit(poses, start=result.estimate.geometry)
    assert 2 * (result.cost_history[-1] - again.cost_history[-1]) / result.sigma_mm ** 2 < 0.1
    # Without them, shortened and damped steps creep along the curved valley of the weak directions.
    # Over several arms and pose sets (on one alone both may happen to need the same few steps).
    sets = []
    for arm_seed in (7, 3, 42):
        for pose_seed in (11, 12, 13):
            angles = candidate_poses(400, seed=pose_seed)
            arm = perturbed_geometry(arm_seed, scale=3.0)
            sets.append(PoseData(angles, measured_points(arm, angles, 0.02, seed=5)))
    corrected = [fit(data).iterations for data in sets]
    monkeypatch.setattr(solver, "MAX_CORRECTIONS", 0)
    plain = [fit(data).iterations for data in sets]
    assert all(c <= p for c, p in zip(corrected, plain)) and sum(corrected) < sum(plain)


@pytest.mark.parametrize("seed", [5, 42])
def test_sloppy_data_converge_as_low_as_plain_damping_in_no_more_iterations(seed, monkeypatch):
    # 40 poses and encoder-like noise: the weak directions' valley is long and curved.
    truth = perturbed_geometry(seed, scale=3.0)
    angles = candidate_poses(40, seed=seed + 50)
    data = PoseData(angles, measured_points(truth, angles, 0.08, seed=seed))
    result = fit(data)
    assert result.converged
    monkeypatch.setattr(solver, "MAX_CORRECTIONS", 0)
    plain = fit(data)
    # The same minimum, within the stopping rule (a chi-square gain the data cannot tell)
    assert 2 * (result.cost_history[-1] - plain.cost_history[-1]) / result.sigma_mm ** 2 < solver.CHI2_DECREASE
    assert result.iterations <= plain.iterations


def test_what_the_noise_leaves_unknown_stays_near_nominal_not_left_to_wander():
    # 40 poses and encoder-like noise: without the prior some parameters would be known only to mm.
    truth = perturbed_geometry(7)
    angles = candidate_poses(2040, seed=57)
    points = measured_points(truth, angles, 0.08, seed=7)
    train, test = PoseData(angles[:40], points[:40]), PoseData(angles[40:], points[40:])
    with_prior = fit(train)
    without = fit(train, FitOptions(prior=False, free=seen_by_the_data(train, truth)))
    assert with_prior.converged
    assert max(without.std.values()) > 1.5
    assert all(with_prior.std[n] <= prior_alone_std(n, with_prior.sigma_mm) * (1 + 1e-9) for n in with_prior.free)
    assert max(abs(with_prior.values[n] - truth[n]) for n in with_prior.free) < 1.0
    assert max(abs(without.values[n] - truth[n]) for n in without.free) > 5.0

    def held_out_rms(result):
        predicted = vector_loop.tool_point(result.estimate.geometry, *test.angles_deg.T)
        return np.sqrt(np.mean(np.sum((predicted - test.points_mm) ** 2, axis=1)))

    assert held_out_rms(with_prior) <= held_out_rms(without)


def test_noise_free_data_fit_without_a_numpy_warning_and_report_correlations(truth):
    import warnings

    angles = candidate_poses(120, seed=3)
    data = PoseData(angles, measured_points(truth, angles, noise_mm=0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a divide by zero (a zero std) would raise here
        result = fit(data)
    assert result.rms_after_mm < 1e-3  # the noise floor is zero: the prior's pull alone is left
    assert all(np.isfinite(rho) and abs(rho) <= 1.0 + 1e-9 for _, _, rho in result.correlations)
