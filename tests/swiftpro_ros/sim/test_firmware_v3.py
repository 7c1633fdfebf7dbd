"""Firmware 3.2.0 as simulated, over the simulated body, driven through its command API."""
import numpy as np
import pytest

from helpers.clock import FakeClock
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.firmware import ENCODER_STEP_DEG, Mode
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.protocol.messages import parse_command, parse_reply_line
from swiftpro_ros.sim.arm import Button, SimulatedArm, move_duration
from swiftpro_ros.sim.firmware_v3 import PLANNER_LOOKAHEAD_S, REFERENCE_A_DEG, REFERENCE_B_DEG, Firmware3
from swiftpro_ros.sim.truth import perturbed_geometry


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def arm(clock) -> SimulatedArm:
    return SimulatedArm(clock=clock)


@pytest.fixture
def fw(arm) -> Firmware3:
    return Firmware3(arm)


def reports(fw: Firmware3) -> list[str]:
    """The report lines due, without the CR that each carries before the port's LF."""
    return [line.removesuffix("\r") for line in fw.poll_reports()]


def run(fw: Firmware3, line: str):
    outcome = fw.execute(parse_command(line))
    return parse_reply_line(outcome.reply), outcome


def test_nominal_arm_tool_is_where_the_firmware_fk_says(arm, fw):
    angles = arm.physical_angles()
    assert arm.true_tool_point() == pytest.approx(np.array(firmware.fk(*angles)).ravel(), abs=1e-9)


def test_perturbed_arm_tool_is_not_where_the_firmware_thinks(clock):
    arm = SimulatedArm(perturbed_geometry(7), clock=clock)
    fw = Firmware3(arm)
    errors = []
    for i, target in enumerate([(250, 0, 150), (150, -150, 50), (120, 200, 120)]):
        _, outcome = run(fw, f"#{i} G0 X{target[0]} Y{target[1]} Z{target[2]} F6000")
        clock.t += 10
        errors.append(np.linalg.norm(arm.true_tool_point() - target))
    assert max(errors) > 0.3


def test_encoder_angles_are_12_bit_counts(arm, fw):
    reading = arm.encoder_angles()
    counts = (reading - np.array([0.031, 0.017, 0.052])) / ENCODER_STEP_DEG
    assert counts == pytest.approx(np.round(counts), abs=1e-9)
    assert np.abs(reading - arm.physical_angles()).max() <= ENCODER_STEP_DEG / 2 + 1e-12


def test_reported_position_is_the_nominal_fk_of_the_encoder_angles(clock):
    arm = SimulatedArm(perturbed_geometry(3), clock=clock)
    fw = Firmware3(arm)
    reply, _ = run(fw, "#1 P2220")
    expected = np.array(firmware.fk(*arm.encoder_angles())).ravel()
    assert [reply.values()[k] for k in "XYZ"] == pytest.approx(expected, abs=0.006)


def test_move_ack_comes_a_planner_lookahead_before_the_motion_ends(arm, fw, clock):
    start = np.array(firmware.fk(*arm.physical_angles())).ravel()
    reply, outcome = run(fw, f"#4 G0 X{start[0] + 20} Y{start[1]} Z{start[2]} F6000")
    length = joint_path_length(start, start + [20, 0, 0])
    duration = move_duration(length, firmware.g0_joint_speed(length, 20.0, 6000.0), 200.0)
    assert reply.accepted and reply.id == 4
    assert outcome.blocks and not outcome.reads_while_blocked  # idle() does not read serial
    assert outcome.send_at - arm.now() == pytest.approx(duration - PLANNER_LOOKAHEAD_S, abs=1e-4)  # 2 mm samples
    assert arm.is_moving()
    clock.t += duration / 2
    midway = np.array(firmware.fk(*arm.physical_angles())).ravel()
    assert start[0] + 5 < midway[0] < start[0] + 15
    clock.t += duration / 2 + 0.01
    assert not arm.is_moving()
    assert np.array(firmware.fk(*arm.physical_angles())).ravel() == pytest.approx(start + [20, 0, 0], abs=0.02)


def test_g2203_waits_for_every_queued_move(arm, fw, clock):
    run(fw, "#1 G0 X200 Y0 Z100 F3000")
    run(fw, "#2 G0 X200 Y50 Z100 F3000")
    _, sync = run(fw, "#3 G2203")
    _, query = run(fw, "#4 M2200")
    assert parse_reply_line(query.reply).text_value() == "1"
    clock.t += arm.real_delay(sync.send_at) + 1e-6
    assert not arm.is_moving()
    assert np.array(firmware.fk(*arm.physical_angles())).ravel() == pytest.approx([200, 50, 100], abs=0.02)


def test_unreachable_move_replies_ok_e22_and_does_not_move(arm, fw):
    before = arm.physical_angles()
    reply, _ = run(fw, "#5 G0 X500 Y0 Z100")
    assert reply.line() == "$5 ok E22 unreachable"
    assert np.array_equal(arm.physical_angles(), before)


def test_straight_path_through_the_minimum_radius_replies_e26(arm, fw, clock):
    # routine_valid: the line x = 40 passes the base axis inside the 51 mm circle of the wrist height.
    run(fw, "#1 G0 X40 Y-150 Z20 F6000")
    clock.t += 10
    reply, _ = run(fw, "#2 G0 X40 Y150 Z20 F6000")
    assert reply.line() == "$2 ok E26 unreachable"
    # The target rule's front offset is not taken off here: at x = 100 the path is allowed.
    assert run(fw, "#3 G0 X100 Y150 Z20 F6000")[0].line() == "$3 ok"


def test_without_power_moves_are_answered_ok_and_nothing_turns(arm, fw, clock):
    arm.power = False
    before = arm.physical_angles()
    assert run(fw, "#1 G0 X200 Y50 Z100 F6000")[0].line() == "$1 ok"  # no power check on moves
    clock.t += 10
    assert np.array_equal(arm.physical_angles(), before)
    position = run(fw, "#2 P2220")[0].values()  # the firmware believes it moved
    assert [position[k] for k in "XYZ"] == pytest.approx([200, 50, 100], abs=0.01)
    assert fw.execute(parse_command("#3 M17")).reply == "No Power Connected!\r\n$3 ok"
    assert run(fw, "#4 M2401 V22765")[0].line() == "$4 E24"  # the one command that says so
    assert run(fw, "#5 P2234")[0].line() == "$5 ok V0"
    fw.set_report_interval(0.1)
    clock.t += 0.2
    assert reports(fw) == ["No Power Connected!"]  # in place of @3


def test_bad_parameters_reply_e21_only_where_a_reply_is_built_and_unknown_codes_echo_like_marlin(arm, fw):
    assert fw.execute(parse_command("#1 P2206")).reply == "$1 E21 \r"  # "E21 " + an empty reply, println
    # ok_to_send for every command without needReply, whatever it made of its parameters
    assert fw.execute(parse_command("#2 M2120")).reply == "$2 ok"
    assert fw.execute(parse_command("#3 M2400 S9")).reply == "$3 ok"
    assert run(fw, "#4 P2400")[0].text_value() == "0"  # set_user_mode ignored S9
    outcome = fw.execute(parse_command("#5 G9999"))
    assert outcome.reply == 'echo:Unknown command: "G9999"'


def test_only_upper_case_codes_are_commands_and_lower_case_parameters_go_unseen(arm, fw):
    assert fw.receive_line("#1 g0 x200 y0 z100").reply == 'echo:Unknown command: "g0 x200 y0 z100"'
    outcome = fw.receive_line("#2 M2120 v0.5")
    assert outcome.reply == "$2 ok" and fw.state.report_interval_s == 0.0  # code_seen('V'): none


def test_replies_end_as_println_or_ok_to_send_end_them(arm, fw, clock):
    # the port adds LF to every line: needReply commands' replies carry CR before it, and a
    # G0's empty reply keeps the space after "ok"; ok_to_send's "ok" has none
    assert fw.execute(parse_command("#1 G0 X200 Y0 Z100 F3000")).reply == "$1 ok \r"
    assert fw.execute(parse_command("#2 P2203")).reply == "$2 ok V3.2.0\r"
    assert fw.execute(parse_command("#3 M2122 V0")).reply == "$3 ok"
    assert fw.execute(parse_command("#0 M2122 V0")).reply == "ok"  # serialNum 0: no id printed
    fw.set_report_interval(0.1)
    clock.t += 0.2
    assert [line[-1] for line in fw.poll_reports()] == ["\r"]  # msprintf(..., "@3 ...\r\n")


def test_device_info_queries_answer_like_firmware_3_2_0(arm, fw):
    answers = {code: run(fw, f"#1 {code}")[0].text_value() for code in ("P2201", "P2202", "P2203", "P2204", "P2205")}
    assert answers == {"P2201": "SwiftPro", "P2202": "3.3.0", "P2203": "3.2.0", "P2204": "3.2.0",
                       "P2205": "D43639C1A2B3"}


def test_angle_and_position_conversions_m2220_m2221_m2222(arm, fw):
    angles = run(fw, "#1 M2220 X200 Y0 Z100")[0].values()
    expected = np.array(firmware.ik(200, 0, 100)).ravel()
    assert [angles[k] for k in "BLR"] == pytest.approx(expected, abs=0.006)
    point = run(fw, f"#2 M2221 B{expected[0]} L{expected[1]} R{expected[2]}")[0].values()
    assert [point[k] for k in "XYZ"] == pytest.approx([200, 0, 100], abs=0.006)
    assert run(fw, "#3 M2222 X200 Y0 Z100 S0")[0].text_value() == "1"
    assert run(fw, "#4 M2222 X500 Y0 Z100 S0")[0].text_value() == "0"
    assert run(fw, "#5 M2220 X500 Y0 Z100")[0].line() == "$5 E22"


def test_mode_and_offsets_change_the_reported_tool_point(arm, fw):
    normal = run(fw, "#1 P2220")[0].values()
    run(fw, "#2 M2400 S1")
    laser = run(fw, "#3 P2220")[0].values()
    assert run(fw, "#4 P2400")[0].text_value() == "1"
    assert laser["Z"] - normal["Z"] == pytest.approx(74.55 - 51.04, abs=0.011)
    run(fw, "#5 M2410 S60")
    assert run(fw, "#6 P2220")[0].values()["Z"] - normal["Z"] == pytest.approx(74.55 - 60, abs=0.011)
    run(fw, "#7 M2411 S70")
    assert run(fw, "#8 P2221")[0].values()["S"] - normal["X"] == pytest.approx(70 - 56.65, abs=0.02)


def test_single_joint_moves_and_the_wrist_servo(arm, fw, clock):
    _, outcome = run(fw, "#1 G2202 N0 V60 F6000")
    clock.t += arm.real_delay(outcome.send_at) + 2.0
    assert run(fw, "#2 P2206 N0")[0].values()["V"] == pytest.approx(60.0, abs=0.06)
    run(fw, "#3 G2202 N3 V45")
    # read back from the servo's potentiometer through the firmware's integer map(): it truncates,
    # as the firmware itself does (the emulated board's 3.2.0 reads 29 for 30, 119 for 120)
    assert run(fw, "#4 P2206 N3")[0].text_value() == "44.00"
    assert run(fw, "#5 G2202 N1 V150")[0].line() == "$5 ok"  # no needReply: refused, yet ok


def test_polar_and_relative_moves(arm, fw, clock):
    run(fw, "#1 G2201 S200 R60 H80 F6000")
    clock.t += 10
    polar = run(fw, "#2 P2221")[0].values()
    assert [polar[k] for k in "SRH"] == pytest.approx([200, 60, 80], abs=0.3)
    run(fw, "#3 G2205 S10 R0 H-5 F6000")
    clock.t += 10
    polar = run(fw, "#4 P2221")[0].values()
    assert [polar[k] for k in "SRH"] == pytest.approx([210, 60, 75], abs=0.3)
    before = run(fw, "#5 P2220")[0].values()
    run(fw, "#6 G2204 X0 Y0 Z10 F6000")
    clock.t += 10
    assert run(fw, "#7 P2220")[0].values()["Z"] == pytest.approx(before["Z"] + 10, abs=0.3)


def test_quick_stop_halts_mid_move(arm, fw, clock):
    run(fw, "#1 G0 X250 Y0 Z100 F6000")
    clock.t += 0.3
    run(fw, "#2 M2000")
    stopped = arm.physical_angles()
    clock.t += 5
    assert np.array_equal(arm.physical_angles(), stopped)
    assert not arm.is_moving()


def test_detached_arm_is_moved_by_hand_and_the_encoders_see_it(clock):
    arm = SimulatedArm(perturbed_geometry(5), clock=clock)
    fw = Firmware3(arm)
    with pytest.raises(RuntimeError, match="detach them"):
        arm.move_by_hand(60, 50, 30)
    run(fw, "#1 M2019")
    assert run(fw, "#2 M2203 N1")[0].text_value() == "0"
    arm.move_by_hand(60, 50, 30)
    angles = run(fw, "#3 P2200")[0].values()
    assert [angles[k] for k in "BLR"] == pytest.approx([60, 50, 30], abs=0.05)
    assert arm.true_tool_point() == pytest.approx(vector_loop.tool_point(arm.geometry, 60, 50, 30)[0], abs=0.01)
    run(fw, "#4 M17")
    position = run(fw, "#5 P2220")[0].values()
    assert [position[k] for k in "XYZ"] == pytest.approx(np.array(firmware.fk(60, 50, 30)).ravel(), abs=0.3)


def test_pump_and_gripper_state_the_pump_grabbing_once_its_cup_is_sealed(arm, fw):
    run(fw, "#1 M2231 V1")
    run(fw, "#2 M2232 V1")
    assert run(fw, "#3 P2231")[0].text_value() == "1"  # working: running free
    assert run(fw, "#4 P2232")[0].text_value() == "1"
    arm.tip_switch = True  # the cup pressed onto something
    assert run(fw, "#4 P2231")[0].text_value() == "2"  # grabbing
    run(fw, "#5 M2231 V0")
    assert run(fw, "#6 P2231")[0].text_value() == "0"


def test_encoder_calibration_accepts_only_the_reference_key(arm, fw):
    assert run(fw, "#1 M2401 V22765")[0].line() == "$1 ok"
    assert run(fw, "#2 M2401 V1")[0].line() == "$2 E25"
    assert run(fw, "#3 M2401")[0].line() == "$3 E25"


@pytest.mark.parametrize("line, reference", [("M2401 V22765", REFERENCE_A_DEG), ("M2401 B", REFERENCE_B_DEG)])
def test_m2401_makes_the_pose_it_stands_in_read_as_the_reference_and_it_stays_over_a_reset(arm, fw, clock, line,
                                                                                               reference):
    run(fw, "#1 G0 X200 Y60 Z120 F3000")
    clock.t += 5.0
    assert run(fw, f"#2 {line}")[0].line() == "$2 ok"
    angles = run(fw, "#3 P2200")[0].values()
    assert [angles[k] for k in "BLR"] == pytest.approx(reference, abs=0.006)  # its two decimals
    fw.boot()
    angles = run(fw, "#4 P2200")[0].values()
    assert [angles[k] for k in "BLR"] == pytest.approx(reference, abs=0.006)  # stored in the EEPROM


def test_m2211_reads_the_on_chip_eeprom_blank_and_back_what_m2212_wrote(fw):
    assert run(fw, "#1 M2211 N0 A10 T1")[0].line() == "$1 ok V255"
    assert run(fw, "#2 M2211 N0 A10 T2")[0].line() == "$2 ok V-1"
    assert run(fw, "#3 M2212 N0 A400 T2 V-300")[1].reply == "$3 ok"  # no reply of its own: a bare ok
    assert run(fw, "#4 M2211 N0 A400 T2")[0].line() == "$4 ok V-300"
    run(fw, "#5 M2212 N0 A500 T4 V1.5")
    assert run(fw, "#6 M2211 N0 A500 T4")[0].line() == "$6 ok V1.50"
    assert run(fw, "#7 M2211 A10 T1")[0].line() == "$7 E21"


def test_position_reports_at_the_m2120_interval_and_motion_stop_report(arm, fw, clock):
    run(fw, "#1 M2120 V0.125")
    run(fw, "#2 M2122 V1")
    seen = []
    for _ in range(10):
        clock.t += 0.0625  # exact in binary, so the 0.125 s interval is hit exactly
        seen += reports(fw)
    positions = [r for r in seen if r.startswith("@3 ")]
    assert len(positions) == 5
    assert parse_reply_line(positions[0]).values()["R"] == 90.0
    _, outcome = run(fw, "#3 G0 X210 Y0 Z100 F6000")
    clock.t += 0.1
    assert "@9 V0" not in reports(fw)
    clock.t += 5
    assert "@9 V0" in reports(fw)
    run(fw, "#4 M2120 V0")
    clock.t += 1
    assert not [r for r in reports(fw) if r.startswith("@3")]


def real_duration_of_a_30_mm_move(time_scale: float) -> float:
    """Real (clock) seconds from a move's command until the arm stands at its target."""
    clock = FakeClock()
    arm = SimulatedArm(clock=clock, time_scale=time_scale)
    fw = Firmware3(arm)
    run(fw, "#1 G0 X200 Y0 Z100 F6000")
    clock.t += 60.0
    assert not arm.is_moving()
    run(fw, "#2 G0 X230 Y0 Z100 F6000")
    start, step = clock.t, 1e-3 / time_scale
    while arm.is_moving():
        clock.t += step
        assert clock.t - start < 10.0, "the move never ended"
    assert np.array(firmware.fk(*arm.physical_angles())).ravel() == pytest.approx([230, 0, 100], abs=0.02)
    return clock.t - start


def joint_path_length(a, b, samples: int = 2000) -> float:
    """Degrees the joints travel (Euclidean in joint space) along the straight line a -> b."""
    points = np.asarray(a, float) + np.linspace(0, 1, samples)[:, None] * (np.asarray(b, float) - a)
    angles = np.stack(firmware.ik(points[:, 0], points[:, 1], points[:, 2]), axis=1)
    return float(np.sum(np.linalg.norm(np.diff(angles, axis=0), axis=1)))


def test_f_is_the_joint_space_rate_in_degrees_per_minute(arm, fw, clock):
    # line_to_destination queues segments with buffer_line(..., F/60) and the planner's axes are degrees.
    run(fw, "#1 G2202 N0 V90 F6000")
    clock.t += 10
    _, outcome = run(fw, "#2 G2202 N0 V30 F6000")  # 60 degrees at 100 deg/s, 200 deg/s^2
    assert outcome.send_at + PLANNER_LOOKAHEAD_S - arm.now() == pytest.approx(move_duration(60, 100, 200), abs=1e-6)
    clock.t += 10  # from rest: queued behind the last one, the planner would join them
    _, slow = run(fw, "#3 G2202 N0 V90 F600")  # 10 deg/s
    assert slow.send_at + PLANNER_LOOKAHEAD_S - arm.now() == pytest.approx(move_duration(60, 10, 200), abs=1e-6)


def test_a_g0_goes_as_fast_as_its_segments_look_ahead_allow_not_f_over_60(arm, fw, clock):
    # line_to_destination's 1/100 s Cartesian segments: the planner holds about 1.18 of them ahead
    # (measured on the firmware itself), so a G0 at F 3000 over 100 mm runs at ~8 deg/s, not 50
    run(fw, "#1 G0 X200 Y0 Z100 F3000")
    clock.t += 60
    _, outcome = run(fw, "#2 G0 X200 Y100 Z100 F3000")
    length = joint_path_length([200, 0, 100], [200, 100, 100])
    speed = firmware.g0_joint_speed(length, 100.0, 3000.0)
    assert speed < 50.0 / 5
    assert outcome.send_at + PLANNER_LOOKAHEAD_S - arm.now() == \
        pytest.approx(move_duration(length, speed, 200.0), rel=1e-4)


def test_f_is_modal(arm, fw, clock):
    run(fw, "#1 G2202 N0 V90 F600")
    clock.t += 20
    _, outcome = run(fw, "#2 G2202 N0 V60")  # no F: the last one stays
    assert outcome.send_at + PLANNER_LOOKAHEAD_S - arm.now() == pytest.approx(move_duration(30, 10, 200), abs=1e-6)


def test_time_scale_runs_motion_faster():
    real_time = real_duration_of_a_30_mm_move(1.0)
    length = joint_path_length([200, 0, 100], [230, 0, 100])
    expected = move_duration(length, firmware.g0_joint_speed(length, 30.0, 6000.0), 200.0)
    assert real_time == pytest.approx(expected, rel=0.02)
    assert real_duration_of_a_30_mm_move(10.0) == pytest.approx(real_time / 10.0, rel=0.01)


def test_true_geometry_of_another_mode_moves_the_tool(clock):
    arm = SimulatedArm(Geometry.nominal(Mode.PEN), clock=clock)
    fw = Firmware3(arm)
    run(fw, "#1 M2400 S3")
    reply = run(fw, "#2 P2220")[0].values()
    assert arm.true_tool_point() == pytest.approx([reply[k] for k in "XYZ"], abs=0.15)


def test_an_unreachable_polar_move_is_refused_without_the_forced_ok(arm, fw):
    # uarm_gcode_G2201 returns the error itself; only the Cartesian moves force `ok E22 unreachable`.
    assert run(fw, "#1 G2201 S500 R90 H100 F6000")[0].line() == "$1 E22"


def test_quick_stop_throws_away_moves_for_half_a_second_and_the_position_drifts(arm, fw, clock):
    run(fw, "#1 G0 X250 Y0 Z100 F6000")
    clock.t += 0.2
    run(fw, "#2 M2000")
    stopped = arm.physical_angles()
    assert run(fw, "#3 G0 X200 Y80 Z100 F6000")[0].line() == "$3 ok"  # answered, never run
    clock.t += 5
    assert np.array_equal(arm.physical_angles(), stopped)
    believed = run(fw, "#4 P2220")[0].values()
    assert [believed[k] for k in "XYZ"] == pytest.approx([200, 80, 100], abs=0.01)  # not where it stands
    run(fw, "#5 M17")  # update_current_pos: the encoders again
    measured = run(fw, "#6 P2220")[0].values()
    assert [measured[k] for k in "XYZ"] == pytest.approx(np.array(firmware.fk(*stopped)).ravel(), abs=0.3)


def test_quick_stop_drops_the_commands_queued_behind_it(arm, fw):
    assert fw.execute(parse_command("#1 M2000")).drops_queued
    assert not fw.execute(parse_command("#2 P2220")).drops_queued


def test_p2220_is_the_commanded_position_until_the_encoders_are_read_again(clock):
    arm = SimulatedArm(perturbed_geometry(3), clock=clock)
    fw = Firmware3(arm)
    run(fw, "#1 G0 X200.004 Y10 Z100 F6000")
    commanded = run(fw, "#2 P2220")[0].values()
    assert [commanded[k] for k in "XYZ"] == [200.0, 10.0, 100.0]  # at once, mid-move, exactly the target
    clock.t += 10
    run(fw, "#3 M2400 S0")
    measured = run(fw, "#4 P2220")[0].values()
    assert [measured[k] for k in "XYZ"] != [200.0, 10.0, 100.0]  # 12-bit encoders seldom land on it
    assert [measured[k] for k in "XYZ"] == pytest.approx([200, 10, 100], abs=0.3)


def test_p2206_is_followed_by_an_empty_line_and_refuses_joints_past_3(arm, fw):
    assert fw.execute(parse_command("#1 P2206 N3")).reply == "$1 ok V90.00\r\n\r"
    assert run(fw, "#2 P2206 N4")[0].line() == "$2 E22"


def test_the_forced_unreachable_reply_is_followed_by_an_empty_line(arm, fw):
    assert fw.execute(parse_command("#1 G0 X500 Y0 Z100")).reply == "$1 ok E22 unreachable\r\n\r"


def test_position_reports_carry_the_wrist_potentiometer_in_whole_degrees(arm, fw, clock):
    arm.wrist_pot_deg = 47.6  # the servo's feedback, not the command
    run(fw, "#1 M2120 V0.1")
    clock.t += 0.2
    report = reports(fw)[0]
    assert report.endswith(" R47.00")  # map()'s integer division truncates


def test_a_menu_click_lets_the_motors_go_unless_the_buttons_are_reported(arm, fw, clock):
    fw.started()
    arm.press(Button.PLAY, long=True)
    arm.press(Button.MENU)
    assert not [r for r in reports(fw) if r.startswith("@4")]
    assert not any(arm.motors_on)  # handleButtonEvent: learning mode
    run(fw, "#1 M17")
    assert run(fw, "#2 M2213 V0")[0].line() == "$2 ok"
    arm.press(Button.MENU)
    arm.press(Button.PLAY, long=True)
    assert [r for r in reports(fw) if r.startswith("@4")] == ["@4 B0 V1", "@4 B1 V2"]
    assert all(arm.motors_on)


def test_power_is_reported_a_second_after_start_and_on_every_change(arm, fw, clock):
    fw.boot()
    fw.started()
    assert not [r for r in reports(fw) if r.startswith("@5")]
    clock.t += 1.01
    assert "@5 V1" in reports(fw)
    arm.power = False
    clock.t += 0.1
    assert "@5 V0" in reports(fw)
    assert "@5 V0" not in reports(fw)


def test_the_tip_switch_is_reported_when_it_changes(arm, fw):
    arm.tip_switch = True
    assert "@6 N0 V1" in reports(fw)
    assert run(fw, "#1 P2233")[0].text_value() == "1"
    arm.tip_switch = False
    assert "@6 N0 V0" in reports(fw)


def test_dwell_waits_for_the_motion_to_end_first(arm, fw, clock):
    run(fw, "#1 G0 X200 Y60 Z100 F6000")
    _, dwell = run(fw, "#2 G2004 P500")
    assert dwell.send_at == pytest.approx(arm.motion_end() + 0.5)


def test_a_boot_without_power_never_reads_the_encoders(arm, fw):
    arm.power = False
    lines = [line for _, line in fw.boot()]
    assert lines[0] == "start" and "No Power Connected!\r" in lines  # println
    arm.power = True
    assert not np.allclose(run(fw, "#1 P2200")[0].values()["L"], 0.0)  # the encoders are real ...
    reply = run(fw, "#2 M2221 B0 L0 R0")[0].values()  # ... but the firmware stands where it believes
    assert fw.planned_xyz() == pytest.approx([reply[k] for k in "XYZ"], abs=0.01)
