"""The simulated table, block, template and tip switch: where a probe triggers, where a seated tip sits."""
import numpy as np
import pytest

from swiftpro_ros.sim import scene as sc
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import drawn

SCENE = sc.Scene(trigger_noise_mm=0.0, seating_noise_mm=0.0)
TRUTH = perturbed_geometry(5, scale=2.0)


def test_a_block_top_is_parallel_to_the_table_at_its_height_along_the_normal():
    top = SCENE.surface("block")
    assert (top.slope_x_deg, top.slope_y_deg) == (SCENE.table.slope_x_deg, SCENE.table.slope_y_deg)
    assert (top.height_mm - SCENE.table.height_mm) * SCENE.table.normal()[2] == pytest.approx(25.0)
    with pytest.raises(ValueError, match="no surface"):
        SCENE.surface("shelf")


@pytest.mark.parametrize("errors", [sc.NONE, drawn(5)], ids=["rigid", "unmodelled errors"])
def test_the_tip_switch_closes_when_the_true_tool_is_the_spring_travel_below_the_surface(errors):
    rng = np.random.default_rng(0)
    for surface, xy in (("table", sc.table_targets(20, rng, avoid=tuple(SCENE.blocks.values()))),
                        ("block", SCENE.blocks["block"].random_points(20, rng))):
        joints = sc.probed_joints(TRUTH, SCENE, surface, xy, errors)
        tool = sc.true_tool(TRUTH, errors, joints)
        plane = SCENE.surface(surface)
        assert tool[:, 2] - plane.z(tool[:, 0], tool[:, 1]) == pytest.approx(-SCENE.spring_travel_mm, abs=1e-6)
        assert tool[:, :2] == pytest.approx(xy, abs=6.0)  # over the target, but for the arm's own error (mm)


def test_an_arm_whose_tool_is_far_above_its_firmware_model_still_touches_the_table_it_probes():
    from swiftpro_ros.kinematics import firmware
    from swiftpro_ros.kinematics.geometry import Geometry

    far = Geometry.nominal().with_values(shoulder_height_mm=Geometry.nominal()["shoulder_height_mm"] + 14.0)
    rng = np.random.default_rng(1)
    xy = sc.table_targets(30, rng, avoid=tuple(SCENE.blocks.values()))
    commanded = np.column_stack(firmware.ik(xy[:, 0], xy[:, 1], SCENE.table.z(xy[:, 0], xy[:, 1])))
    lifted = sc.true_tool(far, sc.NONE, commanded)[:, 2] - SCENE.table.z(xy[:, 0], xy[:, 1])
    assert lifted.max() > 10.0  # farther than the first bracket around the table
    joints = sc.probed_joints(far, SCENE, "table", xy)
    tool = sc.true_tool(far, sc.NONE, joints)
    assert len(joints) >= 25  # only targets where the linkage stops closing first are left out
    assert tool[:, 2] - SCENE.table.z(tool[:, 0], tool[:, 1]) == pytest.approx(-SCENE.spring_travel_mm, abs=1e-6)


def test_a_target_where_the_true_linkage_stops_closing_before_the_switch_is_left_out_and_the_others_touch():
    from swiftpro_ros.kinematics.geometry import Geometry

    far = Geometry.nominal().with_values(shoulder_height_mm=Geometry.nominal()["shoulder_height_mm"] + 14.0)
    xy = np.array([[200.0, -150.0], [310.0, -150.0], [180.0, 60.0]])  # the middle one beyond the true reach
    joints = sc.probed_joints(far, SCENE, "table", xy)
    assert len(joints) == 2
    tool = sc.true_tool(far, sc.NONE, joints)
    assert tool[:, 2] - SCENE.table.z(tool[:, 0], tool[:, 1]) == pytest.approx(-SCENE.spring_travel_mm, abs=1e-6)
    assert tool[:, :2] == pytest.approx(xy[[0, 2]], abs=6.0)


def test_a_seated_tip_is_at_the_hole_and_the_holes_keep_their_spacing():
    grid = np.array([[0.0, 0.0], [8.0, 0.0], [0.0, 8.0], [80.0, 40.0]])
    holes = SCENE.hole("on_table", grid)
    assert np.linalg.norm(holes[1] - holes[0]) == pytest.approx(8.0) and np.linalg.norm(holes[2] - holes[0]) == \
        pytest.approx(8.0)
    joints = sc.seated_joints(TRUTH, SCENE, "on_table", grid, drawn(5))
    assert sc.true_tool(TRUTH, drawn(5), joints) == pytest.approx(holes, abs=1e-6)


def test_a_hole_only_seated_beyond_the_joints_limits_is_refused_as_the_arm_refuses_it_by_hand():
    from dataclasses import replace

    # far out on the table the shoulder leans forward past its limit (L < 0) before the linkage stops
    # closing; 20 mm closer in it is within
    far = replace(SCENE, placements={"far": sc.Placement("table", 315.0, 0.0, 0.0)})
    with pytest.raises(ValueError, match="cannot be put in a hole of far there by hand: left motor"):
        sc.hole_visits(TRUTH, far, "far", np.array([[0.0, 0.0]]), drawn(5))
    within = replace(SCENE, placements={"within": sc.Placement("table", 295.0, 0.0, 0.0)})
    assert len(sc.hole_visits(TRUTH, within, "within", np.array([[0.0, 0.0]]), drawn(5)).angles_deg) == 1


def test_readings_are_whole_encoder_counts_of_the_joints_with_their_error():
    joints = np.array([[90.0, 60.0, 40.0], [10.0, 20.0, 30.0]])
    readings = sc.readings_of(joints, drawn(5))
    counts = readings / (360.0 / 4096.0)
    assert counts == pytest.approx(np.round(counts), abs=1e-9)
    assert np.abs(readings - joints).max() < 0.5  # the encoders' error and a half count at most


def test_a_visit_keeps_the_true_joints_its_readings_were_taken_at():
    errors = drawn(5)
    rng = np.random.default_rng(2)
    visits = sc.contact_visits(TRUTH, SCENE, "table", sc.table_targets(5, rng, avoid=tuple(SCENE.blocks.values())),
                               errors) + sc.hole_visits(TRUTH, SCENE, "on_table", np.array([[8.0, 16.0]]), errors)
    assert visits.joints_deg.shape == (6, 3)
    assert visits.angles_deg == pytest.approx(sc.readings_of(visits.joints_deg, errors))
    assert not np.allclose(visits.angles_deg, visits.joints_deg, atol=1e-3)  # readings are not the truth
