import numpy as np
import pytest

from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.collecting import read_plan_rows
from swiftpro_calibration.data import read_csv
from swiftpro_calibration.planning import candidate_poses, plan_csv, plan_poses
from swiftpro_calibration.solver import FitOptions
from swiftpro_calibration.validation import cross_validate
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.geometry import NAMES, Geometry


def test_cross_validation_predicts_held_out_poses_20_times_better(poses):
    validation = cross_validate(poses, FitOptions(), folds=4)
    assert validation.rms_after_mm < 0.05
    assert validation.rms_before_mm > 20 * validation.rms_after_mm
    assert "4-fold" in validation.line()


def test_cross_validation_needs_enough_poses(poses):
    with pytest.raises(CalibrationError, match="too few for 5-fold"):
        cross_validate(poses.subset(np.arange(8)), FitOptions(), folds=5)


def test_candidates_are_reachable_with_a_margin():
    angles = candidate_poses(500, seed=3)
    assert len(angles) == 500
    assert np.all(firmware.joint_reach(*angles.T) == 0)
    assert np.all(firmware.reach(*firmware.fk(*angles.T)) == 0)


def test_planned_poses_are_more_informative_than_random_ones():
    candidates = candidate_poses(800, seed=4)
    chosen = plan_poses(30, candidates)
    assert len(set(chosen.tolist())) == 30
    jac = vector_loop.solve(Geometry.nominal(), *candidates.T, derivatives=True).d_tool_d_params
    from swiftpro_calibration.identifiability import choose_free, scaled

    flat = jac.reshape(-1, len(NAMES))
    free, _ = choose_free(flat.T @ flat, NAMES)
    cols = [NAMES.index(n) for n in free]

    def logdet(index):
        js, _ = scaled(jac.reshape(-1, len(NAMES))[:, cols])
        block = js.reshape(len(candidates), 3, len(cols))[index].reshape(-1, len(cols))
        return np.linalg.slogdet(block.T @ block)[1]

    random_sets = [np.random.default_rng(k).choice(len(candidates), 30, replace=False) for k in range(20)]
    assert logdet(chosen) > max(logdet(r) for r in random_sets)


def test_plan_csv_gives_targets_the_driver_can_run_and_reads_back(tmp_path):
    angles = candidate_poses(5, seed=5)
    text = plan_csv(angles)
    assert text.splitlines()[0] == "x_mm,y_mm,z_mm,base_deg,left_deg,right_deg"
    (tmp_path / "plan.csv").write_text(text)
    plan = read_csv(tmp_path / "plan.csv")
    assert np.allclose(plan.angles_deg, angles, atol=1e-4)
    x, y, z = (float(v) for v in text.splitlines()[1].split(",")[:3])
    rows = read_plan_rows(tmp_path / "plan.csv")
    assert rows[0].kind == "point" and rows[0].target_mm == pytest.approx([x, y, z])
    assert np.array(firmware.ik(x, y, z)).ravel() == pytest.approx(angles[0], abs=1e-3)


@pytest.mark.parametrize("seed, count, scale", [(1, 40, 1.0), (2, 40, 3.0), (4, 300, 3.0)])
def test_the_k_fold_figure_agrees_with_the_error_on_poses_the_fit_never_saw(seed, count, scale):
    from swiftpro_calibration.data import PoseData
    from swiftpro_calibration.solver import fit
    from swiftpro_ros.sim.dataset import measured_points
    from swiftpro_ros.sim.truth import perturbed_geometry

    truth = perturbed_geometry(seed, scale=scale)  # up to three times as far off as a usual arm
    angles = candidate_poses(count, seed=seed)
    data = PoseData(angles, measured_points(truth, angles, seed=seed))
    result = fit(data)
    validation = cross_validate(data, FitOptions(), 5, free=result.free, start=result.estimate.geometry)
    new = candidate_poses(2000, seed=seed + 99)
    measured = measured_points(truth, new, seed=seed + 7)
    error = vector_loop.tool_point(result.estimate.geometry, *new.T) - measured
    true_rms = float(np.sqrt(np.mean(np.sum(error ** 2, axis=1))))
    assert validation.unconverged_folds == 0
    assert abs(validation.rms_after_mm / true_rms - 1.0) < 0.25


def test_a_fold_that_did_not_converge_makes_the_figure_untrusted():
    from swiftpro_calibration.validation import Validation

    assert "not to be trusted" in Validation(5, 1.0, 2.0, 0.1, 0.2, unconverged_folds=1).line()
    assert "not to be trusted" not in Validation(5, 1.0, 2.0, 0.1, 0.2).line()
