"""Following timed paths on the simulated arm in real time, on both firmware generations: the tool
keeps to the path and (3.x) to the times; a new path replaces one, a stop ends it."""
import time
from contextlib import contextmanager
from dataclasses import replace

import numpy as np
import pytest

from helpers.waiting import wait_for
from swiftpro_ros.driver.core import SwiftproDriver
from swiftpro_ros.driver.following import Follower, Outcome
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.driver.trajectory import cartesian_path
from swiftpro_ros.errors import TrajectoryError
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort

CENTRE = np.array([200.0, 0.0, 100.0])


@contextmanager
def simulated(version: str, tmp_path):
    with simulated_with_port(version, tmp_path) as (arm, port, driver):
        yield version, arm, driver, Follower(driver)


@contextmanager
def simulated_with_port(version: str, tmp_path):
    arm = SimulatedArm(time_scale=1.0)  # real time: the follower keeps to the wall clock
    port = SimulatedPort(arm, tmp_path / "tty", line_timing=True, firmware=version)
    port.start()
    link = SerialLink(str(port.link_path), retry_period_s=0.1)
    driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=50.0)
    try:
        link.open(wait_s=3.0)
        driver.wait_ready(15.0)
        wait_for(lambda: driver.state.valid, 5.0, "the first position report")
        yield arm, port, driver
    finally:
        link.close()
        port.stop()


@pytest.fixture(params=["3.2.0", "4.10.0"])
def rig(request, tmp_path):
    with simulated(request.param, tmp_path) as parts:
        yield parts


def arc(radius: float, speed: float, turn: float, ramp: float = 0.3, samples: int = 120):
    """Points and times of an arc of ``turn`` radians round CENTRE, accelerating over ``ramp`` s."""
    length = radius * turn
    total = length / speed + ramp
    t = np.linspace(0.0, total, samples)
    s = np.minimum(np.where(t < ramp, speed * t ** 2 / (2 * ramp), speed * (t - ramp / 2)), length)
    angle = s / radius
    points = np.stack([CENTRE[0] + radius * np.cos(angle), CENTRE[1] + radius * np.sin(angle),
                       np.full_like(angle, CENTRE[2])], axis=1)
    return points, t


def test_an_arc_at_50_mm_per_s_is_followed_within_half_a_millimetre_and_on_time(rig):
    version, arm, driver, follower = rig
    points, times = arc(60.0, 50.0, np.pi / 2)
    driver.move_to(*points[0], wait=True)
    job = follower.follow(cartesian_path(driver.model, points, times, points[0]))
    assert job.wait(times[-1] + 20.0) is Outcome.SUCCEEDED, job.message
    moving = [p for p in job.samples if 0.3 < p.elapsed_s < times[-1]]
    assert len(moving) > 0.8 * driver.reports_hz() * (times[-1] - 0.3)  # a sample per position report
    deviation = np.sqrt(np.mean([p.path_deviation_mm ** 2 for p in moving]))
    assert deviation < 0.5
    end = np.array(driver.state and (driver.state.x_mm, driver.state.y_mm, driver.state.z_mm))
    assert np.linalg.norm(end - points[-1]) < 0.5
    # 3.x answers a move once it is planned; 4.x's moves go without ids: either way the stream keeps
    # the planner fed and the tool on time.
    assert abs(np.mean([p.lateness_s for p in moving])) < 0.03


# the replies to streamed moves: 3.x answers each with its id once planned, 4.x with a bare ok at idle
STREAMED_REPLY = {"3.2.0": r"^\$\d+ ok \r$", "4.10.0": r"^ ?ok$"}  # 4.x: " ok" is one added to a slot's text


@pytest.mark.parametrize("version", ["3.2.0", "4.10.0"])
def test_streamed_moves_whose_acknowledgement_is_lost_are_counted_on_the_progress_and_the_path_goes_on(
        version, tmp_path):
    with simulated_with_port(version, tmp_path) as (arm, port, driver):
        follower = Follower(driver)
        heard = []
        follower.on_progress(heard.append)
        points, times = arc(60.0, 50.0, np.pi / 2)
        driver.move_to(*points[0], wait=True)
        job = follower.follow(cartesian_path(driver.model, points, times, points[0]))
        # once the stream runs (the resync before it has had its replies), two of its replies are lost
        wait_for(lambda: job.samples and job.samples[-1].elapsed_s > 0.2, 10.0, "the stream under way")
        base = port.stats.pattern_matches
        port.faults = replace(port.faults, drop_pattern=STREAMED_REPLY[version], drop_matches=(base + 3, base + 7))
        assert job.wait(times[-1] + 20.0) is Outcome.SUCCEEDED, job.message
        assert job.unconfirmed_moves == 2
        final = heard[-1]
        assert final.outcome is Outcome.SUCCEEDED and final.unconfirmed_moves == 2
        assert "2 streamed line(s) went unacknowledged" in final.message
        if version == "3.2.0":  # said as the next reply proves each lost, while the path runs
            assert any(p.unconfirmed_moves == 2 for p in heard if p.outcome is Outcome.RUNNING)
        end = np.array([driver.state.x_mm, driver.state.y_mm, driver.state.z_mm])
        assert np.linalg.norm(end - points[-1]) < 0.5


def test_a_path_on_a_clean_line_has_no_unconfirmed_moves(rig):
    version, arm, driver, follower = rig
    points, times = arc(30.0, 50.0, np.pi / 2, samples=60)
    driver.move_to(*points[0], wait=True)
    job = follower.follow(cartesian_path(driver.model, points, times, points[0]))
    assert job.wait(times[-1] + 20.0) is Outcome.SUCCEEDED and job.message == "trajectory followed"
    assert job.unconfirmed_moves == 0


def test_on_3x_a_path_through_the_minimum_radius_is_refused_before_anything_moves(tmp_path):
    # Only 3.x refuses straight moves through its minimum radius (E26); 4.x moves in joint space.
    with simulated("3.2.0", tmp_path) as (_, arm, driver, follower):
        start = np.array([100.0, -150.0, 20.0])
        driver.move_to(*start, wait=True)
        before = arm.commanded_angles()
        path = cartesian_path(driver.model, [start, [100.0, 150.0, 20.0]], [0.0, 3.0], start,
                              period=3.0)  # one straight move past the base
        with pytest.raises(TrajectoryError, match="minimum radius"):
            follower.follow(path)
        time.sleep(0.2)
        assert arm.commanded_angles() == pytest.approx(before)


def replace_a_running_arc(rig, after_s: float, rise_mm: float, period_s: float):
    """Start a quarter arc, and ``after_s`` into it a path from where the tool is to ``rise_mm``
    above, taking ``period_s``: the two jobs and the second path's goal."""
    _, _, driver, follower = rig
    points, times = arc(60.0, 40.0, np.pi / 2)
    driver.move_to(*points[0], wait=True)
    first = follower.follow(cartesian_path(driver.model, points, times, points[0]))
    time.sleep(after_s)
    here = np.array([driver.state.x_mm, driver.state.y_mm, driver.state.z_mm])
    goal = here + [0.0, 0.0, rise_mm]
    return first, follower.follow(cartesian_path(driver.model, [goal], [period_s], here)), goal


def test_a_new_path_replaces_the_running_one_where_its_sent_moves_end(rig):
    _, arm, driver, _ = rig
    first, second, goal = replace_a_running_arc(rig, 0.8, 30.0, 1.5)
    assert first.wait(5.0) is Outcome.REPLACED
    assert second.wait(15.0) is Outcome.SUCCEEDED, second.message
    wait_for(lambda: not arm.is_moving(), 5.0, "the arm at rest")
    end = np.array([driver.state.x_mm, driver.state.y_mm, driver.state.z_mm])
    assert np.linalg.norm(end - goal) < 1.0


def test_after_a_path_of_more_than_20_moves_the_arm_answers_the_next_commands_at_once(rig):
    # 4.x keeps its G/M replies in 20 slots until the arm is idle: a path run without a halt puts
    # more lines than that through them. Unless the stream leaves them in step, every later reply
    # waits for lines that never come (a move's would be presumed from the arm at rest; a pump's not).
    _, arm, driver, follower = rig
    points, times = arc(60.0, 50.0, np.pi / 2)
    driver.move_to(*points[0], wait=True)
    path = cartesian_path(driver.model, points, times, points[0])
    assert len(path.times) > 25
    assert follower.follow(path).wait(times[-1] + 20.0) is Outcome.SUCCEEDED
    wait_for(lambda: not arm.is_moving(), 5.0, "the arm at rest")
    for on in (True, False, True):
        driver.set_pump(on).wait(2.0)
    driver.move_to(*points[0], wait=True)
    assert driver.set_pump(False).wait(2.0) is not None


def test_a_move_after_a_stopped_path_of_more_than_20_moves_is_answered_and_lands(rig):
    _, arm, driver, follower = rig
    points, times = arc(60.0, 40.0, np.pi)
    driver.move_to(*points[0], wait=True)
    job = follower.follow(cartesian_path(driver.model, points, times, points[0]))
    time.sleep(2.0)  # some 40 moves sent
    driver.stop().wait(5.0)
    assert job.wait(5.0) is Outcome.STOPPED
    target = np.array([180.0, -40.0, 80.0])
    driver.move_to(*target, wait=True)
    assert driver.set_pump(True).wait(2.0) is not None
    wait_for(lambda: not arm.is_moving(), 5.0, "the arm at rest")
    assert driver.reached_point() == pytest.approx(target, abs=0.3)


def test_a_stop_ends_the_path_and_the_arm_stands(rig):
    _, arm, driver, follower = rig
    points, times = arc(60.0, 40.0, np.pi)
    driver.move_to(*points[0], wait=True)
    job = follower.follow(cartesian_path(driver.model, points, times, points[0]))
    time.sleep(1.0)
    follower.stop()
    driver.stop().wait(5.0)
    assert job.wait(5.0) is Outcome.STOPPED
    wait_for(lambda: not arm.is_moving(), 3.0, "the arm at rest after the stop")
    at = arm.commanded_angles()
    time.sleep(0.5)
    assert arm.commanded_angles() == pytest.approx(at)
    here = np.array([driver.state.x_mm, driver.state.y_mm, driver.state.z_mm])
    assert np.linalg.norm(here - points[-1]) > 20.0  # it did not go on to the end


def test_a_move_after_a_replaced_path_lands_where_it_was_sent(rig):
    _, arm, driver, _ = rig
    first, second, _ = replace_a_running_arc(rig, 0.6, 20.0, 1.0)
    assert first.wait(5.0) is Outcome.REPLACED and second.wait(15.0) is Outcome.SUCCEEDED, second.message
    target = np.array([180.0, -40.0, 80.0])
    driver.move_to(*target, wait=True)
    wait_for(lambda: not arm.is_moving(), 5.0, "the arm at rest")
    # Read now (a report can be from the last moment of the motion).
    assert driver.reached_point() == pytest.approx(target, abs=0.3)


def test_after_a_standstill_in_the_path_the_arm_goes_on_at_its_time_not_early(rig):
    _, arm, driver, follower = rig
    start = np.array([220.0, -30.0, 100.0])
    middle = start + [0.0, 30.0, 0.0]
    driver.move_to(*start, wait=True)
    # 1 s to the middle, 1 s standing there, 1 s on: the moves after the standstill must not start
    # while the arm still waits, however early they could be sent.
    job = follower.follow(cartesian_path(driver.model, [start, middle, middle, middle + [0.0, 30.0, 0.0]],
                                         [0.0, 1.0, 2.0, 3.0], start))
    assert job.wait(20.0) is Outcome.SUCCEEDED, job.message
    second_leg = [p for p in job.samples if 2.3 < p.elapsed_s < 2.9]
    assert len(second_leg) > 0.8 * driver.reports_hz() * 0.6  # a sample per position report (4.x: 5 Hz)
    assert abs(np.mean([p.lateness_s for p in second_leg])) < 0.05
