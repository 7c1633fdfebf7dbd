import numpy as np
import pytest

from swiftpro_calibration.collecting import read_plan_rows
from swiftpro_calibration.data import read_csv
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.planning import candidate_poses, plan_csv, plan_poses
from swiftpro_calibration.solver import FitOptions, fit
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


def test_small_data_sets_get_ten_folds_and_several_partitions_large_ones_five_folds_once():
    from swiftpro_calibration.validation import default_folds, repeats_for

    assert (default_folds(40), repeats_for(40)) == (10, 5)
    assert (default_folds(300), repeats_for(300)) == (10, 4)
    assert (default_folds(10_000), repeats_for(10_000)) == (5, 1)


def test_repeated_partitions_make_the_figure_depend_less_on_which_poses_are_held_out_together(realistic_poses):
    from swiftpro_calibration.pipeline import fit_choosing_terms

    data = realistic_poses.subset(np.arange(40))
    result, _ = fit_choosing_terms(data, FitOptions(), None)
    options = FitOptions(terms=result.terms)

    def figures(repeats: int) -> np.ndarray:
        return np.array([cross_validate(data, options, 10, seed=seed, free=result.free, start=result.estimate.geometry,
                                        start_corrections=result.estimate.corrections, repeats=repeats).rms_after_mm
                         for seed in range(12)])

    once, repeated = figures(1), figures(5)
    assert np.std(repeated) < 0.75 * np.std(once)  # sqrt(1/5) = 0.45 if the partition were all of it


def test_the_figure_s_standard_error_shrinks_with_more_poses_and_is_printed(realistic_poses):
    def validated(count: int):
        data = realistic_poses.subset(np.arange(count))
        result = fit(data)
        return cross_validate(data, FitOptions(), 5, free=result.free, start=result.estimate.geometry, repeats=1)

    few, many = validated(40), validated(400)
    assert 0 < many.rms_after_se_mm < few.rms_after_se_mm
    assert few.rms_after_se_mm < few.rms_after_mm  # a standard error, not the spread of single poses
    assert f"(+-{few.rms_after_se_mm:.4f})" in few.line()
    assert "from 40 poses the figure is good to about 10 %" in few.line()
    assert "good to about" not in many.line()


def test_a_held_out_pose_beyond_its_fold_s_sampled_region_is_left_out_of_the_figure_and_said(realistic_poses,
                                                                                               monkeypatch):
    import swiftpro_calibration.validation as validation_module

    angles = realistic_poses.angles_deg
    middle = np.flatnonzero((angles[:, 1] > 20) & (angles[:, 1] < 95))[:39]
    lone = np.flatnonzero(angles[:, 1] > 118)[:1]  # the only pose that reaches so far: held out, it is extrapolated
    data = realistic_poses.subset(np.concatenate([middle, lone]))
    result = fit(data)

    def validated(repeats: int):
        return cross_validate(data, FitOptions(), 10, free=result.free, start=result.estimate.geometry, repeats=repeats)

    validation = validated(5)
    held = np.array(validation.held_out_mm)
    assert np.isnan(held[-1]) and np.isfinite(held[:-1]).sum() > 30
    assert validation.rms_after_mm == pytest.approx(np.sqrt(np.nanmean(held ** 2)))
    assert 5 / 200 <= validation.extrapolated_share < 0.5  # the lone pose's 5 predictions at least
    assert "lay beyond their fold's sampled region" in validation.line()
    # One partition: each pose predicted once, inside or beyond. The figure and the extrapolations'
    # RMS make up the RMS of every prediction, which a region that holds everything gives.
    once = validated(1)

    class Everywhere:
        @staticmethod
        def of(_recorded):
            return Everywhere()

        def contains(self, poses):
            return np.ones(len(poses), dtype=bool)

    monkeypatch.setattr(validation_module, "SampledRegion", Everywhere)
    every = validated(1)
    assert every.extrapolated_share == 0 and np.isfinite(every.held_out_mm).all()
    beyond = once.extrapolated_share * len(data)
    assert beyond >= 1
    mixed = ((len(data) - beyond) * once.rms_after_mm ** 2 + beyond * once.extrapolated_rms_mm ** 2) / len(data)
    assert np.sqrt(mixed) == pytest.approx(every.rms_after_mm, rel=1e-9)


def test_poses_too_scattered_for_any_held_out_pose_to_lie_in_its_fold_s_sampled_region_are_not_validated(truth):
    from swiftpro_calibration.data import PoseData
    from swiftpro_ros.sim.dataset import measured_points

    left, right = np.meshgrid(np.arange(10.0, 131.0, 20.0), np.arange(5.0, 116.0, 20.0))  # 20 deg apart: none near
    angles = np.column_stack([np.linspace(30.0, 150.0, left.size), left.ravel(), right.ravel()])
    angles = angles[(firmware.joint_reach(*angles.T) == 0) & (firmware.reach(*firmware.fk(*angles.T)) == 0)]
    data = PoseData(angles, measured_points(truth, angles, 0.02, seed=1))
    result = fit(data)
    with pytest.raises(CalibrationError, match="too few or too scattered to validate"):
        cross_validate(data, FitOptions(), 2, free=result.free, start=result.estimate.geometry)


@pytest.mark.parametrize("seed", [501, 502, 503])
def test_on_40_poses_of_an_arm_with_unmodelled_errors_the_figure_holds_in_the_sampled_region(tmp_path, seed):
    from swiftpro_calibration.data import PoseData
    from swiftpro_calibration.pipeline import calibrate
    from swiftpro_calibration.problem import Problem
    from swiftpro_ros.kinematics.region import SampledRegion
    from swiftpro_ros.sim.dataset import measured_points
    from swiftpro_ros.sim.truth import perturbed_geometry
    from swiftpro_ros.sim.unmodelled import drawn

    truth, errors = perturbed_geometry(seed, scale=2.0), drawn(seed)
    angles = candidate_poses(40, seed=seed)
    data = PoseData(angles, measured_points(truth, angles, 0.02, seed=seed, errors=errors))
    done = calibrate(data, FitOptions(), tmp_path / "cal.yaml")
    new = candidate_poses(2000, seed=seed + 1000)
    new = new[SampledRegion.of(angles).contains(new)]
    error = Problem(PoseData(new, np.zeros_like(new))).predict(done.result.estimate)[0] \
        - measured_points(truth, new, 0.02, seed=seed + 7, errors=errors)
    true_rms = float(np.sqrt(np.mean(np.sum(error ** 2, axis=1))))
    assert abs(done.validation.rms_after_mm / true_rms - 1.0) < 0.25
    # the file says where the figure holds
    import yaml
    region = yaml.safe_load((tmp_path / "cal.yaml").read_text())["calibration"]["sampled_region"]
    assert region["left_deg"] == pytest.approx([angles[:, 1].min(), angles[:, 1].max()])
    assert region["right_deg"] == pytest.approx([angles[:, 2].min(), angles[:, 2].max()])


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


def test_a_far_arm_calibrates_on_few_poses_and_data_beyond_any_real_arm_are_refused_naming_the_parameter(tmp_path):
    from swiftpro_calibration.data import PoseData
    from swiftpro_calibration.pipeline import calibrate
    from swiftpro_ros.kinematics.geometry import Geometry
    from swiftpro_ros.sim.dataset import measured_points
    from swiftpro_ros.sim.truth import perturbed_geometry
    from swiftpro_ros.sim.unmodelled import drawn

    def data(truth, count: int) -> PoseData:
        angles = candidate_poses(count, seed=10)
        return PoseData(angles, measured_points(truth, angles, 0.02, seed=10, errors=drawn(10)))

    # About four times as far off as a usual arm (its loops close), on 40 poses: what the data do not
    # see the prior holds, what they see they fix, and it calibrates (refused here once, when the
    # unseen directions wandered).
    far = perturbed_geometry(10, scale=4.0)
    done = calibrate(data(far, 40), FitOptions(), tmp_path / "few.yaml")
    assert done.path.exists() and done.validation.rms_after_mm < 0.1
    # An arm no Swift Pro can be: its base turned 25 deg (the tolerance is 10): the data, 300 poses,
    # put it there to hundredths of a degree, far beyond any rounding.
    turned = Geometry.nominal().with_values(base_offset_deg=25.0)
    with pytest.raises(CalibrationError, match=r"base_offset_deg = 2[45]\.\d+ .*the data put it there to \+-0\.0"):
        calibrate(data(turned, 300), FitOptions(), tmp_path / "turned.yaml")
    assert not (tmp_path / "turned.yaml").exists()

@pytest.mark.parametrize("offset_mm, yaw_deg", [(20.0, 3.0), (5.0, 0.0)])
def test_a_tracker_in_another_frame_is_refused_by_the_residual_gate_with_the_hint(tmp_path, offset_mm, yaw_deg):
    from swiftpro_calibration.data import PoseData
    from swiftpro_calibration.pipeline import calibrate
    from swiftpro_calibration.report import MAX_RESIDUAL_RMS_MM
    from swiftpro_ros.sim.dataset import measured_points
    from swiftpro_ros.sim.tracker import TrackerPose
    from swiftpro_ros.sim.truth import perturbed_geometry

    # A tracker standing a little off the robot's frame, its points taken as the robot's (no
    # --tracker-frame). A turn about the base axis alone the base offset takes up, a small tilt the
    # tilt term (both calibrate: the same arm in another frame); a shift across the base axis no
    # parameter can: it leaves 5 and 14 mm here, several times the gate's 1 mm.
    angles = candidate_poses(300, seed=4)
    pose = TrackerPose.from_xyz_rpy((offset_mm, offset_mm, 0.0), (np.radians(yaw_deg), 0.0, 0.0))
    data = PoseData(angles, measured_points(perturbed_geometry(4), angles, 0.02, seed=4, tracker=pose))
    with pytest.raises(CalibrationError, match=r"RMS residual of \d.*--tracker-frame") as info:
        calibrate(data, FitOptions(), tmp_path / "cal.yaml")
    rms = float(str(info.value).split("RMS residual of ")[1].split(" mm")[0])
    assert rms > 2 * MAX_RESIDUAL_RMS_MM  # far beyond the gate: no rounding decides it
    assert not (tmp_path / "cal.yaml").exists()
    done = calibrate(data, FitOptions(identify_tracker=True), tmp_path / "framed.yaml")  # as the hint says
    assert done.path.exists() and done.result.rms_after_mm < 0.1
