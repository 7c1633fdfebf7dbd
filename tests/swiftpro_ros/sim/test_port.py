"""The simulator over a real pseudo-terminal, driven by a client that speaks the maker's SDK bytes."""
import os
import random
import threading
import time

import numpy as np
import pytest
import serial

from helpers.sdk_client import SdkClient
from helpers.waiting import wait_for
from swiftpro_ros.errors import SimulatorError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import SimulatedArm, move_duration
from swiftpro_ros.sim.firmware_v3 import BOOT_LINES
from swiftpro_ros.sim.port import BYTE_TIME_S, Faults, PortStats, SimulatedPort, faulted
from swiftpro_ros.sim.truth import perturbed_geometry


@pytest.fixture
def link(tmp_path):
    with SimulatedPort(SimulatedArm(perturbed_geometry(7)), tmp_path / "ttySwiftPro") as served:
        yield served


def test_sdk_session_device_info_position_polar_angles_pump_gripper_attach(link):
    with SdkClient(str(link.link_path)) as sdk:
        assert sdk.send("P2201") == ["ok", "VSwiftPro"]
        assert sdk.send("P2203") == ["ok", "V3.2.0"]
        assert sdk.send("P2234") == ["ok", "V1"]
        assert sdk.send("G0 X200 Y20 Z120 F6000", timeout=10)[0] == "ok"
        assert sdk.send("G2203", timeout=10) == ["ok"]
        x, y, z = (float(t[1:]) for t in sdk.send("P2220")[1:])
        assert (x, y, z) == pytest.approx((200, 20, 120), abs=0.3)
        s, r, h = (float(t[1:]) for t in sdk.send("P2221")[1:])
        assert (s, r, h) == pytest.approx((np.hypot(200, 20), np.degrees(np.arctan2(200, -20)), 120), abs=0.3)
        b, l, rr = (float(t[1:]) for t in sdk.send("P2200")[1:])
        assert (b, l, rr) == pytest.approx(np.array(firmware.ik(200, 20, 120)).ravel(), abs=0.06)
        assert sdk.send("G2202 N3 V120 F1000") == ["ok"]
        assert sdk.send("P2206 N3") == ["ok", "V119.00"]  # its potentiometer through map(): truncated
        assert sdk.send("M2231 V1") == ["ok"] and sdk.send("P2231") == ["ok", "V1"]
        assert sdk.send("M2232 V1") == ["ok"] and sdk.send("P2232") == ["ok", "V1"]
        assert sdk.send("M2019") == ["ok"] and sdk.send("M2203 N0") == ["ok", "V0"]
        assert sdk.send("M17") == ["ok"] and sdk.send("M2203 N0") == ["ok", "V1"]
        assert sdk.send("M2120 V0.05") == ["ok"]
        wait_for(lambda: len(sdk.reports) >= 4, 3.0, "four @3 position reports")
        report = sdk.reports[-1].split()
        assert report[0] == "@3" and float(report[1][1:]) == pytest.approx(200, abs=0.3)
        assert float(report[4][1:]) == 119.0  # the wrist as its potentiometer reads it


def test_sdk_session_on_firmware_4(tmp_path):
    """The maker's SDK against 4.10.0: what it sends works; what changed shows (4 decimals, no V in
    P2201, a move's ok when the motion has ended, E20 for what 4.x dropped)."""
    arm = SimulatedArm(perturbed_geometry(7), time_scale=5.0)
    with SimulatedPort(arm, tmp_path / "tty4", firmware="4.10.0") as served, SdkClient(str(served.link_path)) as sdk:
        assert sdk.send("P2201") == ["ok", "SwiftPro"]
        assert sdk.send("P2203") == ["ok", "V4.10.0"]
        assert sdk.send("G0 X200 Y20 Z120 F30", timeout=10) == ["ok"]
        assert not arm.is_moving()  # the ok came when the motion had ended
        x, y, z = (float(t[1:]) for t in sdk.send("P2220")[1:])
        assert (x, y, z) == pytest.approx((200, 20, 120), abs=0.3)
        assert len(sdk.send("P2220")[1].split(".")[1]) == 4
        assert sdk.send("G2203") == ["E20"] and sdk.send("M2200") == ["E20"]
        assert sdk.send("M2019") == ["ok"] and sdk.send("G0 X210 Y20 Z120 F30") == ["E27"]
        assert sdk.send("M17") == ["ok"]
        assert sdk.send("M2120 V0.05") == ["ok"]
        wait_for(lambda: len(sdk.reports) >= 4, 3.0, "four @3 position reports")
        assert sdk.reports[-1].startswith("@3 X")


def test_error_replies_reach_the_client(link):
    with SdkClient(str(link.link_path)) as sdk:
        assert sdk.send("G0 X500 Y0 Z100") == ["ok", "E22", "unreachable"]
        assert sdk.send("P2206") == ["E21"]
        sdk.serial.write(b"#77 G9999\n")
        wait_for(lambda: len(sdk.other_lines) > len(BOOT_LINES), 2.0, "Marlin's unknown-command echo")
        assert sdk.other_lines == [*BOOT_LINES, 'echo:Unknown command: "G9999"']


def test_a_move_takes_its_real_time_over_the_pty(link):
    with SdkClient(str(link.link_path)) as sdk:
        sdk.send("G0 X200 Y0 Z100 F6000", timeout=10)
        sdk.send("G2203", timeout=10)
        start = time.monotonic()
        sdk.send("G0 X230 Y0 Z100 F6000", timeout=10)
        sdk.send("G2203", timeout=10)
        elapsed = time.monotonic() - start
        assert not link.arm.is_moving()
    # Not faster than the trapezoidal profile allows (an upper bound would measure the machine's load):
    # F6000 is 100 deg/s of the joint vector, 200 deg/s^2, along the joints' path for 30 mm.
    assert elapsed >= move_duration(firmware.joint_path_deg([200, 0, 100], [230, 0, 100]), 100.0, 200.0) * 0.98


def test_host_without_flow_control_loses_commands_while_the_planner_is_full(tmp_path):
    arm = SimulatedArm()
    with SimulatedPort(arm, tmp_path / "tty") as served:
        port = serial.Serial(str(served.link_path), 115200, timeout=0.1)
        served.wait_started(5.0)
        # The maker's ROS 1 node: no ids, never reads, one G0 after another.
        lines = [f"G0 X{200 + (i % 2) * 40} Y{i % 7} Z100 F10000\r\n" for i in range(40)]
        port.write("".join(lines).encode())
        wait_for(lambda: served.stats.bytes_dropped > 0, 10.0, "receive-buffer overflow")
        port.close()
    assert served.stats.lines_received < len(lines)
    assert served.stats.bytes_dropped > 0


def test_line_timing_makes_every_byte_take_its_baud_time(tmp_path):
    # Twelve queries written in one go (111 bytes: they fit the receive buffer), read back as soon
    # as each byte is there. Without line timing a pty moves all of it in well under a millisecond.
    commands = [f"#{i} P2220\n".encode() for i in range(1, 13)]
    with SimulatedPort(SimulatedArm(), tmp_path / "tty", line_timing=True) as served:
        served.line_log = []
        port = serial.Serial(str(served.link_path), 115200, timeout=0.5)
        try:
            served.wait_started(5.0)
            time.sleep(0.05)
            port.reset_input_buffer()  # the start lines
            served.line_log.clear()
            start = time.monotonic()
            port.write(b"".join(commands))
            replies = [port.read_until(b"\n") for _ in commands]
            last_reply_at = time.monotonic()
        finally:
            port.close()
        arrivals = [at for at, _ in served.line_log]
    assert [r.split(b" ", 2)[:2] for r in replies] == [[f"${i}".encode(), b"ok"] for i in range(1, 13)]
    # In: the last command is complete only once every byte before it has had its line time.
    assert len(arrivals) == len(commands)
    assert arrivals[-1] - start >= sum(map(len, commands)) * BYTE_TIME_S
    # Out: no reply starts before the previous reply's bytes have left (replies are 3x longer than
    # the commands, so the commands' own line time cannot account for this).
    assert last_reply_at - start >= (len(commands[0]) + sum(map(len, replies[:-1]))) * BYTE_TIME_S


def test_a_drop_pattern_with_chosen_matches_loses_only_those_matches():
    faults, rng, stats = Faults(drop_pattern=r"^ ?ok$", drop_matches=(2, 4)), random.Random(0), PortStats()
    delivered = [faulted(line, faults, rng, stats) for line in ["ok", "$1 ok", " ok", "ok", "@3 X1", "ok", "ok"]]
    assert delivered == ["ok", "$1 ok", None, "ok", "@3 X1", None, "ok"]
    assert stats.pattern_matches == 5 and stats.lines_not_sent == 2


def test_garbled_and_dropped_reply_faults(tmp_path):
    faults = Faults(garble_probability=0.3, drop_probability=0.3, seed=3)
    with SimulatedPort(SimulatedArm(), tmp_path / "tty", faults=faults) as served, \
            SdkClient(str(served.link_path)) as sdk:
        answered = 0
        for _ in range(40):
            try:
                answered += sdk.send("P2201", timeout=0.3) == ["ok", "VSwiftPro"]
            except TimeoutError:
                pass
    assert served.stats.lines_not_sent > 0 and served.stats.lines_garbled > 0
    assert 0 < answered < 40


def test_late_replies_fault(tmp_path):
    with SimulatedPort(SimulatedArm(), tmp_path / "tty", faults=Faults(reply_delay_s=0.3)) as served, \
            SdkClient(str(served.link_path)) as sdk:
        start = time.monotonic()
        assert sdk.send("P2201") == ["ok", "VSwiftPro"]
        assert time.monotonic() - start >= 0.3


def test_disconnect_after_n_commands_then_the_port_returns_at_the_same_link(tmp_path):
    link_path = tmp_path / "ttySwiftPro"
    faults = Faults(reconnect_after_s=0.5)
    with SimulatedPort(SimulatedArm(), link_path, faults=faults) as served:
        first_device = os.readlink(link_path)
        sdk = SdkClient(str(link_path))
        faults.disconnect_after = served.commands_run + 3  # after waiting_ready's queries
        for _ in range(3):
            sdk.send("P2201")
        wait_for(lambda: not link_path.exists(), 2.0, "the port to disappear")
        with pytest.raises((TimeoutError, serial.SerialException)):  # no reply, or EIO on write
            sdk.send("P2201", timeout=0.3)
        sdk.close()
        wait_for(link_path.exists, 3.0, "the port to return")
        with SdkClient(str(link_path)) as again:
            assert again.send("P2201") == ["ok", "VSwiftPro"]
    assert served.stats.disconnects == 1
    assert first_device.startswith("/dev/pts/")


def test_no_power_is_reported_over_the_port(tmp_path):
    arm = SimulatedArm()
    arm.power = False
    with SimulatedPort(arm, tmp_path / "tty") as served, SdkClient(str(served.link_path), wait_ready=False) as sdk:
        assert not sdk.waiting_ready(timeout=3.0)  # the SDK's wait gives up: no power
        assert "@5 V1" not in sdk.reports
        assert sdk.send("P2234") == ["ok", "V0"]
        assert sdk.send("G0 X200 Y0 Z100") == ["ok"]  # 3.2.0 has no power check on moves
        assert sdk.send("M2401 V22765") == ["E24"]


def test_a_line_from_the_stepper_interrupt_lands_inside_the_line_being_printed(tmp_path):
    with SimulatedPort(SimulatedArm(), tmp_path / "tty", line_timing=True) as served:
        client = serial.Serial(str(served.link_path), 115200, timeout=0.5)
        try:
            served.wait_started(5.0)
            time.sleep(0.3)
            client.reset_input_buffer()
            long_line = "@3 X200.00 Y0.00 Z100.00 R90.00" * 3  # 8 ms on the wire
            printer = threading.Thread(target=served._send, args=(long_line,))
            printer.start()
            time.sleep(0.003)
            served._send("@9 V0", from_interrupt=True)
            printer.join(2.0)
            received = client.read(len(long_line) + 20).decode()
        finally:
            client.close()
    first = received.split("\n")[0]
    assert "@9 V0" in first and not first.startswith("@9")  # cut into the line, not after it
    assert first.replace("@9 V0", "") == long_line[:len(first) - 5]


def test_the_link_reads_every_line_right_while_interrupt_reports_cut_into_others(tmp_path):
    with SimulatedPort(SimulatedArm(time_scale=10.0), tmp_path / "tty", line_timing=True) as served:
        link = SerialLink(str(served.link_path))
        try:
            link.open(wait_s=3.0)
            link.wait_for_firmware(10.0)
            link.request("M2122", V=1)
            link.request("M2120", V=0.01)  # @3 at 100 Hz: the wire is busy most of the time
            for i in range(10):
                link.request("G0", 10.0, X=200 + 20 * (i % 2), Y=0, Z=100, F=3000)
                link.request("G2203", 10.0)
            assert link.stats.failed == 0 and link.stats.malformed == 0 and link.stats.bad_lines == 0
        finally:
            link.close()


def test_a_second_simulator_does_not_take_over_a_live_link_and_a_missing_folder_is_said(tmp_path):
    link = tmp_path / "ttySwiftPro"
    with SimulatedPort(SimulatedArm(), link) as first:
        with pytest.raises(SimulatorError, match="another simulator"):
            SimulatedPort(SimulatedArm(), link).start()
        assert os.readlink(link) == first.device_path  # untouched
    assert not link.exists()  # the first removed its own link on stop
    with pytest.raises(SimulatorError, match="no folder"):
        SimulatedPort(SimulatedArm(), tmp_path / "missing" / "tty").start()
    stale = tmp_path / "stale"
    stale.symlink_to(tmp_path / "gone")  # a crashed simulator's link: taken over
    with SimulatedPort(SimulatedArm(), stale) as port:
        assert os.readlink(stale) == port.device_path
