import numpy as np
import pytest

from swiftpro_ros.errors import UnreachableError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Mode, Reach


@pytest.mark.parametrize("angles, point", [
    # Poses where every sine and cosine is 0 or +-1, worked by hand from the firmware's published
    # dimensions (SwiftProForArduino: lower arm 142.07, upper arm 158.81, MATH_L2 13.2 forward,
    # MATH_L1 106.6 up; normal mode's tool 56.65 ahead of and 74.55 below the wrist).
    ((90.0, 0.0, 0.0), (142.07 + 158.81 + 13.2 + 56.65, 0.0, 106.6 - 74.55)),  # both arms level, ahead
    ((90.0, 90.0, 0.0), (158.81 + 13.2 + 56.65, 0.0, 142.07 + 106.6 - 74.55)),  # lower arm straight up
    ((0.0, 0.0, 90.0), (0.0, -(142.07 + 13.2 + 56.65), -158.81 + 106.6 - 74.55)),  # upper arm down, to -y
    ((180.0, 90.0, 90.0), (0.0, 13.2 + 56.65, 142.07 - 158.81 + 106.6 - 74.55)),  # folded, to +y
])
def test_fk_matches_the_firmware_formula_at_hand_computed_poses(angles, point):
    assert np.array(firmware.fk(*angles)).ravel() == pytest.approx(point, abs=1e-9)


def test_fk_base_angle_rotates_about_z_with_x_forward_at_90_and_minus_y_at_0():
    x0, y0, _ = firmware.fk(0.0, 45.0, 30.0)
    x90, y90, _ = firmware.fk(90.0, 45.0, 30.0)
    assert x0 == pytest.approx(0.0, abs=1e-12) and y0 < 0
    assert y90 == pytest.approx(0.0, abs=1e-12) and x90 == pytest.approx(-y0)


@pytest.mark.parametrize("mode", list(Mode))
def test_ik_then_fk_returns_the_input_to_1e9_mm_in_every_mode(reachable_angles, mode):
    base, left, right = reachable_angles
    points = np.array(firmware.fk(base, left, right, mode))
    angles = np.array(firmware.ik(*points, mode))
    assert np.abs(angles - np.array([base, left, right])).max() < 1e-9
    assert np.abs(np.array(firmware.fk(*angles, mode)) - points).max() < 1e-9


def test_mode_offsets_move_the_tool_point_by_the_makers_constants():
    normal = np.array(firmware.fk(90.0, 50.0, 20.0, Mode.NORMAL))
    laser = np.array(firmware.fk(90.0, 50.0, 20.0, Mode.LASER))
    assert laser - normal == pytest.approx([64.4 - 56.65, 0.0, 74.55 - 51.04], abs=1e-12)


def test_polar_round_trip_and_convention():
    s, r, h = firmware.polar_from_cartesian(0.0, -200.0, 50.0)
    assert (s, r, h) == (pytest.approx(200.0), pytest.approx(0.0), pytest.approx(50.0))
    x, y, z = firmware.cartesian_from_polar(150.0, 90.0, 10.0)
    assert (x, y, z) == (pytest.approx(150.0), pytest.approx(0.0, abs=1e-12), pytest.approx(10.0))


def test_ik_rejects_target_below_min_radius():
    # The wrist is at z + 74.55 mm there: the circle is 51.2 mm, plus the 56.65 mm front offset.
    code = firmware.reach(100.0, 0.0, 20.0)
    assert code == Reach.MIN_RADIUS
    with pytest.raises(UnreachableError, match="minimum radius"):
        firmware.check_reachable(100.0, 0.0, 20.0)


def test_ik_rejects_target_beyond_both_arms():
    assert firmware.reach(500.0, 0.0, 100.0) == Reach.OUT_OF_REACH
    with pytest.raises(UnreachableError, match="farther than the two arms"):
        firmware.check_reachable(500.0, 0.0, 100.0)


def test_reach_names_the_joint_rule_that_fails():
    # Forward targets a lower arm past its limit, folded arms, and a base angle behind the arm.
    assert firmware.joint_reach(90.0, 140.0, 10.0) == Reach.LEFT_LIMIT
    assert firmware.joint_reach(90.0, 10.0, 125.0) == Reach.RIGHT_LIMIT
    assert firmware.joint_reach(90.0, 100.0, 100.0) == Reach.LEFT_PLUS_RIGHT
    assert firmware.joint_reach(90.0, 10.0, 10.0) == Reach.ELBOW_INNER
    assert firmware.joint_reach(190.0, 60.0, 40.0) == Reach.BASE_LIMIT
    assert firmware.reach(*firmware.fk(90.0, 60.0, 40.0)) == Reach.OK
    assert firmware.describe(Reach.ELBOW_INNER).startswith("180 - L - R above 151")


def test_reach_is_vectorised_and_keeps_the_shape():
    codes = firmware.reach(np.array([200.0, 100.0, 500.0]), np.zeros(3), np.array([100.0, 20.0, 100.0]))
    assert codes.tolist() == [Reach.OK, Reach.MIN_RADIUS, Reach.OUT_OF_REACH]


def test_joint_feed_stays_finite_when_part_of_the_straight_line_has_no_angles():
    # Both ends reachable; low near the base the line dips where the IK has no solution.
    start, target = [76.14, -82.87, 50.92], [65.7, 243.8, -49.1]
    assert firmware.reach(*start) == Reach.OK and firmware.reach(*target) == Reach.OK
    u = np.linspace(0.0, 1.0, 50)[:, None]
    line = np.add(start, u * np.subtract(target, start))
    assert not np.all(np.isfinite(np.stack(firmware.ik(*line.T), axis=1)))
    feed = firmware.joint_feed(start, target, 3000.0)
    assert np.isfinite(feed) and feed > 0.0


def test_within_limits_keeps_the_margin_from_the_joint_limits():
    from swiftpro_ros.kinematics.firmware import within_limits

    assert within_limits(90.0, 2.0, 40.0)  # allowed, with no margin asked
    assert not within_limits(90.0, 2.0, 40.0, margin_deg=3.0)  # 2 deg from the lower arm's limit
    assert within_limits(90.0, 4.0, 40.0, margin_deg=3.0)
    # ... and from the upper rules: L + R 2 deg below its maximum, the arm angles moved up by the margin
    assert within_limits(90.0, 110.0, 58.0) and not within_limits(90.0, 110.0, 58.0, margin_deg=3.0)
    assert within_limits(90.0, 108.0, 56.0, margin_deg=3.0)
    # the joints allow it, the tool point is out of the firmware's reach as a target
    assert not within_limits(90.0, 131.6, 20.0) and within_limits(90.0, 120.0, 20.0)


@pytest.mark.parametrize("joint_deg, cartesian_mm", [(28.2, 100.0), (1.4, 5.0), (70.2, 241.0), (0.3, 1.0)])
@pytest.mark.parametrize("joint_speed", [2.0, 5.0, 14.0, 40.0])
def test_g0_feed_gives_the_f_at_which_3_2_0_reaches_the_joint_speed(joint_deg, cartesian_mm, joint_speed):
    feed = firmware.g0_feed(joint_deg, cartesian_mm, joint_speed)
    reached = firmware.g0_joint_speed(joint_deg, cartesian_mm, feed)
    segments = firmware.g0_segments(cartesian_mm, feed)
    one_segment = firmware.g0_joint_speed(joint_deg, cartesian_mm, 60.0 * firmware.MAX_FEED_DEG_S)
    if one_segment >= joint_speed:  # long enough to reach it: at least the speed, above it only by
        # what whole segments leave (one segment more would be too short, or F too slow)
        assert joint_speed * (1 - 1e-9) <= reached <= joint_speed * (1 + 1.0 / segments) * (1 + 1e-9)
    else:  # too short to reach it in a single segment: the one segment
        assert segments == 1 and reached == pytest.approx(one_segment)
    # F sits mid-way in the range int() maps to that many segments: a rounding cannot change it
    assert firmware.g0_segments(cartesian_mm, feed * (1 + 1e-9)) == segments
    assert firmware.g0_segments(cartesian_mm, feed * (1 - 1e-9)) == segments


def test_g0_joint_speed_is_below_f_over_60_where_the_segments_look_ahead_too_little():
    # 100 mm, 28.2 joint degrees at F 3000: 200 segments of 0.14 deg reach 8.3 deg/s, not 50
    assert firmware.g0_joint_speed(28.2, 100.0, 3000.0) == pytest.approx(np.sqrt(2 * 200 * 1.18 * 28.2 / 200 + 1.7**2))
    assert firmware.g0_joint_speed(28.2, 100.0, 3000.0) < 3000.0 / 60 / 5
    assert firmware.g0_joint_speed(28.2, 100.0, 60.0) == pytest.approx(1.0)  # slow: F/60 itself
    # laser mode's 25 deg/s^2 reaches less
    assert firmware.g0_joint_speed(28.2, 100.0, 3000.0, Mode.LASER) < firmware.g0_joint_speed(28.2, 100.0, 3000.0)


def test_g0_choices_straddle_the_asked_speed_so_a_stream_can_keep_its_time():
    # a 2.5 mm move at 50 mm/s (0.05 s asked): one segment runs it early, two run it late
    start, target = np.array([200.0, 0.0, 100.0]), np.array([200.0, 2.5, 100.0])
    fast, slow = firmware.g0_choices(start, target, 3000.0)
    assert fast.feed == pytest.approx(firmware.joint_feed(start, target, 3000.0))
    assert fast.duration_s <= 0.05 < slow.duration_s
    assert firmware.g0_segments(2.5, slow.feed) == firmware.g0_segments(2.5, fast.feed) + 1
