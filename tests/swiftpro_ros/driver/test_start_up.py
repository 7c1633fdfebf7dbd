"""The driver against a board that resets when its port opens, boots without power, is stopped
mid-move and has buttons: it starts every time, restores its settings and never moves wrongly."""
import contextlib
import threading
import time

import numpy as np
import pytest

from helpers.clock import FakeClock
from helpers.waiting import wait_for
from swiftpro_ros.driver.core import SwiftproDriver
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.protocol.pending import CommandError
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import Button, SimulatedArm
from swiftpro_ros.sim.firmware_v3 import ACCELERATION_DEG_S2, PLANNER_LOOKAHEAD_S, Firmware3
from swiftpro_ros.sim.port import SimulatedPort

TARGET = (220.0, 40.0, 110.0)


@contextlib.contextmanager
def running(arm: SimulatedArm, tmp_path):
    """The arm on its port and a driver connecting to it; both stopped afterwards, failed or not."""
    with SimulatedPort(arm, tmp_path / "tty") as port:
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=50.0)
        link.open(wait_s=3.0)
        try:
            yield port, link, driver
        finally:
            link.close()


def test_the_driver_waits_for_a_freshly_reset_board_and_restores_its_settings(tmp_path):
    arm = SimulatedArm(time_scale=1.0)  # real boot time: 0.5 s of bootloader, 1.2 s of swift_init
    with running(arm, tmp_path) as (port, link, driver):
        driver.wait_ready(10.0)
        assert port.stats.resets == 1 and port.stats.bytes_lost_at_boot > 0  # its first query was lost
        assert driver.firmware_version == "3.2.0"
        state = port.firmware.state
        assert state.report_interval_s == 0.02 and state.buttons_reported and state.mode == Mode.NORMAL
        wait_for(lambda: driver.state.valid, 3.0, "position reports")


def test_a_board_that_restarts_on_its_own_gets_its_settings_back(tmp_path):
    arm = SimulatedArm(time_scale=5.0)
    with running(arm, tmp_path) as (port, link, driver):
        driver.wait_ready(10.0)
        port.reset_board()  # a brown-out: the board boots again with the port still open
        wait_for(lambda: link.stats.board_resets == 1, 5.0, "the start banner")
        wait_for(lambda: port.firmware.state.report_interval_s == 0.02 and driver.ready, 10.0, "the settings again")


def test_without_power_moves_are_refused_and_after_it_returns_they_land_where_sent(tmp_path):
    arm = SimulatedArm(time_scale=10.0)
    arm.power = False  # the board boots on USB power alone: it never reads its encoders
    with running(arm, tmp_path) as (port, link, driver):
        driver.wait_ready(10.0)
        assert not driver.state.power
        with pytest.raises(CommandError, match="no 12 V"):
            driver.move_to(*TARGET, wait=True)
        arm.power = True  # plugged in: @5 V1 within a second
        wait_for(lambda: driver.state.power, 5.0, "the power report")
        driver.move_to(*TARGET, wait=True)
        assert arm.true_tool_point() == pytest.approx(TARGET, abs=0.3)


def test_after_a_quick_stop_the_next_move_lands_where_sent(tmp_path):
    arm = SimulatedArm(time_scale=2.0)
    with running(arm, tmp_path) as (port, link, driver):
        driver.wait_ready(10.0)
        driver.move_to(200.0, -60.0, 120.0, wait=True)
        driver.move_to(200.0, 60.0, 120.0, speed_mm_min=1200.0)  # 6 s
        wait_for(arm.is_moving, 3.0, "the motion")
        driver.stop().wait(5)
        driver.move_to(*TARGET, wait=True)  # within the firmware's half second of thrown-away moves
        assert arm.true_tool_point() == pytest.approx(TARGET, abs=0.3)


def test_base_buttons_are_reported_to_the_driver_and_do_not_detach_the_arm(tmp_path):
    arm = SimulatedArm(time_scale=5.0)
    with running(arm, tmp_path) as (port, link, driver):
        events: list[tuple[int, int]] = []
        done = threading.Event()
        driver.on_button(lambda button, action: (events.append((button, action)), done.set()))
        driver.wait_ready(10.0)
        arm.press(Button.MENU)
        assert done.wait(3.0)
        arm.press(Button.PLAY, long=True)
        wait_for(lambda: len(events) == 2, 3.0, "the second button event")
        assert events == [(0, 1), (1, 2)]
        assert all(arm.motors_on)  # the firmware's learning mode was not started


def test_the_speed_asked_for_is_the_tool_speed_on_the_arm():
    clock = FakeClock()
    arm = SimulatedArm(clock=clock)
    fw = Firmware3(arm)
    start_xyz, target = np.array([150.0, -100.0, 80.0]), np.array([250.0, 50.0, 140.0])
    speed = 1200.0  # mm/min: 20 mm/s
    fw.execute(firmware_move(start_xyz, 6000.0))
    arm.settle()
    clock.t += 30
    feed = firmware.joint_feed(start_xyz, target, speed)
    end = fw.execute(firmware_move(target, feed)).send_at
    distance = float(np.linalg.norm(target - start_xyz))
    nominal = distance / (speed / 60.0)  # 9.1 s at a constant speed
    took = end - arm.now() + PLANNER_LOOKAHEAD_S
    ramp = feed / 60.0 / ACCELERATION_DEG_S2[Mode.NORMAL]  # what the planner's ramps add
    assert nominal * 0.98 < took < nominal * 1.02 + ramp


def firmware_move(target, feed: float):
    from swiftpro_ros.protocol.messages import parse_command

    return parse_command(f"#1 G0 X{target[0]:.3f} Y{target[1]:.3f} Z{target[2]:.3f} F{feed:.1f}")


def test_a_restart_during_the_settings_restore_restores_them_again():
    from helpers.scripted_port import ScriptedPort

    port = ScriptedPort()
    link = SerialLink(port.path, probe_after_s=60.0)
    driver = SwiftproDriver(link, ArmModel(Mode.PEN), report_rate_hz=50.0)
    answers = {"P2203": "ok V3.2.0", "P2234": "ok V1", "P2231": "ok V0", "P2232": "ok V0", "M2203": "ok V1"}
    seen: list[str] = []
    try:
        link.open(wait_s=3.0)
        while seen.count("M2203") < 1 or "start" not in seen:  # M2203 N0 is the restore's last query
            line = port.read_line(5.0)
            number, code = line.split()[0][1:], line.split()[1]
            seen.append(code)
            if code == "M2400" and "start" not in seen:
                seen.append("start")
                port.write("start\r\n")  # the board restarts under the restore: this M2400 is gone
                continue
            port.write(f"${number} {answers.get(code, 'ok')}\r\n")
        driver.wait_ready(5.0)
        seen.remove("start")
        assert seen.count("M2400") == 2 and seen.count("P2203") == 2
        assert seen[-1] == "M2203" and link.stats.board_resets == 1
    finally:
        link.close()
        port.close()


def test_a_move_in_flight_when_the_board_restarts_fails_and_is_not_sent_to_the_fresh_board(tmp_path):
    arm = SimulatedArm(time_scale=2.0)
    with running(arm, tmp_path) as (port, link, driver):
        driver.wait_ready(10.0)
        move = driver.move_to(200.0, 60.0, 120.0, speed_mm_min=600.0)
        wait_for(arm.is_moving, 3.0, "the motion")
        port.reset_board()
        with pytest.raises(CommandError, match="restarted"):
            move.wait(10)
        driver.wait_ready(10.0)
        assert port.commands_run > 0 and not arm.is_moving()  # the move did not run again after the boot
        driver.move_to(*TARGET, wait=True)
        assert driver.reached_point() == pytest.approx(TARGET, abs=0.3)


def test_on_3_2_0_a_quick_stop_acts_within_about_half_a_second_of_a_long_move(tmp_path):
    arm = SimulatedArm(time_scale=1.0)
    with running(arm, tmp_path) as (port, link, driver):
        driver.wait_ready(10.0)
        driver.move_to(200.0, -120.0, 120.0, wait=True, speed_mm_min=20000.0)
        move = driver.move_to(200.0, 120.0, 120.0, speed_mm_min=1800.0)  # 240 mm: 8 s at 30 mm/s
        time.sleep(1.0)
        driver.stop().wait(5)
        wait_for(lambda: not arm.is_moving(), 5.0, "the stop")
        with pytest.raises(CommandError):
            move.wait(5)  # the rest of the move was called off
        y = driver.reached_point()[1]
        assert -120.0 < y < 20.0, y  # it stopped early on (a single G0 would only stop at y = 120)


def test_a_garbled_power_report_changes_nothing_and_a_lost_one_is_asked_for(tmp_path):
    arm = SimulatedArm(time_scale=5.0)
    with running(arm, tmp_path) as (port, link, driver):
        driver.wait_ready(10.0)
        link.handle_line("@5 V%")  # one character lost on the cable
        assert driver.state.power
        link.handle_line("@5 V0")  # the power went away ... and its return's @5 V1 was lost
        driver.move_to(*TARGET, wait=True)  # the arm is asked before the move is refused
        assert driver.state.power
        assert driver.reached_point() == pytest.approx(TARGET, abs=0.3)
