"""Calibration without a tracker: contacts and template holes in the data, the surfaces file, the
setup's unknowns fitted with the arm, and what the data cannot see."""
import numpy as np
import pytest

from helpers.calibration import SETUPS
from helpers.calibration import tracker_free_session as session
from swiftpro_calibration.data import PoseData, read_csv
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.problem import Estimate, Problem, kabsch
from swiftpro_calibration.report import report_lines
from swiftpro_calibration.setups import Setups
from swiftpro_calibration.solver import FitOptions, fit
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim import scene as sc
from swiftpro_ros.sim.truth import perturbed_geometry

SCENE = sc.Scene()


@pytest.fixture(scope="module")
def truth() -> Geometry:
    return perturbed_geometry(7, scale=3.0)


@pytest.fixture(scope="module")
def data(truth) -> PoseData:
    return session(truth)


def aligned_error(estimate: Estimate, truth: Geometry, seed: int = 9) -> float:
    """RMS tool-point error over the table-to-block slab after the best rigid alignment to the truth."""
    rng = np.random.default_rng(seed)
    xy = sc.table_targets(600, rng)
    z = SCENE.table.z(xy[:, 0], xy[:, 1]) + rng.uniform(0.0, 35.0, len(xy))
    ok = firmware.reach(xy[:, 0], xy[:, 1], z) == firmware.Reach.OK
    joints = np.column_stack(firmware.ik(xy[ok, 0], xy[ok, 1], z[ok]))
    model, _ = Problem(PoseData(joints, np.zeros_like(joints))).predict(Estimate(estimate.geometry))
    true = sc.true_tool(truth, sc.NONE, joints)
    rotation, translation = kabsch(model, true)
    return float(np.sqrt(np.mean(np.sum((model @ rotation.T + translation - true) ** 2, axis=1))))


def test_contact_and_hole_rows_read_back_from_csv(tmp_path, data):
    path = tmp_path / "visits.csv"
    path.write_text(data.to_csv())
    back = read_csv(path)
    assert back.surface == data.surface and back.template == data.template
    assert np.allclose(back.angles_deg, data.angles_deg, atol=1e-6)
    assert np.array_equal(np.isnan(back.grid_mm), np.isnan(data.grid_mm))
    assert back.measurements == 80 + 3 * 80  # a contact is one coordinate, a hole three


def test_a_row_that_is_neither_point_contact_nor_hole_is_refused_with_its_number(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("base_deg,left_deg,right_deg,x_mm,y_mm,z_mm,surface,grid_x_mm,grid_y_mm,template\n"
                    "90,60,40,,,,table,,,\n"
                    "91,61,41,200,0,-50,table,,,\n")
    with pytest.raises(CalibrationError, match="row 3: a row is a measured point"):
        read_csv(path)
    path.write_text("base_deg,left_deg,right_deg,surface,grid_x_mm,grid_y_mm,template\n90,60,40,table,8,,t1\n")
    with pytest.raises(CalibrationError, match="row 2"):
        read_csv(path)


def test_the_surfaces_file_refuses_what_it_cannot_mean():
    with pytest.raises(CalibrationError, match="needs the surface it is on"):
        Setups.from_dict({"surfaces": {"block": {"height_mm": 25.0}}})
    with pytest.raises(CalibrationError, match="cycle"):
        Setups.from_dict({"surfaces": {"a": {"above": "b"}, "b": {"above": "a"}}})
    with pytest.raises(CalibrationError, match="expected above"):
        Setups.from_dict({"surfaces": {"block": {"hight_mm": 25.0}}})


def test_a_known_block_brings_no_unknown_and_an_unknown_one_its_height(data):
    assert "block_height_mm" not in SETUPS.unknowns(data)
    assert {"table_height_mm", "table_slope_x_deg", "template_on_block_yaw_deg", "template_seat_mm"} <= \
        set(SETUPS.unknowns(data))
    assert "block_height_mm" in Setups.from_dict({"surfaces": {"block": {"above": "table"}}}).unknowns(data)


def test_setup_columns_of_the_jacobian_match_central_differences(data):
    problem = Problem(data, setups=SETUPS, prior=False)
    estimate = problem.initial_estimate()
    residual, jac = problem.residuals(estimate, derivatives=True)
    per_pose = jac.per_pose()
    for name in ("table_slope_y_deg", "template_on_table_yaw_deg", "lower_arm_mm", "left_offset_deg"):
        k = problem.names.index(name)
        step = np.zeros(len(problem.names))
        step[k] = 1e-5
        up = problem.residuals(problem.step(estimate, step))[0]
        down = problem.residuals(problem.step(estimate, -step))[0]
        assert per_pose[:, :, k] == pytest.approx((up - down) / 2e-5, abs=1e-5), name


def test_a_contact_residual_is_the_tool_height_above_its_surface(data):
    problem = Problem(data, setups=SETUPS, prior=False)
    estimate = problem.initial_estimate()
    residual, _ = problem.residuals(estimate)
    contacts = data.is_contact
    assert np.all(residual[contacts, :2] == 0.0)
    raised = problem.step(estimate, np.where(np.array(problem.names) == "table_height_mm", 1.0, 0.0))
    assert problem.residuals(raised)[0][contacts, 2] == pytest.approx(residual[contacts, 2] - 1.0)


def test_contacts_and_a_template_calibrate_an_arm_far_from_nominal_in_the_volume_they_cover(data, truth):
    result = fit(data, FitOptions(setups=SETUPS))
    assert result.converged
    assert result.sigma_mm < 0.15  # the 12-bit readings' scatter
    before, after = aligned_error(Estimate(Geometry.nominal()), truth), aligned_error(result.estimate, truth)
    assert after < 0.4 and after < before / 4
    # The table's slopes come out in the arm's frame: the truth's, to within the arm's own base tilt
    assert result.estimate.setup["table_slope_x_deg"] == pytest.approx(SCENE.table.slope_x_deg, abs=0.15)


def test_contacts_alone_do_not_see_the_arm_in_the_plane_and_the_report_says_what_would(data, truth):
    contacts = data.subset(np.flatnonzero(data.is_contact))
    result = fit(contacts, FitOptions(setups=SETUPS))
    lines = "\n".join(report_lines(result))
    assert "cannot see" in lines and "shoulder_height_mm" in lines
    assert "template_seat_mm" not in result.names  # no hole, no seat


def test_without_the_prior_contacts_alone_fit_a_mechanism_far_from_any_real_arm(data):
    contacts = data.subset(np.flatnonzero(data.is_contact))
    loose = fit(contacts, FitOptions(setups=SETUPS, prior=False))
    held = fit(contacts, FitOptions(setups=SETUPS))
    nominal = Geometry.nominal().values
    assert np.abs(loose.estimate.geometry.values - nominal).max() \
        > 2 * np.abs(held.estimate.geometry.values - nominal).max()


def test_the_command_line_fits_contacts_and_holes_with_a_surfaces_file(tmp_path, data):
    import subprocess
    import sys
    from pathlib import Path

    import yaml

    (tmp_path / "visits.csv").write_text(data.to_csv())
    (tmp_path / "surfaces.yaml").write_text("surfaces:\n  table: {}\n  block: {above: table, height_mm: 25.0}\n")
    result = subprocess.run([str(Path(sys.executable).parent / "swiftpro_calibrate"), "fit",
                             str(tmp_path / "visits.csv"), "--surfaces", str(tmp_path / "surfaces.yaml"),
                             "--out", str(tmp_path / "cal.yaml"), "--quiet"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "held-out (10-fold" in result.stdout and "cannot see" in result.stdout
    assert "up to a rigid motion of the whole" in result.stdout  # no frame: the tool relative to the table
    assert "the data cover heights -9" in result.stdout  # the table at -95, the block's top at -70
    written = yaml.safe_load((tmp_path / "cal.yaml").read_text())
    assert {"table_height_mm", "template_on_block_x_mm"} <= set(written["setup"])
    (tmp_path / "surfaces.yaml").write_text("surfaces:\n  block: {height_mm: 25.0}\n")
    refused = subprocess.run([str(Path(sys.executable).parent / "swiftpro_calibrate"), "fit",
                              str(tmp_path / "visits.csv"), "--surfaces", str(tmp_path / "surfaces.yaml"), "--out",
                              str(tmp_path / "other.yaml")], capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "needs the surface it is on" in refused.stderr
    assert not (tmp_path / "other.yaml").exists()


LAYOUT_FILE = {
    "surfaces": {"table": {"z_mm": -95.0},
                 "block": {"above": "table", "height_mm": 25.0, "region_mm": [155.0, -40.0, 275.0, 120.0]}},
    "template": {"pitch_mm": 8.0, "holes": [12, 12],
                 "placements": {"on_table": {"surface": "table", "near_mm": [140.0, -150.0]},
                                "on_block": {"surface": "block", "near_mm": [170.0, -20.0]}}}}
LAYOUT = Setups.from_dict(LAYOUT_FILE)


def log_det(blocks: np.ndarray, index: np.ndarray) -> float:
    """The planner's criterion: log det of the information of the poses ``index``."""
    from swiftpro_calibration.planning import information_of

    return float(np.linalg.slogdet(information_of(blocks[index]) + 1e-9 * np.eye(blocks.shape[2]))[1])


def test_a_tracker_free_plan_has_the_contacts_and_holes_asked_for_and_beats_random_ones(tmp_path):
    from swiftpro_calibration.collecting import read_plan_rows
    from swiftpro_calibration.planning import greedy_d_optimal, plan_setup_visits, setup_candidates, weighed_blocks

    path = tmp_path / "plan.csv"
    path.write_text(plan_setup_visits(LAYOUT, 30, 20, seed=1))
    rows = read_plan_rows(path)
    assert [r.kind for r in rows].count("contact") == 30 and [r.kind for r in rows].count("hole") == 20
    on_block = [r for r in rows if r.kind == "contact" and r.surface == "block"]
    assert on_block and all(155 <= r.target_mm[0] <= 275 and -40 <= r.target_mm[1] <= 120 for r in on_block)
    assert all(r.target_mm[2] == pytest.approx(-70.0 + 15.0) for r in on_block)  # starts 15 mm above the top

    # The greedy choice's information (log det over the well-posed parameters) against random sets
    candidates = setup_candidates(LAYOUT, 30, 20, seed=1)
    blocks = weighed_blocks(LAYOUT, candidates)
    contacts, holes = np.flatnonzero(~candidates.is_hole), np.flatnonzero(candidates.is_hole)
    chosen = np.concatenate([contacts[greedy_d_optimal(blocks[contacts], 30)],
                             holes[greedy_d_optimal(blocks[holes], 20)]])
    rng = np.random.default_rng(0)
    randoms = [np.concatenate([rng.choice(contacts, 30, replace=False), rng.choice(holes, 20, replace=False)])
               for _ in range(10)]
    assert log_det(blocks, chosen) > max(log_det(blocks, r) for r in randoms)


def test_what_adds_most_next_is_ranked_and_each_step_lowers_the_uncertainty():
    from swiftpro_calibration.planning import NEXT_BATCH, choose_setup_visits, next_lines, next_measurements
    from swiftpro_calibration.problem import PRIOR_SIGMA

    candidates, chosen = choose_setup_visits(LAYOUT, 30, 20, seed=1)
    now, steps = next_measurements(LAYOUT, candidates.subset(chosen), seed=1)
    kinds = {step.what.split(" ", 1)[1] for step in steps}
    assert kinds == {"contacts on table", "contacts on block", "holes of on_table (on table)",
                     "holes of on_block (on block)"}
    assert all(step.what.startswith(f"{NEXT_BATCH} ") and len(step.added) == NEXT_BATCH for step in steps)
    assert all(0 < step.uncertainty_mm < now for step in steps)
    # of the tool relative to the table (up to a rigid motion): not the frame, which the prior alone
    # holds to millimetres (18 mm with the frame in, on this plan)
    assert now < PRIOR_SIGMA["length"] / 4
    # each figure is what the poses it would add give, taken as known
    for step in steps:
        with_them, _ = next_measurements(LAYOUT, candidates.subset(chosen).joined(step.added), seed=1)
        assert with_them == pytest.approx(step.uncertainty_mm, rel=1e-6)
    lines = next_lines(now, steps)
    assert f"{now:.4f} mm with this plan" in lines[0] and steps[0].what in lines[1]


def test_what_adds_most_next_is_the_height_the_data_lack():
    from swiftpro_calibration.planning import next_measurements, setup_candidates

    # contacts on both surfaces, but holes on the table alone: one plane of holes cannot tell the
    # joints apart, so holes up on the block add most
    candidates = setup_candidates(LAYOUT, 30, 20, seed=3)
    on_table = np.array([t == "on_table" for t in candidates.template])
    rng = np.random.default_rng(3)
    known = np.concatenate([rng.choice(np.flatnonzero(candidates.is_contact), 40, replace=False),
                            rng.choice(np.flatnonzero(on_table), 40, replace=False)])
    _, steps = next_measurements(LAYOUT, candidates.subset(known), seed=3)
    assert steps[0].what.endswith("holes of on_block (on block)")


def test_a_plan_on_recorded_data_adds_to_them(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    import yaml

    from swiftpro_calibration.planning import choose_setup_visits, next_measurements, setup_candidates, weighed_blocks

    pool = setup_candidates(LAYOUT, 30, 20, seed=5)
    recorded = pool.subset(np.flatnonzero(pool.is_contact)[:30])  # contacts only, so far
    candidates, chosen = choose_setup_visits(LAYOUT, 0, 10, seed=5, recorded=recorded)
    assert len(chosen) == 10 and chosen.min() >= len(recorded) and candidates.is_hole[chosen].all()
    alone, _ = next_measurements(LAYOUT, recorded, seed=5)
    added, _ = next_measurements(LAYOUT, recorded.joined(candidates.subset(chosen)), seed=5)
    assert added < alone
    # chosen for what the recorded contacts lack: more information with them than the plan that
    # ignores them (the same candidates, after the recorded poses) gives
    _, blind = choose_setup_visits(LAYOUT, 0, 10, seed=5)
    known = np.arange(len(recorded))
    blocks = weighed_blocks(LAYOUT, candidates)
    assert log_det(blocks, np.concatenate([known, chosen])) > \
        log_det(blocks, np.concatenate([known, blind + len(recorded)]))
    assert set(chosen) != set(blind + len(recorded))

    (tmp_path / "recorded.csv").write_text(recorded.to_csv())
    layout = tmp_path / "surfaces.yaml"
    layout.write_text(yaml.safe_dump(LAYOUT_FILE))
    command = [str(Path(sys.executable).parent / "swiftpro_calibrate"), "plan", "--surfaces", str(layout),
               "--recorded", str(tmp_path / "recorded.csv")]
    ranking = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert ranking.returncode == 0, ranking.stderr
    lines = ranking.stdout.splitlines()
    assert "mm with the 30 recorded):" in lines[0] and "holes of" in lines[1]  # contacts alone: holes first
    planned = subprocess.run(command + ["--holes", "10", "--out", str(tmp_path / "plan.csv")], capture_output=True,
                             text=True, timeout=120)
    assert planned.returncode == 0, planned.stderr
    assert "10 holes to add to 30 recorded" in planned.stdout and "with the 30 recorded and this plan" in planned.stdout
    assert (tmp_path / "plan.csv").read_text().count("\n") == 11
    # tracker points are no contacts or holes to plan on
    (tmp_path / "points.csv").write_text("base_deg,left_deg,right_deg,x_mm,y_mm,z_mm\n90,60,40,200,0,10\n")
    for extra in (["--holes", "5"], []):  # planning on them, or only ranking
        refused = subprocess.run(command[:-1] + [str(tmp_path / "points.csv")] + extra, capture_output=True,
                                 text=True, timeout=120)
        assert refused.returncode == 2 and "contacts and holes only" in refused.stderr


def test_a_contact_plan_needs_no_height_for_a_placement(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    import yaml

    layout = {"surfaces": {"table": {"z_mm": -95.0}, "shelf": {}},
              "template": {"pitch_mm": 8.0, "holes": [12, 12],
                           "placements": {"on_shelf": {"surface": "shelf", "near_mm": [170.0, -20.0]}}}}
    (tmp_path / "surfaces.yaml").write_text(yaml.safe_dump(layout))
    done = subprocess.run([str(Path(sys.executable).parent / "swiftpro_calibrate"), "plan", "--surfaces",
                           str(tmp_path / "surfaces.yaml"), "--contacts", "10", "--out", str(tmp_path / "plan.csv")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "plan.csv").read_text().count("\n") == 11
    ranked = [line for line in done.stdout.splitlines() if line.startswith("  ")]
    assert ranked == ["  10 contacts on table: " + ranked[0].rsplit(": ", 1)[1]]  # the shelf's holes unplaceable


def test_a_plan_of_contacts_needs_the_surfaces_placed():
    from swiftpro_calibration.planning import plan_setup_visits

    with pytest.raises(CalibrationError, match="places nothing to plan for"):
        plan_setup_visits(SETUPS, 10, 0)


def test_starting_values_put_the_planes_and_placements_where_the_model_sees_them():
    # With a nominal arm the model is the truth: the start is the scene itself (a block of known
    # height counts for the table's plane, its height down).
    data = session(Geometry.nominal(), seed=4)
    start = Problem(data, setups=SETUPS).initial_estimate().setup
    assert start["table_slope_x_deg"] == pytest.approx(SCENE.table.slope_x_deg, abs=0.03)
    assert start["table_height_mm"] == pytest.approx(SCENE.table.height_mm - SCENE.spring_travel_mm, abs=0.2)
    placed = SCENE.placements["on_block"]
    assert (start["template_on_block_x_mm"], start["template_on_block_yaw_deg"]) == \
        pytest.approx((placed.x_mm, placed.yaw_deg), abs=0.3)


@pytest.mark.parametrize("document", [{"surfaces": ["table"]}, {"surfaces": {"table": {"z_mm": "low"}}},
                                      {"template": {"seat_mm": "x"}},
                                      {"surfaces": {"block": {"above": "table", "height_mm": True}}}])
def test_a_surfaces_file_with_values_of_the_wrong_kind_is_refused_in_one_line(document):
    with pytest.raises(CalibrationError):
        Setups.from_dict(document)


def test_a_placement_with_one_hole_leaves_the_fit_standing_without_a_verdict(tmp_path, data):
    from swiftpro_calibration.pipeline import calibrate

    # Two holes of the table's template taken as a placement of their own: a fold may hold both out.
    pair = [i for i, t in enumerate(data.template) if t == "on_table"][:2]
    lonely = PoseData(data.angles_deg, None, data.surface, data.grid_mm,
                      tuple("lonely" if i in pair else t for i, t in enumerate(data.template)))
    said: list[str] = []
    done = calibrate(lonely, FitOptions(setups=SETUPS), tmp_path / "cal.yaml", folds=5, progress=said.append)
    assert done.path.exists()
    assert done.validation is not None or any("no 5-fold validation" in line for line in said)


def test_identifiability_is_of_the_data_not_of_the_prior(data):
    from swiftpro_calibration.identifiability import analyze

    contacts = data.subset(np.flatnonzero(data.is_contact))
    with_prior = Problem(contacts, setups=SETUPS)
    _, jac = with_prior.residuals(with_prior.initial_estimate(), derivatives=True)
    alone = Problem(contacts, setups=SETUPS, prior=False)
    _, jac_alone = alone.residuals(alone.initial_estimate(), derivatives=True)
    assert analyze(jac.triangle(), with_prior.names).calibrability_scaled == pytest.approx(
        analyze(jac_alone.triangle(), alone.names).calibrability_scaled, rel=1e-6)
    assert analyze(jac.triangle(), with_prior.names).calibrability_scaled > 1e15  # contacts do not see the plane


def test_robust_weights_are_the_poses_and_leave_the_prior_whole(data):
    result = fit(data, FitOptions(setups=SETUPS, robust=True))
    assert result.converged and len(result.weights) == len(data)


def test_a_template_placement_on_two_surfaces_is_refused(data):
    both = tuple("on_table" if t == "on_block" else t for t in data.template)  # same name, block and table
    with pytest.raises(CalibrationError, match="a placement is on one surface"):
        Problem(PoseData(data.angles_deg, None, data.surface, data.grid_mm, both), setups=SETUPS)


def test_the_predicted_accuracy_of_contacts_and_holes_is_of_the_tool_relative_to_the_table(data, truth):
    from swiftpro_calibration.accuracy import predicted_accuracy, uncertainty_mm

    result = fit(data, FitOptions(setups=SETUPS))
    rng = np.random.default_rng(9)  # the slab aligned_error scores
    xy = sc.table_targets(600, rng)
    z = SCENE.table.z(xy[:, 0], xy[:, 1]) + rng.uniform(0.0, 35.0, len(xy))
    ok = firmware.reach(xy[:, 0], xy[:, 1], z) == firmware.Reach.OK
    joints = np.column_stack(firmware.ik(xy[ok, 0], xy[ok, 1], z[ok]))
    predicted = float(np.sqrt(np.mean(uncertainty_mm(result, joints, rigid_motion_removed=True) ** 2)))
    assert 0.5 < predicted / aligned_error(result.estimate, truth) < 2.0
    # The frame these data cannot see is millimetres of the prior's: no error of the tool on the table.
    assert np.sqrt(np.mean(uncertainty_mm(result, joints) ** 2)) > 10 * predicted
    assert "up to a rigid motion of the whole" in predicted_accuracy(result, data.angles_deg, True).lines()[0]


def test_the_prior_holds_non_geometric_terms_toward_none_with_contact_and_hole_data(data):
    from dataclasses import replace as changed

    from swiftpro_calibration.problem import PRIOR_CORRECTION_DEG, PRIOR_SCALE_MM
    from swiftpro_ros.kinematics.corrections import Corrections

    problem = Problem(data, terms=("encoder_base",), setups=SETUPS)
    start = problem.initial_estimate()
    moved = changed(start, corrections=Corrections({"base_encoder_cos_deg": 0.3, "base_encoder_sin_deg": 0.0}))
    (at_start, _), (residual, jac) = problem.residuals(start), problem.residuals(moved, derivatives=True)
    row = len(data) + problem.names.index("base_encoder_cos_deg")  # the prior's rows follow the poses'
    assert at_start[row, 0] == 0.0
    assert residual[row, 0] == pytest.approx(0.3 * PRIOR_SCALE_MM / PRIOR_CORRECTION_DEG)
    # ... and its derivative is in the Jacobian the solver uses
    k = problem.names.index("base_encoder_cos_deg")
    prior_share = jac.normal()[k, k] - jac.normal(data_only=True)[k, k]
    assert prior_share == pytest.approx((PRIOR_SCALE_MM / PRIOR_CORRECTION_DEG) ** 2)


def test_the_report_says_where_in_the_covered_volume_the_held_out_error_holds(tmp_path, data):
    import re

    import yaml

    from swiftpro_calibration.pipeline import calibrate

    done = calibrate(data, FitOptions(setups=SETUPS), tmp_path / "cal.yaml", folds=5)
    text = "\n".join(done.report())
    per_surface = dict(re.findall(r"on (\w+) ([\d.]+) mm \(\d+\)", text))
    counts = {name: int(n) for name, n in re.findall(r"on (\w+) [\d.]+ mm \((\d+)\)", text)}
    # every pose held out in its fold's sampled region is counted once
    figured = int(np.isfinite(done.validation.held_out_mm).sum())
    assert set(per_surface) == {"table", "block"} and sum(counts.values()) == figured > 0.8 * len(data)
    # the surfaces' figures make up the whole held-out figure
    whole = np.sqrt(sum(counts[s] * float(per_surface[s]) ** 2 for s in counts) / figured)
    assert whole == pytest.approx(done.validation.rms_after_mm, abs=2e-3)
    assert "by radius: " in text
    saved = yaml.safe_load((tmp_path / "cal.yaml").read_text())["calibration"]["validation"]
    assert "held_out_mm" not in saved and saved["poses"] == len(data)


def test_the_verdict_of_contact_and_hole_data_gives_the_holes_3d_error_apart(tmp_path, data):
    import re

    import yaml

    from swiftpro_calibration.pipeline import calibrate

    done = calibrate(data, FitOptions(setups=SETUPS), tmp_path / "cal.yaml", folds=5)
    validation, holes = done.validation, data.is_hole
    held = np.array(validation.held_out_mm)
    assert validation.tool_point_poses == (holes & np.isfinite(held)).sum() > 0
    assert validation.contacts == data.is_contact.sum() > 0
    assert validation.tool_point_rms_mm == pytest.approx(np.sqrt(np.nanmean(held[holes] ** 2)))
    # a contact's error is one coordinate, a hole's three: the 3D figure is not the mixed one
    assert validation.tool_point_rms_mm > validation.rms_after_mm
    figure = re.search(r"the tool point in 3D \(the (\d+) holes and points; .*?RMS ([\d.]+) mm \(\+-([\d.]+)\)",
                       validation.line())
    assert figure and int(figure[1]) == validation.tool_point_poses
    assert "good to about" not in validation.line()  # measured on tracker points, not said of contacts and holes
    assert float(figure[2]) == pytest.approx(validation.tool_point_rms_mm, abs=1e-3)
    assert 0 < float(figure[3]) < validation.tool_point_rms_mm
    saved = yaml.safe_load((tmp_path / "cal.yaml").read_text())["calibration"]["validation"]
    assert saved["tool_point_rms_mm"] == pytest.approx(validation.tool_point_rms_mm)


def test_the_verdict_of_contacts_alone_says_it_is_of_heights(tmp_path, data):
    import yaml

    from swiftpro_calibration.pipeline import calibrate

    contacts = data.subset(np.flatnonzero(data.is_contact))
    done = calibrate(contacts, FitOptions(setups=SETUPS), tmp_path / "cal.yaml", folds=5)
    assert done.validation.tool_point_poses == 0
    assert "contacts measure heights alone" in done.validation.line()
    saved = yaml.safe_load((tmp_path / "cal.yaml").read_text())["calibration"]["validation"]
    assert "tool_point_rms_mm" not in saved


BASEPLATE_LAYOUT = {
    "surfaces": {"table": {"z_mm": -95.0},
                 "block": {"above": "table", "height_mm": 25.0, "region_mm": [155.0, -40.0, 275.0, 120.0]}},
    "template": {"pitch_mm": 8.0, "holes": [12, 12],
                 "placements": {"baseplate": {"surface": "table", "near_mm": [60.0, -250.0], "holes": [48, 48],
                                              "yaw_deg": 20.0},
                                "on_block": {"surface": "block", "near_mm": [170.0, -20.0]}}}}


def test_a_baseplate_under_the_reach_and_a_small_template_on_the_block_are_planned_where_a_tip_can_sit(tmp_path):
    from swiftpro_calibration.collecting import read_plan_rows
    from swiftpro_calibration.planning import plan_setup_visits, setup_candidates

    layout = Setups.from_dict(BASEPLATE_LAYOUT)
    assert layout.template.holes_of("baseplate") == (48, 48) and layout.template.holes_of("on_block") == (12, 12)
    candidates = setup_candidates(layout, 0, 100, seed=2)
    grid = {name: candidates.grid_mm[np.array(candidates.template) == name] for name in ("baseplate", "on_block")}
    assert grid["baseplate"].max() > 11 * 8.0 and grid["on_block"].max() <= 11 * 8.0  # each its own size
    path = tmp_path / "plan.csv"
    path.write_text(plan_setup_visits(layout, 40, 100, seed=2))
    holes = [r for r in read_plan_rows(path) if r.kind == "hole"]
    assert {r.template for r in holes} == {"baseplate", "on_block"}
    for r in holes:
        spec = BASEPLATE_LAYOUT["template"]["placements"][r.template]
        yaw = np.radians(spec.get("yaw_deg", 0.0))
        x, y = np.array(spec["near_mm"]) + r.grid_mm[0] * np.array([np.cos(yaw), np.sin(yaw)]) \
            + r.grid_mm[1] * np.array([-np.sin(yaw), np.cos(yaw)])  # the holes turned with the plate
        on_block = 155.0 <= x <= 275.0 and -40.0 <= y <= 120.0
        assert on_block == (r.template == "on_block")  # a block's holes on its top; none of the table's under it
        assert r.template == "on_block" or 150.0 <= np.hypot(x, y) <= 260.0  # the table's within the reach


@pytest.mark.parametrize("holes", [[0, 12], ["a", 3], [12], 7])
def test_a_placement_s_hole_count_that_is_no_count_is_refused_in_one_line(holes):
    document = {"surfaces": {"table": {}},
                "template": {"placements": {"p": {"surface": "table", "near_mm": [0, 0], "holes": holes}}}}
    with pytest.raises(CalibrationError, match="optionally holes"):
        Setups.from_dict(document)


def test_the_covered_volume_says_where_the_horizontal_error_was_measured(data):
    import re

    from swiftpro_calibration.pipeline import covered_volume

    nominal = Estimate(Geometry.nominal())
    tool, _ = Problem(PoseData(data.angles_deg, np.zeros_like(data.angles_deg))).predict(nominal)
    heading = np.degrees(np.arctan2(tool[:, 1], tool[:, 0]))
    # the holes kept only on one side: contacts reach farther round than the holes
    keep = data.is_contact | (data.is_hole & (heading < np.median(heading[data.is_hole])))
    some = data.subset(np.flatnonzero(keep))
    result = fit(some, FitOptions(setups=SETUPS))
    text = covered_volume(result, some)
    spans = re.findall(r"headings (-?\d+)\.\.(-?\d+) deg", text)
    assert len(spans) == 2, text
    (all_low, all_high), (hole_low, hole_high) = [(int(a), int(b)) for a, b in spans]
    assert all_low <= hole_low and hole_high < all_high
    assert "elsewhere only heights were" in text
    # with no contacts, nothing is measured by heights alone
    holes = some.subset(np.flatnonzero(some.is_hole))
    assert "only heights" not in covered_volume(result, holes)
    # nor with contacts where the holes are (the same poses, touched)
    touched = PoseData(holes.angles_deg, None, holes.surface, np.full((len(holes), 2), np.nan), ("",) * len(holes))
    text = covered_volume(result, holes.joined(touched))
    assert "measured (holes, points, views)" in text and "only heights" not in text


def test_the_covered_volume_warns_when_every_template_placement_is_small(data):
    from dataclasses import replace as changed

    from swiftpro_calibration.pipeline import covered_volume

    result = fit(data, FitOptions(setups=SETUPS))
    small = covered_volume(result, data)  # 12 x 12 holes of 8 mm in corners of the reach
    assert "the largest template placement spans" in small and "can be half the true error" in small
    wide = changed(data, grid_mm=data.grid_mm * 5.0)  # the same holes as if 40 mm apart: a plate under the reach
    assert "the largest template placement spans" not in covered_volume(result, wide)
