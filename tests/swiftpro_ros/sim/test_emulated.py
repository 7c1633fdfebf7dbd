"""The maker's firmware itself (3.2.0 built from its tag, the released 4.10.0) on the emulated board,
moving the simulated body: it boots, reads the body's joints through its angle sensors, moves the
body by its own steps, and the driver drives it. Skipped, with one line, where simavr or the images
are missing (``sim/board.py``)."""
from __future__ import annotations

import re
import time
from contextlib import contextmanager

import numpy as np
import pytest

from helpers.firmware_wire import START_TEXT, Wire, served
from helpers.sdk_client import SdkClient
from helpers.waiting import wait_for
from swiftpro_ros.driver.core import SwiftproDriver
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.kinematics import firmware as firmware_v3
from swiftpro_ros.kinematics import firmware_v4
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim import board
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.emulated import EmulatedPort

MISSING = board.missing()
pytestmark = pytest.mark.skipif(bool(MISSING), reason=MISSING)
FIRMWARES = ["3.2.0", "4.10.0"]
ANGLES = re.compile(r"B(-?[\d.]+) L(-?[\d.]+) R(-?[\d.]+)")


def emulated(tmp_path, firmware: str, arm: SimulatedArm | None = None):
    return served("emulated", firmware, tmp_path, arm)


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_each_image_boots_with_its_own_start_text_when_the_port_is_opened(tmp_path, firmware):
    with emulated(tmp_path, firmware) as (_, port, wire):
        for text in START_TEXT[firmware]:
            assert text in wire.text
        assert port.resets == 1  # the client's open: DTR
        assert min(port.board.sensor_transactions(s) for s in range(3)) > 0  # it read every sensor at boot


def test_4_x_idle_timer1_reads_as_the_firmware_left_it_while_the_board_holds_its_clock(tmp_path):
    # st_go_idle leaves Timer1 counting at full clock (CTC, OCR1A 1) with its interrupt off; the
    # board holds that clock in the emulator (it cost an event every two cycles), which the
    # firmware must not see: TCCR1B reads what it wrote, and the first move still steps at once.
    arm = SimulatedArm()
    with emulated(tmp_path, "4.10.0", arm) as (_, port, wire):
        assert port.board.data(0x6F) & 0x02 == 0  # TIMSK1: OCIE1A off
        assert port.board.data(0x81) == 0x09  # TCCR1B: WGM12 (CTC), CS10 (no prescaling)
        before = arm.physical_angles()
        assert wire.ask(1, "G0 X150 Y-150 Z150 F3000").startswith("ok")
        assert np.max(np.abs(arm.physical_angles() - before)) > 10.0


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_the_firmware_reads_the_bodys_joints_through_its_angle_sensors(tmp_path, firmware):
    arm = SimulatedArm()
    with emulated(tmp_path, firmware, arm) as (_, _, wire):
        reported = np.array([float(v) for v in ANGLES.search(wire.ask(1, "P2200")).groups()])
        # 12-bit sensors (0.088 deg a count) against the body's true joints
        assert reported == pytest.approx(arm.joint_angles(), abs=0.09)


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_a_g0_moves_the_body_by_the_firmwares_own_steps_to_where_it_aimed(tmp_path, firmware):
    arm = SimulatedArm()
    with emulated(tmp_path, firmware, arm) as (_, port, wire):
        before = arm.physical_angles()
        assert wire.ask(1, "G0 X150 Y-150 Z150 F3000").startswith("ok")
        wire.ask(2, "G2203" if firmware == "3.2.0" else "P2200")  # 3.2.0: until the motion ends; 4.x answered so
        deadline = time.monotonic() + 10.0
        while any(port.board.enabled()) and time.monotonic() < deadline:
            moved = arm.physical_angles()
            time.sleep(0.2)
            if np.array_equal(moved, arm.physical_angles()):
                break
        # The body moved by the steps it was given, and the firmware, reading its sensors (P2200;
        # 3.2.0's P2220 is its commanded position), finds the joints its own IK aimed at: steps
        # per degree, directions and sensor references all agree.
        assert np.abs(arm.physical_angles() - before).max() > 10.0
        read = np.array([float(v) for v in ANGLES.search(wire.ask(3, "P2200")).groups()])
        kinematics = firmware_v4 if firmware == "4.10.0" else firmware_v3
        assert read == pytest.approx(np.ravel(kinematics.ik(150.0, -150.0, 150.0, Mode.NORMAL)), abs=0.1)


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_a_detached_arm_moved_by_hand_is_read_where_the_hand_put_it(tmp_path, firmware):
    arm = SimulatedArm()
    with emulated(tmp_path, firmware, arm) as (_, port, wire):
        wire.ask(1, "M2019")
        deadline = time.monotonic() + 5.0
        while any(arm.motors_on[:3]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(port.board.enabled())
        arm.move_by_hand(120.0, 70.0, 50.0)
        time.sleep(0.1)  # the sensors read the body from the next slice on
        reported = np.array([float(v) for v in ANGLES.search(wire.ask(2, "P2200")).groups()])
        assert reported == pytest.approx([120.0, 70.0, 50.0], abs=0.09)


def test_a_second_open_of_the_port_resets_the_board_and_it_boots_again(tmp_path):
    with emulated(tmp_path, "4.10.0") as (_, port, wire):
        wire.close()
        time.sleep(0.3)  # the hang-up is seen
        again = Wire(str(port.link_path))
        try:
            again.until(re.escape("soft ver : V4.10.0"), 30.0)
            assert port.resets == 2
        finally:
            again.close()


def test_4_10_answers_a_g0_before_its_motion_ends_while_position_reports_run(tmp_path):
    # Found here, not in the firmware's source alone: with @3 reports on, the main loop's sensor
    # reads and prints starve Grbl's segment buffer at the start of a motion; the stepper goes idle
    # for a moment, and the held G0 reply leaves then (uarm_protocol.c report_parse_result: when
    # sys.state is IDLE), while the arm goes on moving. Without reports the ok waits for the end.
    arm = SimulatedArm()
    with emulated(tmp_path, "4.10.0", arm) as (_, port, wire):
        assert wire.ask(1, "G0 X200 Y0 Z100 F75").startswith("ok")  # without reports: at the end
        start = arm.physical_angles()
        assert wire.ask(2, "G0 X200 Y60 Z90 F75").startswith("ok")
        at_ok = arm.physical_angles()
        time.sleep(0.5)
        assert np.abs(at_ok - start).max() > 1.0 and np.array_equal(arm.physical_angles(), at_ok)  # ended at its ok
        wire.ask(3, "M2120 V0.05")
        start = arm.physical_angles()
        assert wire.ask(4, "G0 X200 Y-60 Z110 F75").startswith("ok")
        at_ok = arm.physical_angles()
        time.sleep(1.0)
        assert np.abs(arm.physical_angles() - at_ok).max() > 1.0  # the arm still moved after its ok
        assert np.abs(at_ok - start).max() < np.abs(arm.physical_angles() - start).max() / 2


def _comes_to_rest(arm: SimulatedArm, timeout_s: float) -> float:
    """When the body's joints, moved by the board's steps, last changed: once 0.1 s pass without."""
    deadline = time.monotonic() + timeout_s
    last, changed_at = arm.physical_angles(), time.monotonic()
    while time.monotonic() - changed_at < 0.1:
        assert time.monotonic() < deadline, "the body never came to rest"
        time.sleep(0.005)
        now = arm.physical_angles()
        if not np.array_equal(now, last):
            last, changed_at = now, time.monotonic()
    return changed_at


@contextmanager
def driven(tmp_path, firmware: str, arm: SimulatedArm):
    """The driver connected to the emulated board running ``firmware``, ``@3`` reports at 20 Hz."""
    with EmulatedPort(arm, tmp_path / f"tty-driven-{firmware}", firmware=firmware) as port:
        port.say = lambda line: None
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=20.0)
        try:
            link.open(wait_s=5.0)
            driver.wait_ready(60.0)
            yield driver, link, port
        finally:
            link.close()


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_the_driver_connects_to_the_firmware_itself_and_its_move_lands_where_sent(tmp_path, firmware):
    arm = SimulatedArm()
    with driven(tmp_path, firmware, arm) as (driver, _, _):
        assert driver.firmware_version == firmware
        target = np.array([200.0, 60.0, 90.0])
        driver.move_to(*target, wait=True)
        # Ended (4.10.0 answers the G0 early while reports run: the driver waits for rest) where
        # the firmware's own kinematics put the joints...
        kinematics = driver.model.kinematics
        assert arm.joint_angles() == pytest.approx(np.ravel(kinematics.ik(*target, Mode.NORMAL)), abs=0.1)
        # ... and the tool within what that model's constants leave against the nominal body
        # (4.10.0's lengths and heights are not 3.2.0's: 0.8 mm here; 3.2.0: 0.1 mm).
        assert arm.true_tool_point() == pytest.approx(target, abs=1.0)


@pytest.mark.parametrize("speed", [1000.0, 3000.0, 15000.0])
def test_the_drivers_moves_on_3_2_0_end_in_their_time_where_sent_and_lose_no_line(tmp_path, speed):
    # Found here: F/60 had the driver expect a quarter of a G0's real time on 3.2.0 (its segments
    # reach less), so a move at 3000 mm/min was stopped at its deadline; and with @3 reports on, a
    # line could overflow the 64-byte ring. Each move now ends by itself, where it was sent.
    arm = SimulatedArm()
    with driven(tmp_path, "3.2.0", arm) as (driver, link, _):
        resent_at_start = link.stats.resent  # the boot's first P2203 goes to the bootloader
        for target in [(200.0, 60.0, 90.0), (220.0, -60.0, 120.0), (180.0, 0.0, 60.0), (250.0, 80.0, 100.0)]:
            driver.move_to(*target, speed_mm_min=speed, wait=True)
            assert arm.true_tool_point() == pytest.approx(target, abs=0.3)
        assert link.stats.timeouts == 0 and link.stats.resent == resent_at_start and link.stats.failed == 0


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_a_quick_stop_ends_a_long_move_at_once_and_the_next_lands_where_sent(tmp_path, firmware):
    arm = SimulatedArm()
    with driven(tmp_path, firmware, arm) as (driver, _, _):
        driver.move_to(150.0, -150.0, 100.0, wait=True)
        driver.move_to(150.0, 150.0, 100.0, speed_mm_min=1000.0, wait=False)
        time.sleep(2.0)
        driver.stop().wait(10.0)
        stopped_at = time.monotonic()
        # 3.2.0 reads M2000 once the running piece's last segment is queued (pieces of at most
        # 0.5 s / (max_in_flight + 1)), then empties its planner; 4.x takes the reset byte at once
        assert _comes_to_rest(arm, 5.0) - stopped_at < 1.0
        assert -149.0 < arm.true_tool_point()[1] < 140.0  # stopped on the way from y -150 to 150, not at its end
        driver.move_to(200.0, 0.0, 100.0, wait=True)
        kinematics = firmware_v4 if firmware == "4.10.0" else firmware_v3
        assert arm.joint_angles() == pytest.approx(np.ravel(kinematics.ik(200.0, 0.0, 100.0, Mode.NORMAL)), abs=0.1)


def test_the_drivers_moves_on_4_10_end_near_their_time_with_the_reports_it_allows(tmp_path):
    # Found here: 4.10.0 reads its three sensors for each @3 in its main loop and then feeds the
    # steppers too late; at 20 Hz a move took 2.5x its time. The driver asks for at most 5 Hz.
    arm = SimulatedArm()
    with driven(tmp_path, "4.10.0", arm) as (driver, link, port):
        assert driver.reports_hz() == 5.0
        start = np.array([200.0, 60.0, 90.0])
        driver.move_to(*start, wait=True)
        target = np.array([220.0, -60.0, 120.0])
        began = port.board.seconds  # board time: the emulator may lag the wall clock on a loaded machine
        driver.move_to(*target, speed_mm_min=3000.0, wait=True)
        took = port.board.seconds - began
        asked = np.linalg.norm(target - start) / 50.0
        assert took < 2.0 * asked  # 20 Hz had made it 2.5x (the firmware's own ramps add some)
        assert link.stats.timeouts == 0 and link.stats.failed == 0


def test_an_sdk_session_runs_against_3_2_0_itself(tmp_path):
    """What the maker's SDK sends (``helpers/sdk_client.py``: its ids, 2 in flight), answered by
    the firmware itself as its users' scripts expect."""
    with EmulatedPort(SimulatedArm(), tmp_path / "tty-sdk3", firmware="3.2.0") as port:
        port.say = lambda line: None
        with SdkClient(str(port.link_path)) as sdk:
            assert sdk.send("P2201") == ["ok", "VSwiftPro"] and sdk.send("P2203") == ["ok", "V3.2.0"]
            assert sdk.send("G0 X200 Y20 Z120 F5000", timeout=20) == ["ok"]
            assert sdk.send("G2203", timeout=20) == ["ok"]
            x, y, z = (float(t[1:]) for t in sdk.send("P2220")[1:])
            assert (x, y, z) == pytest.approx((200, 20, 120), abs=0.01)  # 3.2.0: the commanded position
            # (P2231 reads the pump's current on A9, which the emulated board does not model: docs/board.md)
            assert sdk.send("M2231 V1") == ["ok"] and sdk.send("M2231 V0") == ["ok"]
            assert sdk.send("M2019") == ["ok"] and sdk.send("M17", timeout=5) == ["ok"]
            assert sdk.send("M2120 V0.05") == ["ok"]
            wait_for(lambda: len(sdk.reports) >= 4, 5.0, "four @3 position reports")
            assert sdk.reports[-1].startswith("@3 X")


def test_an_sdk_session_runs_against_4_10_itself(tmp_path):
    with EmulatedPort(SimulatedArm(), tmp_path / "tty-sdk4", firmware="4.10.0") as port:
        port.say = lambda line: None
        with SdkClient(str(port.link_path)) as sdk:
            assert sdk.send("P2201") == ["ok", "SwiftPro"] and sdk.send("P2203") == ["ok", "V4.10.0"]
            assert sdk.send("G0 X200 Y20 Z120 F30", timeout=20) == ["ok"]  # when the motion has ended
            x, y, z = (float(t[1:]) for t in sdk.send("P2220")[1:])
            assert (x, y, z) == pytest.approx((200, 20, 120), abs=0.3)  # 4.x: measured, 12-bit sensors
            assert sdk.send("G2203") == ["E20"] and sdk.send("M2200") == ["E20"]
            assert sdk.send("M2019") == ["ok"] and sdk.send("G0 X210 Y20 Z120 F30") == ["E27"]
            assert sdk.send("M17", timeout=5) == ["ok"]
            assert sdk.send("M2120 V0.05") == ["ok"]
            wait_for(lambda: len(sdk.reports) >= 4, 5.0, "four @3 position reports")
            assert sdk.reports[-1].startswith("@3 X")
