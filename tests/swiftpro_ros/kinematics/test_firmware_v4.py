"""Firmware 4.10.0's kinematics and reach rule (kinematics/firmware_v4.py), against 3.2.0's and by hand."""
import numpy as np
import pytest

from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics import firmware_v4 as v4
from swiftpro_ros.kinematics.firmware import Mode, Reach, ToolOffset
from swiftpro_ros.kinematics.firmware_v4 import WorkMode


@pytest.fixture(scope="module")
def legal_grid() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A grid over the poses 4.x accepts, a hair inside its limits (the round trip's 1e-9 could cross
    them) and off the base edges (x = 0 there)."""
    b, l, r = np.meshgrid(np.linspace(1, 179, 13), np.linspace(-3.99, 135.59, 41), np.linspace(-3.99, 119.89, 41))
    b, l, r = b.ravel(), l.ravel(), r.ravel()
    ok = v4.joint_reach(b, l, r) == Reach.OK
    return b[ok], l[ok], r[ok]


@pytest.mark.parametrize("tool", [*(m for m in WorkMode if m is not WorkMode.USER), ToolOffset(10.0, 20.0)])
def test_ik_then_fk_round_trips_on_a_grid_of_legal_poses(legal_grid, tool):
    base, left, right = legal_grid
    assert base.size > 5000  # the grid covers the workspace, not a corner of it
    points = np.array(v4.fk(base, left, right, tool))
    angles = np.array(v4.ik(*points, tool))
    assert np.abs(angles - np.array([base, left, right])).max() < 1e-8
    assert (v4.reach(*points, tool) == Reach.OK).all()


def test_the_same_angles_put_the_tool_0_8_mm_higher_than_3_2_0_does(legal_grid):
    new = np.array(v4.fk(*legal_grid, Mode.NORMAL))
    old = np.array(firmware.fk(*legal_grid, Mode.NORMAL))
    assert np.abs(new[:2] - old[:2]).max() < 1e-12
    assert new[2] - old[2] == pytest.approx(np.full(new.shape[1], 0.8), abs=1e-12)


def test_fk_at_a_hand_computed_pose_uses_the_107_4_mm_shoulder():
    # Both arms level, straight ahead: the arms, the 13.2 mm shoulder offset and the normal tool.
    point = np.array(v4.fk(90.0, 0.0, 0.0)).ravel()
    assert point == pytest.approx([142.07 + 158.81 + 13.2 + 56.65, 0.0, 107.4 - 74.55], abs=1e-9)


def test_pen_mode_is_43_mm_high_in_4_x_where_3_2_0_has_74_43():
    assert v4.tool_offset(Mode.PEN) == ToolOffset(43.0, 69.5)
    assert firmware.tool_offset(Mode.PEN) == ToolOffset(74.43, 69.5)
    for mode in (Mode.NORMAL, Mode.LASER, Mode.PRINT_3D):
        assert v4.tool_offset(mode) == firmware.tool_offset(mode)
    pen = np.array(v4.fk(90.0, 50.0, 20.0, WorkMode.PEN))
    normal = np.array(v4.fk(90.0, 50.0, 20.0, WorkMode.NORMAL))
    assert pen - normal == pytest.approx([69.5 - 56.65, 0.0, 74.55 - 43.0], abs=1e-12)


@pytest.mark.parametrize("angles, code", [
    ((90.0, -4.0, 60.0), Reach.OK),
    ((90.0, -4.001, 60.0), Reach.LEFT_LIMIT),
    ((90.0, 135.6, 30.0), Reach.OK),
    ((90.0, 135.601, 30.0), Reach.LEFT_LIMIT),
    ((90.0, 60.0, -4.0), Reach.OK),
    ((90.0, 60.0, -4.001), Reach.RIGHT_LIMIT),
    ((90.0, 40.0, 119.9), Reach.OK),
    ((90.0, 40.0, 119.901), Reach.RIGHT_LIMIT),
    ((90.0, 100.0, 70.0), Reach.OK),  # 180 - L - R = 10
    ((90.0, 100.0, 70.001), Reach.LEFT_PLUS_RIGHT),
    ((90.0, 20.0, 9.0), Reach.OK),  # 180 - L - R = 151
    ((90.0, 20.0, 8.999), Reach.ELBOW_INNER),
    ((0.0, 60.0, 60.0), Reach.OK),
    ((180.0, 60.0, 60.0), Reach.OK),
    ((-0.001, 60.0, 60.0), Reach.BASE_LIMIT),
    ((180.001, 60.0, 60.0), Reach.BASE_LIMIT),
    ((np.nan, 60.0, 60.0), Reach.BASE_LIMIT),
    ((90.0, np.nan, 60.0), Reach.OUT_OF_REACH),
])
def test_joint_rule_at_the_limit_boundaries(angles, code):
    assert int(v4.joint_reach(*angles)) == code


def test_negative_arm_angles_that_3_2_0_refuses_are_legal_in_4_x():
    assert int(firmware.joint_reach(90.0, -2.0, 60.0)) == Reach.LEFT_LIMIT
    assert int(v4.joint_reach(90.0, -2.0, 60.0)) == Reach.OK


def test_there_is_no_minimum_radius():
    # 3.2.0 refuses this point for its height-dependent minimum radius; 4.x checks the joints only.
    assert int(firmware.reach(120.0, 0.0, -20.0)) == Reach.MIN_RADIUS
    assert int(v4.reach(120.0, 0.0, -20.0)) == Reach.OK


def test_there_are_no_endstops():
    # Stretched to 180 - L - R = 151 straight ahead the tool is 360 mm out: beyond 3.2.0's 350 mm box.
    x, y, z = v4.fk(90.0, 20.0, 9.0)
    assert float(x) > 350.0
    assert int(firmware.reach(x, y, z - v4.Z_SHIFT_MM)) == Reach.ENDSTOP
    assert int(v4.reach(x, y, z)) == Reach.OK


def test_points_behind_the_base_are_unreachable():
    assert np.isnan(np.array(v4.ik(-1.0, 200.0, 100.0))).all()  # coord_effect2arm: NaN from the start
    assert int(v4.reach(-1.0, 200.0, 100.0)) == Reach.BASE_LIMIT
    assert int(v4.reach(1.0, 200.0, 100.0)) == Reach.OK
    assert "behind the base" in v4.describe(Reach.BASE_LIMIT)


def test_points_on_the_y_axis_take_base_0_or_180():
    assert float(v4.ik(0.0, 200.0, 100.0)[0]) == 180.0
    assert float(v4.ik(0.0, -200.0, 100.0)[0]) == 0.0
    assert int(v4.reach(0.0, 200.0, 100.0)) == Reach.OK


def test_a_tool_point_closer_than_the_front_offset_has_no_base_angle():
    # coord_effect2arm takes the front offset off along the point's direction: the wrist lands behind.
    assert np.isnan(v4.ik(30.0, 10.0, 50.0)[0])
    assert int(v4.reach(30.0, 10.0, 50.0)) != Reach.OK


def test_reach_is_vectorised_and_keeps_the_shape():
    x = np.array([[200.0, -5.0], [500.0, 120.0]])
    codes = v4.reach(x, 0.0, np.array([[100.0, 100.0], [100.0, -20.0]]))
    assert codes.shape == (2, 2)
    assert codes.tolist() == [[Reach.OK, Reach.BASE_LIMIT], [Reach.OUT_OF_REACH, Reach.OK]]
