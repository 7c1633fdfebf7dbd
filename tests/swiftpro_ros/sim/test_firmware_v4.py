"""Firmware 4.10.0 as simulated (sim/firmware_v4.py), over the simulated body, driven line by line."""
import re

import numpy as np
import pytest

from helpers.clock import FakeClock
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics import firmware_v4 as v4
from swiftpro_ros.kinematics.firmware import Reach
from swiftpro_ros.protocol.messages import Echo, parse_command, parse_reply_line
from swiftpro_ros.sim.arm import SimulatedArm, move_duration
from swiftpro_ros.sim.firmware_v3 import BOOTLOADER_S
from swiftpro_ros.sim.firmware_v4 import BEEP_S, POWER_CHECK_S, REFERENCE_POINT_B, Firmware4, filter_line

FOUR_DECIMALS = re.compile(r"^-?\d+\.\d{4}$")


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def arm(clock) -> SimulatedArm:
    return SimulatedArm(clock=clock)


@pytest.fixture
def fw(arm, clock) -> Firmware4:
    """Booted, its command loop running and the boot beep over."""
    firmware4 = Firmware4(arm)
    firmware4.boot()
    firmware4.started()
    clock.t += BEEP_S + 0.01
    return firmware4


def run(fw: Firmware4, line: str):
    outcome = fw.receive_line(line)
    return parse_reply_line(outcome.reply), outcome


def settle(arm: SimulatedArm, clock: FakeClock) -> None:
    clock.t += arm.motion_end() - arm.now() + 0.01  # the clock counts from the arm's epoch
    assert not arm.is_moving()


def measured_xyz(fw: Firmware4) -> np.ndarray:
    values = run(fw, "#99 P2220")[0].values()
    return np.array([values[k] for k in "XYZ"])


# ---- start-up ----
def test_boot_prints_the_grbl_free_start_lines_then_at_1(arm):
    fw = Firmware4(arm)
    lines = fw.boot()
    assert lines[0] == (BOOTLOADER_S, "")  # the bootloader's window: nothing printed
    assert [text for _, text in lines[1:]] == [
        "angle offset:0.0000\r", "device name : SwiftPro\r", "soft ver : V4.10.0\r", "api ver : V4.0.5\r",
        "work mode : 0\r", "@1"]  # the port adds the LF: CR LF for the first five, LF alone for @1
    assert sum(delay for delay, _ in lines[1:]) < 0.1  # no Marlin-style one-second init
    assert Firmware4.LINE_END == "\n" and not Firmware4.KEEPS_BYTES_DURING_INIT
    assert (Firmware4.RX_BYTES, Firmware4.QUEUE_SLOTS) == (128, 20)


def test_power_is_reported_a_few_ms_after_the_loop_starts_and_only_with_power(arm, clock):
    fw = Firmware4(arm)
    fw.boot()
    fw.started()
    assert not [line for line in fw.poll_reports() if line.startswith("@5")]
    clock.t += POWER_CHECK_S + 0.001
    assert "@5 V1" in fw.poll_reports()
    arm.power = False
    assert "@5 V0" in fw.poll_reports()
    unpowered = Firmware4(SimulatedArm(clock=clock))
    unpowered.arm.power = False
    unpowered.boot()
    unpowered.started()
    clock.t += 1.0
    assert not [line for line in unpowered.poll_reports() if line.startswith("@5")]  # the start state is 0


def test_the_work_mode_survives_a_reset_in_eeprom(fw):
    run(fw, "#1 M2400 S1")
    assert "work mode : 1\r" in [text for _, text in fw.boot()]
    assert run(fw, "#2 P2400")[0].text_value() == "1"


def test_during_the_boot_beep_g_replies_and_motion_wait_but_p_is_answered(arm, clock):
    fw = Firmware4(arm)
    fw.boot()
    fw.started()
    start = arm.physical_angles()
    _, move = run(fw, "#1 G2202 N0 V60 F100")
    reply, query = run(fw, "#2 P2201")
    assert move.when_idle and not query.when_idle
    assert reply.line() == "$2 ok SwiftPro"
    assert fw.busy()
    clock.t += BEEP_S - 0.01
    assert fw.busy() and np.array_equal(arm.physical_angles(), start)  # the move waits for the beep
    clock.t += 0.03
    assert not np.array_equal(arm.physical_angles(), start)
    settle(arm, clock)
    assert not fw.busy()
    assert run(fw, "#3 P2206 N0")[0].values()["V"] == pytest.approx(60.0, abs=0.06)


def test_twenty_sync_commands_fill_the_queue_while_paused_and_the_next_is_dropped(arm, clock):
    fw = Firmware4(arm)
    fw.boot()
    fw.started()
    for i in range(20):
        assert run(fw, f"#{i} M2122 V0")[1].when_idle
    dropped = fw.receive_line("#20 M2231 V1")
    assert dropped.reply == "E23 buffer full\r"  # no id, CR LF on the wire
    assert not fw.state.pump
    clock.t += BEEP_S + 0.001
    assert run(fw, "#21 M2122 V0")[0].line() == "$21 ok"  # the pause is over


# ---- line input ----
def test_the_line_filter_drops_blanks_and_comments_and_upper_cases():
    assert filter_line("#1 g0 x10\ty20 (a comment) z30 ; the rest") == (0, "#1G0X10Y20Z30")
    assert filter_line("/M2231 V1") == (0, "M2231V1")


def test_lowercase_commands_with_comments_are_understood(fw):
    assert run(fw, "#1 p2201 (name)")[0].line() == "$1 ok SwiftPro"


def test_lines_not_starting_with_g_m_p_s_or_hash_get_no_reply(fw):
    for line in ("hello", "X5", "; just a comment", "N10 G0 X1"):
        assert fw.receive_line(line) is None


def test_an_80_character_line_prints_error_e23_and_its_rest_is_a_new_line(fw):
    outcome = fw.receive_line("#1 M2122 V0 " + "Q" * 70 + "P2201")
    # '#1M2122V0' + 70 Q = 79 stored; the next character ('P') overflows and is lost; '2201' is left.
    assert outcome.reply == "error: E23\n\r"
    outcome = fw.receive_line("A" * 79 + "XP2201")  # the rest 'P2201' is a whole command again
    assert outcome.reply == "error: E23\n\r\nok SwiftPro"


def test_leading_zeros_of_the_id_are_echoed(fw):
    assert fw.receive_line("#007 P2400").reply == "$007 ok V0"


def test_a_command_without_an_id_is_answered_without_one(fw):
    assert fw.receive_line("M2122 V1").reply == "ok"
    assert fw.receive_line("P2234").reply == "ok V1"


# ---- replies ----
def test_g0_reply_waits_until_the_arm_is_idle_while_p_is_answered_at_once(fw, arm, clock):
    reply, move = run(fw, "#1 G0 X200 Y50 Z100 F100")
    assert reply.line() == "$1 ok" and move.when_idle and not move.blocks
    _, query = run(fw, "#2 P2220")
    assert not query.when_idle
    clock.t += 0.05
    assert arm.is_moving() and fw.busy()  # the port holds the G0's ok meanwhile
    settle(arm, clock)
    assert not fw.busy()
    assert measured_xyz(fw) == pytest.approx([200, 50, 100], abs=0.3)


def test_m_replies_are_held_while_moving_but_run_at_once(fw, arm, clock):
    run(fw, "#1 G0 X200 Y50 Z100 F100")
    _, pump = run(fw, "#2 M2231 V1")
    assert pump.when_idle and fw.busy()
    assert fw.state.pump  # on at the start of the move, answered at its end


@pytest.mark.parametrize("line", ["#1 G9999", "#1 M9999", "#1 M2000", "#1 M2200", "#1 G2203", "#1 G4 P1"])
def test_unknown_and_removed_g_m_codes_reply_e20(fw, line):
    assert run(fw, line)[0].line() == "$1 E20"


def test_m2213_is_an_ok_no_op_and_nothing_reports_buttons(fw, arm):
    assert run(fw, "#1 M2213 V0")[0].line() == "$1 ok"
    arm.press(0)
    assert not [line for line in fw.poll_reports() if line.startswith("@4")]


def test_a_g1_without_any_f_yet_gets_an_empty_reply(fw):
    assert fw.receive_line("#5 G1 X200 Y0 Z100").reply == "$5"  # STATUS_GCODE_UNDEFINED_FEED_RATE


def test_malformed_uarm_parameters_print_sscanf_1_before_e21(fw):
    assert fw.receive_line("#1 G2201 S200 R90 H100").reply == "sscanf 1\r\n$1 E21"  # F missing
    assert fw.receive_line("#2 G2204 Y10 X0 Z0 F10").reply == "sscanf 1\r\n$2 E21"  # order is fixed
    assert fw.receive_line("#3 M2122 V7").reply == "$3 E21"  # one-digit checks print nothing


def test_query_numbers_have_4_decimals(fw):
    for line, letters in (("#1 P2200", "BLR"), ("#2 P2220", "XYZ"), ("#3 P2221", "SRH"),
                          ("#4 M2220 X200 Y0 Z100", "BLR"), ("#5 M2221 B90 L60 R30", "XYZ")):
        payload = run(fw, line)[0].payload
        assert [word[0] for word in payload] == list(letters)
        assert all(FOUR_DECIMALS.match(word[1:]) for word in payload), payload


def test_device_queries(fw):
    answers = {code: fw.receive_line(f"#1 {code}").reply for code in ("P2201", "P2202", "P2203", "P2204")}
    assert answers == {"P2201": "$1 ok SwiftPro", "P2202": "$1 ok V3.3.1", "P2203": "$1 ok V4.10.0",
                       "P2204": "$1 ok V4.0.5"}  # P2201 has no V; P2204 is the API version
    assert re.fullmatch(r"\$1 ok V[0-9A-F]{12}", fw.receive_line("#1 P2205").reply)


def test_p2231_with_the_pump_on_prints_the_adc_values_into_the_reply_line(fw, arm):
    assert fw.receive_line("#1 P2231").reply == "$1 ok V0"
    run(fw, "#2 M2231 V1")
    reply = fw.receive_line("#3 P2231").reply
    assert re.fullmatch(r"value:\d+      value2:\d+\$3 ok V1", reply)
    assert isinstance(parse_reply_line(reply), Echo)  # a client that wants '$' first loses it
    arm.tip_switch = True
    assert fw.receive_line("#4 P2231").reply.endswith("$4 ok V2")  # sealed on something
    run(fw, "#5 M2231 V2")  # the suction variant drives the other pump pin: no ADC text
    assert fw.receive_line("#6 P2231").reply == "$6 ok V0"


def test_m2220_has_no_reach_check_and_prints_nan(fw):
    assert fw.receive_line("#1 M2220 X500 Y0 Z100").reply == "$1 ok B90.0000 Lnan Rnan"


def test_m2222_needs_p_and_answers_the_joint_rule(fw):
    assert run(fw, "#1 M2222 X200 Y0 Z100 P0")[0].text_value() == "1"
    assert run(fw, "#2 M2222 X-10 Y200 Z100 P0")[0].text_value() == "0"
    assert run(fw, "#3 M2222 X200 Y90 Z100 P1")[0].text_value() == "1"  # P1: X, Y, Z are S, R, H
    assert run(fw, "#4 M2222 X200 Y200 Z100 P1")[0].text_value() == "0"  # R200: behind the base
    assert fw.receive_line("#5 M2222 X200 Y0 Z100").reply == "sscanf 1\r\n$5 E21"


# ---- G0: feed, units, targets ----
def test_g0_with_f_zero_after_boot_answers_ok_and_does_not_move(fw, arm):
    before = arm.physical_angles()
    assert run(fw, "#1 G0 X200 Y50 Z100")[0].line() == "$1 ok"
    assert not arm.is_moving() and np.array_equal(arm.physical_angles(), before)


@pytest.mark.parametrize("feed", [5.0, 50.0, 400.0])
def test_f_is_planner_units_per_minute_with_80_joint_degrees_each(fw, arm, feed):
    start = float(run(fw, "#1 P2206 N0")[0].values()["V"])
    now = arm.now()
    _, outcome = run(fw, f"#2 G2202 N0 V{start - 30:.4f} F{feed}")  # the base alone, 30 degrees
    assert outcome.when_idle
    expected = move_duration(30.0, feed * 80.0 / 60.0, 800.0)  # deg, deg/s, deg/s^2 (10 pu/s^2)
    assert arm.motion_end() - now == pytest.approx(expected, rel=1e-3)


def test_a_large_3_2_0_style_f_is_limited_by_the_acceleration_alone(fw, arm):
    start = float(run(fw, "#1 P2206 N0")[0].values()["V"])
    now = arm.now()
    run(fw, f"#2 G2202 N0 V{start - 30:.4f} F10000")
    assert arm.motion_end() - now == pytest.approx(2.0 * np.sqrt(30.0 / 800.0), rel=1e-3)


def test_f_is_modal_kept_by_m17_and_back_to_0_after_a_reset_byte(fw, arm, clock):
    run(fw, "#1 G0 X200 Y0 Z100 F200")
    settle(arm, clock)
    run(fw, "#2 M17")
    run(fw, "#3 G0 X210 Y0 Z100")  # no F: M17 (update_motor_position) leaves gc_state.feed_rate alone
    assert arm.is_moving()
    settle(arm, clock)
    assert measured_xyz(fw) == pytest.approx([210, 0, 100], abs=0.3)
    assert fw.realtime(0x18) == ["ok"]
    before = arm.physical_angles()
    run(fw, "#4 G0 X200 Y0 Z100")
    assert not arm.is_moving() and np.array_equal(arm.physical_angles(), before)


def test_missing_g0_axes_come_from_0_0_0_after_boot_and_after_m17(fw, arm, clock):
    run(fw, "#1 G0 X200 F200")  # aims at (200, 0, 0)
    settle(arm, clock)
    assert measured_xyz(fw) == pytest.approx([200, 0, 0], abs=0.3)
    run(fw, "#2 G0 Z100")  # from the last target: (200, 0, 100)
    settle(arm, clock)
    assert measured_xyz(fw) == pytest.approx([200, 0, 100], abs=0.3)
    run(fw, "#3 M17")
    run(fw, "#4 G0 X180")  # (180, 0, 0) again, not (180, 0, 100)
    settle(arm, clock)
    assert measured_xyz(fw) == pytest.approx([180, 0, 0], abs=0.3)


def test_a_refused_g0_target_still_becomes_the_parsers_position(fw):
    assert run(fw, "#1 G0 X500 Y0 Z100 F200")[0].line() == "$1 E22"
    assert run(fw, "#2 G0 Z120")[0].line() == "$2 E22"  # X500 came from the refused target


def test_moves_after_m2019_reply_e27_until_m17(fw, arm, clock):
    run(fw, "#1 M2019")
    assert not any(arm.motors_on)
    assert run(fw, "#2 G0 X200 Y0 Z100 F200")[0].line() == "$2 E27"
    assert run(fw, "#3 G2201 S200 R90 H100 F50")[0].line() == "$3 E27"
    assert not arm.is_moving()
    run(fw, "#4 M17")
    assert run(fw, "#5 G0 X200 Y0 Z100 F200")[0].line() == "$5 ok"
    assert arm.is_moving()


def test_a_target_3_2_0_refuses_for_its_minimum_radius_is_reached(fw, arm, clock):
    assert int(firmware.reach(120.0, 0.0, -20.0)) == Reach.MIN_RADIUS
    assert run(fw, "#1 G0 X120 Y0 Z-20 F200")[0].line() == "$1 ok"
    settle(arm, clock)
    assert measured_xyz(fw) == pytest.approx([120, 0, -20], abs=0.3)


def test_targets_behind_the_base_reply_e22_and_do_not_move(fw, arm):
    before = arm.physical_angles()
    assert run(fw, "#1 G0 X-1 Y200 Z100 F200")[0].line() == "$1 E22"
    assert not arm.is_moving() and np.array_equal(arm.physical_angles(), before)


def test_g0_moves_in_joint_space_not_straight(fw, arm, clock):
    run(fw, "#1 G0 X150 Y-150 Z80 F200")
    settle(arm, clock)
    run(fw, "#2 G0 X150 Y150 Z80")
    clock.t += (arm.motion_end() - arm.now()) / 2
    middle = np.array(v4.fk(*arm.physical_angles()))
    assert middle[0] > 200  # the base turns with the arms held: the tool sweeps an arc, not x = 150


def test_the_reported_position_is_0_8_mm_above_3_2_0s_for_the_same_encoders(fw, arm):
    expected = np.array(firmware.fk(*arm.encoder_angles())).ravel() + [0, 0, 0.8]
    assert measured_xyz(fw) == pytest.approx(expected, abs=1e-4)


def test_without_power_moves_are_answered_and_nothing_turns(fw, arm, clock):
    arm.power = False
    before = arm.physical_angles()
    assert run(fw, "#1 G0 X200 Y50 Z100 F200")[0].line() == "$1 ok"  # mc_line checks no power
    clock.t += 10
    assert np.array_equal(arm.physical_angles(), before)
    run(fw, "#2 M17")
    assert measured_xyz(fw) == pytest.approx(np.array(v4.fk(*before)).ravel(), abs=0.2)


# ---- linear moves ----
def test_a_long_g1_type_move_holds_the_loop_until_its_last_block_is_queued(fw, arm, clock):
    run(fw, "#1 G0 X200 Y0 Z50 F200")
    run(fw, "#2 M2120 V0.01")
    settle(arm, clock)
    fw.poll_reports()
    reply, outcome = run(fw, "#2 G2204 X0 Y0 Z60 F20")  # 60 * 30 / 20 = 90 segments, 17 fit
    assert reply.line() == "$2 ok"
    assert outcome.blocks and outcome.when_idle
    assert arm.now() < outcome.send_at < arm.motion_end()
    clock.t += 0.5
    assert fw.poll_reports() == []  # report_parse_result does not run while mc_line waits
    clock.t += outcome.send_at - arm.now() + 0.02
    assert [line for line in fw.poll_reports() if line.startswith("@3")]
    settle(arm, clock)
    assert measured_xyz(fw) == pytest.approx([200, 0, 110], abs=0.3)


def test_a_short_linear_move_does_not_hold_the_loop(fw, arm, clock):
    run(fw, "#1 G0 X200 Y0 Z50 F200")
    settle(arm, clock)
    assert not run(fw, "#2 G2204 X0 Y0 Z2 F100")[1].blocks  # 10 segments fit the planner


def test_linear_moves_go_straight_and_are_capped_at_f100(fw, arm, clock):
    run(fw, "#1 G0 X150 Y-150 Z80 F200")
    settle(arm, clock)
    now = arm.now()
    run(fw, "#2 G2204 X0 Y300 Z0 F100")
    at_100 = arm.motion_end() - now
    clock.t += at_100 / 2
    middle = np.array(v4.fk(*arm.physical_angles())).ravel()
    assert middle[0] == pytest.approx(150, abs=1.0)  # on the line x = 150
    fast = Firmware4(SimulatedArm(clock=clock))
    run(fast, "#1 G0 X150 Y-150 Z80 F200")
    settle(fast.arm, clock)
    now = fast.arm.now()
    run(fast, "#2 G2204 X0 Y300 Z0 F1000")
    assert fast.arm.motion_end() - now == pytest.approx(at_100, rel=1e-6)


def test_polar_moves(fw, arm, clock):
    run(fw, "#1 G2201 S200 R60 H80 F100")
    settle(arm, clock)
    polar = run(fw, "#2 P2221")[0].values()
    assert [polar[k] for k in "SRH"] == pytest.approx([200, 60, 80], abs=0.3)
    run(fw, "#3 G2205 S10 R-20 H-5 F100")
    settle(arm, clock)
    polar = run(fw, "#4 P2221")[0].values()
    assert [polar[k] for k in "SRH"] == pytest.approx([210, 40, 75], abs=0.3)


# ---- pauses ----
def test_g2004_is_answered_at_once_and_holds_the_next_command_for_its_time(fw, arm, clock):
    reply, dwell = run(fw, "#1 G2004 P500")
    assert reply.line() == "$1 ok" and dwell.when_idle and not fw.busy()
    start = arm.physical_angles()
    run(fw, "#2 G2202 N0 V60 F100")
    assert fw.busy()  # its reply waits for the delay, then for the move
    clock.t += 0.49
    assert np.array_equal(arm.physical_angles(), start)
    clock.t += 0.05
    assert not np.array_equal(arm.physical_angles(), start)


def test_g2004_p0_stops_the_sync_queue_for_good(fw, arm, clock):
    run(fw, "#1 G0 X200 Y50 Z100 F200")
    run(fw, "#2 G2004 P0")  # the delay's tick never ends a 0 ms delay
    assert fw.receive_line("#3 M2231 V1").reply is None  # queued, never run, never answered
    clock.t += 100
    assert not fw.state.pump
    assert not fw.busy()  # the replies before it still go out once the arm is idle
    assert run(fw, "#4 P2234")[0].line() == "$4 ok V1"  # P commands still work
    for i in range(19):
        fw.receive_line(f"#{5 + i} M2122 V0")
    assert fw.receive_line("#24 M2122 V0").reply == "E23 buffer full\r"


def test_m2210_holds_every_sync_reply_while_it_beeps(fw, clock):
    run(fw, "#1 M2210 F1000 T200")
    assert fw.busy()
    clock.t += 0.21
    assert not fw.busy()


def test_a_stepper_effector_mode_holds_the_loop_until_its_homing_times_out(fw, arm):
    outcome = fw.receive_line("#1 M2400 S5")
    assert outcome.blocks and outcome.send_at == pytest.approx(arm.now() + 5.12)
    assert outcome.reply == "effect check timeout!\r\n$1 ok"
    assert fw.poll_reports() == []  # the loop only watches the effector's limit switch meanwhile


def test_s1000_holds_and_resumes_as_an_async_command(fw, arm, clock):
    run(fw, "#1 G0 X200 Y50 Z100 F200")
    clock.t += 0.05
    reply, outcome = run(fw, "#2 S1000 V0")
    assert reply.line() == "$2 ok" and not outcome.when_idle
    held = arm.physical_angles()
    clock.t += 1
    assert np.array_equal(arm.physical_angles(), held)
    run(fw, "#3 S1000 V1")
    settle(arm, clock)
    assert measured_xyz(fw) == pytest.approx([200, 50, 100], abs=0.3)


# ---- motors ----
def test_m2203_reports_the_wrong_joint_for_n0_to_n2(fw):
    run(fw, "#1 M2202 N0")  # the base off (bit 0x04)
    states = {n: run(fw, f"#2 M2203 N{n}")[0].text_value() for n in range(4)}
    assert states == {0: "1", 1: "1", 2: "0", 3: "1"}  # N2 answers for the base, N0 for the left arm


def test_m2201_enables_all_three_drivers_but_sets_one_bit(fw, arm):
    run(fw, "#1 M2019")
    run(fw, "#2 M2201 N1")
    assert arm.motors_on[:3] == [True, True, True]
    assert run(fw, "#3 G0 X200 Y0 Z100 F100")[0].line() == "$3 E27"  # only the left bit is set
    for n in (0, 2):
        run(fw, f"#4 M2201 N{n}")
    assert run(fw, "#5 G0 X200 Y0 Z100 F100")[0].line() == "$5 ok"


def test_m17_reads_the_encoders_without_a_delay(fw, arm, clock):
    run(fw, "#1 M2019")
    arm.move_by_hand(60, 50, 30)
    reply, outcome = run(fw, "#2 M17")
    assert reply.line() == "$2 ok" and outcome.send_at is None
    assert measured_xyz(fw) == pytest.approx(np.array(v4.fk(60, 50, 30)).ravel(), abs=0.2)
    run(fw, "#3 G2204 X0 Y0 Z10 F100")  # relative to the pose read back
    settle(arm, clock)
    assert measured_xyz(fw)[2] == pytest.approx(float(v4.fk(60, 50, 30)[2]) + 10, abs=0.3)


# ---- modes and offsets ----
def test_m2400_reads_a_single_character_so_s10_is_laser_mode(fw):
    run(fw, "#1 M2400 S10")
    assert run(fw, "#2 P2400")[0].text_value() == "1"
    assert run(fw, "#3 M2400 S")[0].line() == "$3 E21"


def test_pen_mode_is_43_mm_high(fw):
    normal = measured_xyz(fw)
    run(fw, "#1 M2400 S3")
    pen = measured_xyz(fw)
    assert pen - normal == pytest.approx([69.5 - 56.65, 0, 74.55 - 43.0], abs=0.02)


def test_m2410_makes_the_current_point_z_0(fw):
    run(fw, "#1 M2410 S60")  # S is ignored
    assert measured_xyz(fw)[2] == pytest.approx(0.0, abs=1e-3)


def test_m2401_takes_the_current_pose_as_the_reference_without_a_key(fw, arm, clock):
    run(fw, "#1 G0 X200 Y60 Z120 F200")
    settle(arm, clock)
    assert run(fw, "#2 M2401")[0].line() == "$2 ok"
    angles = run(fw, "#3 P2200")[0].values()
    assert [angles[k] for k in "BLR"] == pytest.approx(REFERENCE_POINT_B, abs=1e-3)  # not where it stands
    counts = run(fw, "#4 P2242")[0].values()
    assert all(0 <= counts[k] < 4096 for k in "BLR")


def test_m2211_and_m2212_reach_the_external_eeprom_only_and_read_back_what_was_written(fw):
    assert run(fw, "#1 M2211 N0 A10 T1")[0].line() == "$1 E21"  # N1 only
    assert run(fw, "#2 M2212 N1 A400 T2 V1234")[0].line() == "$2 ok"
    assert run(fw, "#3 M2211 N1 A400 T2")[0].line() == "$3 ok V1234"
    assert run(fw, "#4 M2211 N1 A65530 T1")[0].line() == "$4 E21"  # past 65524
    outcome = run(fw, "#5 M2212 N1 A10 T1 V-1")[1]  # V takes digits and points only
    assert outcome.reply == "sscanf 1\r\n$5 E21"


# ---- reports ----
def test_position_reports_have_4_decimals_measured_xyz_and_the_commanded_servo_angle(fw, arm, clock):
    run(fw, "#1 M2120 V0.1")  # a report every 100 + 1 ticks of the 1 ms timer
    clock.t += 0.1
    assert not [line for line in fw.poll_reports() if line.startswith("@3")]
    clock.t += 0.002
    line = fw.poll_reports()[0]
    match = re.fullmatch(r"@3 X(\S+) Y(\S+) Z(\S+) R(\S+)", line)
    assert match and all(FOUR_DECIMALS.match(v) for v in match.groups())
    assert [float(v) for v in match.groups()[:3]] == pytest.approx(measured_xyz(fw), abs=1e-4)
    assert match.group(4) == "89.1000"  # 1.51 ms of servo duty, not 90, and not read back
    arm.wrist_pot_deg = 47.6
    run(fw, "#2 G2202 N3 V45 F1")
    clock.t += 0.2
    assert fw.poll_reports()[-1].endswith(" R45.0000")
    run(fw, "#3 M2120 V0")
    clock.t += 1
    assert not [line for line in fw.poll_reports() if line.startswith("@3")]


def test_motion_end_report_after_m2122_v1(fw, arm, clock):
    run(fw, "#1 G0 X200 Y50 Z100 F200")
    settle(arm, clock)
    assert "@9 V0" not in fw.poll_reports()  # off by default
    run(fw, "#2 M2122 V1")
    run(fw, "#3 G0 X200 Y0 Z100")
    clock.t += 0.05
    assert "@9 V0" not in fw.poll_reports()
    settle(arm, clock)
    assert fw.poll_reports().count("@9 V0") == 1
    assert "@9 V0" not in fw.poll_reports()


def test_the_tip_switch_is_reported_on_change(fw, arm):
    arm.tip_switch = True
    assert "@6 N0 V1" in fw.poll_reports()
    assert run(fw, "#1 P2233")[0].text_value() == "1"
    arm.tip_switch = False
    assert "@6 N0 V0" in fw.poll_reports()


# ---- realtime bytes ----
def test_the_reset_byte_stops_the_motion_at_once_and_answers_ok(fw, arm, clock):
    run(fw, "#1 G0 X200 Y-100 Z100 F200")
    settle(arm, clock)
    run(fw, "#2 G0 X200 Y100 Z100")
    clock.t += (arm.motion_end() - arm.now()) / 2
    assert fw.realtime(0x18) == ["ok"]
    stopped = arm.physical_angles()
    assert not arm.is_moving()
    clock.t += 5
    assert np.array_equal(arm.physical_angles(), stopped)
    assert measured_xyz(fw)[1] == pytest.approx(0.0, abs=40.0)  # halfway, the encoders read again
    assert run(fw, "#3 G0 X200 Y100 Z100")[0].line() == "$3 ok"  # F is 0 again: nothing moves
    assert not arm.is_moving()


def test_feed_hold_freezes_the_motion_and_resume_finishes_it(fw, arm, clock):
    run(fw, "#1 G0 X200 Y-100 Z100 F200")
    settle(arm, clock)
    run(fw, "#2 G0 X200 Y100 Z100")
    clock.t += (arm.motion_end() - arm.now()) / 2
    assert fw.realtime(ord("!")) == ["ok @9 V0"]
    held = arm.physical_angles()
    assert fw.realtime(ord("?"))[0].startswith("<Hold,")
    clock.t += 5
    assert np.array_equal(arm.physical_angles(), held) and fw.busy()  # replies wait for the resume
    assert fw.realtime(ord("~")) == ["ok"]
    assert arm.is_moving()
    settle(arm, clock)
    assert not fw.busy()
    assert measured_xyz(fw) == pytest.approx([200, 100, 100], abs=0.3)


def test_a_move_sent_during_a_hold_waits_for_the_resume(fw, arm, clock):
    fw.realtime(ord("!"))
    before = arm.physical_angles()
    run(fw, "#1 G0 X200 Y50 Z100 F200")
    clock.t += 5
    assert np.array_equal(arm.physical_angles(), before)
    fw.realtime(ord("~"))
    settle(arm, clock)
    assert measured_xyz(fw) == pytest.approx([200, 50, 100], abs=0.3)


def test_the_status_byte_answers_a_grbl_status_line_in_planner_units(fw, arm, clock):
    assert fw.realtime(ord("?")) == ["<Idle,MPos:0.000,0.000,0.000,WPos:0.000,0.000,0.000>\r"]
    start = float(run(fw, "#1 P2206 N0")[0].values()["V"])
    run(fw, f"#2 G2202 N0 V{start - 40:.4f} F200")
    assert fw.realtime(ord("?"))[0].startswith("<Run,")
    settle(arm, clock)
    status = fw.realtime(ord("?"))[0]
    match = re.fullmatch(r"<Idle,MPos:(\S+),(\S+),(\S+),WPos:(\S+),(\S+),(\S+)>\r", status)
    assert match, status
    assert [float(v) for v in match.groups()] == pytest.approx([0, 0, -0.5] * 2, abs=0.001)  # Z: the base


def test_a_literal_at_sign_holds_the_arm_like_a_safety_door(fw, arm, clock):
    assert fw.realtime(ord("@")) == ["[Check Door]\r"]
    run(fw, "#1 G0 X200 Y50 Z100 F200")
    clock.t += 5
    assert not arm.is_moving() and fw.busy()
    fw.realtime(ord("~"))
    assert arm.is_moving()


def test_ordinary_bytes_are_not_realtime(fw):
    assert all(fw.realtime(ord(c)) is None for c in "G0X1#$\n")


def test_a_command_object_runs_as_its_line(fw):
    assert fw.execute(parse_command("#4 P2201")).reply == "$4 ok SwiftPro"
