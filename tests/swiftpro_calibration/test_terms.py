"""Non-geometric terms: exact derivatives, chosen by held-out error, kept only where they help."""
import numpy as np
import pytest

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.planning import candidate_poses
from swiftpro_calibration.problem import Estimate, Problem
from swiftpro_calibration.solver import FitOptions, fit
from swiftpro_calibration.terms import parse_terms, select_terms, start_of
from swiftpro_ros.kinematics.corrections import CORRECTION_NAMES, TERMS, Corrections
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import NONE, drawn

NOISE_FLOOR_MM = 0.02 * np.sqrt(3)  # RMS of the 3-D noise of 0.02 mm per axis


def held_out_rms(estimate: Estimate, test: PoseData) -> float:
    predicted, _ = Problem(test).predict(estimate)
    return float(np.sqrt(np.mean(np.sum((predicted - test.points_mm) ** 2, axis=1))))


def arm_data(seed: int, train: int, errors_on: bool = True) -> tuple[PoseData, PoseData]:
    truth = perturbed_geometry(seed)
    angles = candidate_poses(train + 1000, seed=100 + seed)
    points = measured_points(truth, angles, 0.02, seed=200 + seed, errors=drawn(seed) if errors_on else NONE)
    data = PoseData(angles, points)
    return data.subset(np.arange(train)), data.subset(np.arange(train, train + 1000))


@pytest.mark.parametrize("tracker_frame", [False, True])
def test_every_unknowns_derivative_matches_central_differences(tracker_frame):
    angles = candidate_poses(40, seed=3)
    data = PoseData(angles, measured_points(perturbed_geometry(3), angles, 0.0))
    terms = tuple(t for t in TERMS if not (tracker_frame and t == "tilt"))
    problem = Problem(data, tracker_frame, terms)
    corrections = Corrections({name: 0.1 * (-1) ** k for k, name in enumerate(CORRECTION_NAMES)})
    estimate = problem.initial_estimate(perturbed_geometry(3), corrections)
    _, jac = problem.residuals(estimate, derivatives=True)
    analytic = jac.per_pose()
    for k, name in enumerate(problem.names):
        step = np.zeros(len(problem.names))
        step[k] = 1e-6
        plus, _ = problem.residuals(problem.step(estimate, step))
        minus, _ = problem.residuals(problem.step(estimate, -step))
        numeric = (plus - minus)[:problem.n_poses] / 2e-6  # the data's rows (the prior's follow)
        assert np.abs(numeric - analytic[:, :, k]).max() <= 1e-5 * max(np.abs(numeric).max(), 1e-9), name


def test_corrections_invert_exactly():
    corrections = Corrections({"left_encoder_cos_deg": 0.3, "right_encoder_sin2_deg": -0.05,
                               "shoulder_compliance_deg": 0.04, "tilt_x_deg": 0.1, "tilt_y_deg": -0.2})
    joints = np.array([[10.0, 50.0, 60.0], [-30.0, 120.0, 15.0]])
    assert corrections.joints(corrections.readings(joints)) == pytest.approx(joints, abs=1e-10)
    points = np.array([[200.0, -50.0, 80.0]])
    assert corrections.undeform(corrections.deform(points)) == pytest.approx(points, abs=1e-10)


@pytest.mark.parametrize("seed", [3, 42])
def test_on_a_realistic_arm_the_chosen_terms_reach_the_noise_floor_that_the_geometry_alone_cannot(seed):
    train, test = arm_data(seed, 300)
    choice, full = select_terms(train, FitOptions())
    final = fit(train, FitOptions(terms=choice.chosen), start_corrections=start_of(full, choice.chosen))
    rigid = fit(train)
    assert {"encoder_base", "tilt"} <= set(choice.chosen)  # the largest of the simulated errors
    assert held_out_rms(final.estimate, test) < 1.3 * NOISE_FLOOR_MM
    assert held_out_rms(rigid.estimate, test) > 5 * held_out_rms(final.estimate, test)
    # The leave-one-pose-out figures the choice was made on agree with new poses.
    assert choice.chosen_mm == pytest.approx(held_out_rms(final.estimate, test), rel=0.25)
    assert choice.rigid_mm == pytest.approx(held_out_rms(rigid.estimate, test), rel=0.25)
    assert [v.term for v in choice.verdicts] == list(choice.candidates)
    assert all(v.kept == (v.term in choice.chosen) for v in choice.verdicts)


def test_on_a_rigid_arm_terms_buy_nothing_on_new_poses():
    train, test = arm_data(7, 300, errors_on=False)
    choice, full = select_terms(train, FitOptions())
    final = fit(train, FitOptions(terms=choice.chosen), start_corrections=start_of(full, choice.chosen))
    assert held_out_rms(final.estimate, test) == pytest.approx(held_out_rms(fit(train).estimate, test), rel=0.05)
    assert len(choice.chosen) <= 2  # what noise may pass at two standard errors, not the whole set


def test_too_few_poses_to_judge_terms_fit_the_geometry_alone():
    train, _ = arm_data(3, 20)  # 60 coordinates: room for the geometry, none to judge 15 more unknowns
    choice, result = select_terms(train, FitOptions())
    assert choice.chosen == () and result.terms == ()
    assert "too few poses" in choice.lines()[0]


def test_terms_are_parsed_and_unknown_ones_refused():
    assert parse_terms("auto") is None and parse_terms("none") == ()
    assert parse_terms("encoder_left, tilt") == ("encoder_left", "tilt")
    with pytest.raises(CalibrationError, match="unknown term"):
        parse_terms("encoder_elbow")


def test_the_base_tilt_and_the_tracker_frame_are_never_identified_together():
    train, _ = arm_data(3, 40)
    with pytest.raises(CalibrationError, match="same rotation"):
        Problem(train, identify_tracker=True, terms=("tilt",))
