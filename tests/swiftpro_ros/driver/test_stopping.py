"""A quick stop ends any motion on both firmwares, at once for whoever waits on it; speeds are
checked where they enter; a move that cannot end in its time is refused or stopped, never left running.
The arm runs in real time here, with every byte taking its line time, as on the cable."""
import threading
import time

import numpy as np
import pytest

from helpers.waiting import wait_for
from swiftpro_ros.driver import core
from swiftpro_ros.driver.core import MIN_SPEED_MM_MIN, STOP_WITHIN_S, MotionStopped, SwiftproDriver
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.errors import SpeedError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.protocol.pending import CommandError
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort

FIRMWARES = ["3.2.0", "4.10.0"]
START = (200.0, -100.0, 120.0)


@pytest.fixture(params=FIRMWARES)
def rig(request, tmp_path):
    arm = SimulatedArm(time_scale=1.0)
    port = SimulatedPort(arm, tmp_path / "tty", line_timing=True, firmware=request.param)
    port.start()
    link = SerialLink(str(port.link_path), retry_period_s=0.1)
    driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=50.0)
    try:
        link.open(wait_s=3.0)
        driver.wait_ready(15.0)
        driver.move_to(*START, wait=True, speed_mm_min=20000.0)
        port.line_log = []  # every line the board receives from here on
        yield arm, port, driver
    finally:
        link.close()
        port.stop()


def _moving_in_a_thread(driver: SwiftproDriver, target, speed: float) -> tuple[threading.Thread, list]:
    outcome: list = []

    def run() -> None:
        try:
            driver.move_to(*target, wait=True, speed_mm_min=speed)
            outcome.append("arrived")
        except Exception as error:  # noqa: BLE001 - the outcome is the test's
            outcome.append(error)
    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    return worker, outcome


def _tool_y(arm: SimulatedArm) -> float:
    return float(np.ravel(firmware.fk(*arm.physical_angles()))[1])


@pytest.mark.parametrize("speed", [MIN_SPEED_MM_MIN, 6000.0, 20000.0])
def test_a_stop_ends_the_motion_within_its_promise_and_the_waiting_move_at_once(rig, speed):
    arm, _, driver = rig
    target = (200.0, START[1] + min(speed / 60.0 * 10.0, 200.0), 120.0)  # ten seconds of it, at most 200 mm
    worker, outcome = _moving_in_a_thread(driver, target, speed)
    wait_for(arm.is_moving, 5.0, "the motion")
    time.sleep(0.3)  # well under way (past the start's ramp)
    y_at_stop = _tool_y(arm)
    driver.stop().wait(5.0)
    worker.join(timeout=5.0)
    assert not worker.is_alive()  # the waiting move ended with the stop, not at its target
    assert len(outcome) == 1 and isinstance(outcome[0], MotionStopped), outcome
    wait_for(lambda: not arm.is_moving(), 5.0, "the arm to stand")
    # Travelled after the stop: what the speed covers in twice the promise, and nowhere near the target.
    assert _tool_y(arm) - y_at_stop < speed / 60.0 * 2 * STOP_WITHIN_S + 1.0
    driver.move_to(*START, wait=True)  # and the next move goes
    assert driver.reached_point() == pytest.approx(START, abs=0.3)


@pytest.mark.parametrize("rig", ["3.2.0"], indirect=True)
@pytest.mark.parametrize(("speed", "length"), [(MIN_SPEED_MM_MIN, 3.0), (6000.0, 100.0), (20000.0, 200.0)])
def test_a_3_2_0_move_goes_in_pieces_its_firmware_runs_within_the_stops_share_of_the_promise(rig, speed, length):
    # 3.2.0 reads the stop only after the G0 running and those read ahead: each sent piece must run,
    # at the speed the firmware's G0 law reaches with the F sent (firmware.g0_joint_speed, measured
    # on the firmware itself), within STOP_WITHIN_S / (moves in flight + 1). Pieces cut by the speed
    # asked ran 0.3-0.6 s at 20000 mm/min.
    arm, port, driver = rig
    driver.move_to(START[0], START[1] + length, START[2], wait=True, speed_mm_min=speed)
    moves = [dict((word[0], float(word[1:])) for word in line.split()[1:] if word[0] in "XYZF")
             for _, line in port.line_log if " G0 " in line]
    share = STOP_WITHIN_S / (driver.link.max_in_flight + 1)
    start = np.array(START)
    assert len(moves) >= 2
    for move in moves:
        end = np.array([move["X"], move["Y"], move["Z"]])
        joint_deg = firmware.joint_path_deg(start, end)
        took = joint_deg / firmware.g0_joint_speed(joint_deg, float(np.linalg.norm(end - start)), move["F"])
        assert took <= share * 1.02, (move, took)  # 2 %: the joint path's sampling
        start = end


@pytest.mark.parametrize("speed", [-5.0, 0.0, 1.0, MIN_SPEED_MM_MIN - 1.0, 20001.0, 1e9, float("nan")])
def test_a_speed_outside_the_range_is_refused_before_anything_is_sent(rig, speed):
    _, port, driver = rig
    sent = len(port.line_log)
    with pytest.raises(SpeedError, match="outside 60..20000 mm/min"):
        driver.move_to(210.0, 0.0, 100.0, speed_mm_min=speed, wait=True)
    with pytest.raises(SpeedError, match="outside 60..20000 mm/min"):
        driver.probe(210.0, 0.0, 50.0, speed_mm_min=speed)
    assert [line for _, line in port.line_log[sent:] if " G0 " in line] == []


def test_a_move_that_could_not_end_in_its_timeout_is_refused_with_the_slowest_speed_that_would(rig):
    arm, port, driver = rig
    sent = len(port.line_log)
    with pytest.raises(SpeedError,
                       match=r"take about 200 s.*move_timeout of 60 s.*give it (\d+) mm/min at least") as err:
        driver.move_to(200.0, 100.0, 120.0, speed_mm_min=60.0, wait=True)  # 200 mm at 1 mm/s
    slowest = float(err.value.args[0].split("give it ")[1].split()[0])
    with pytest.raises(SpeedError, match="its timeout of 5 s"):
        driver.move_to(200.0, 100.0, 120.0, speed_mm_min=1200.0, wait=True, timeout_s=5.0)  # 10 s
    assert [line for _, line in port.line_log[sent:] if " G0 " in line] == [] and not arm.is_moving()
    driver.move_to(200.0, 100.0, 120.0, speed_mm_min=slowest + 1.0, timeout_s=None)  # what it said fits
    wait_for(arm.is_moving, 5.0, "the motion at the slowest speed said")
    driver.stop().wait(5.0)


def test_a_move_still_running_at_its_deadline_is_stopped_and_fails(rig, monkeypatch):
    arm, _, driver = rig
    # The driver believes the move takes a tenth of its time: its deadline comes mid-move.
    real = core.move_duration_s
    monkeypatch.setattr(core, "move_duration_s", lambda chain, speed: real(chain, speed) / 10.0)
    started = time.monotonic()
    with pytest.raises(CommandError, match="did not end within .* the arm was stopped"):
        driver.move_to(200.0, 100.0, 120.0, speed_mm_min=600.0, wait=True)  # 200 mm: 20 s
    assert time.monotonic() - started < 15.0  # failed at its deadline (2 s x1.5 + 5 s), not at the end
    wait_for(lambda: not arm.is_moving(), 5.0, "the arm to stand")
    assert _tool_y(arm) < 90.0  # stopped on its way, not left to creep on to the target


def test_a_move_with_a_timeout_that_is_no_time_is_refused(rig):
    _, _, driver = rig
    for timeout in (0.0, -1.0):
        with pytest.raises(ValueError, match="timeout must be positive"):
            driver.move_to(210.0, 0.0, 100.0, wait=True, timeout_s=timeout)


def test_a_first_move_before_any_position_report_is_planned_from_where_the_arm_is(tmp_path):
    # Found on the firmware itself: straight after the start no report had come, the driver took
    # the target for the start, timed a 130 mm move at 0 s (stopped and failed at 5 s) and sent it
    # as one G0, which 3.2.0 reads no stop behind.
    arm = SimulatedArm(time_scale=1.0)
    with SimulatedPort(arm, tmp_path / "tty", line_timing=True) as port:
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=0.1)  # the first report after 10 s
        try:
            link.open(wait_s=3.0)
            driver.wait_ready(15.0)
            port.line_log = []
            assert not driver.state.valid
            target = (130.0, 60.0, 40.0)  # 130 mm from the start pose: 6.5 s at 1200 mm/min
            driver.move_to(*target, speed_mm_min=1200.0, wait=True)
            assert arm.true_tool_point() == pytest.approx(target, abs=0.3)
            assert len([line for _, line in port.line_log if " G0 " in line]) > 10  # in pieces a stop acts between
        finally:
            link.close()
