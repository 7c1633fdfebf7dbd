"""The simulated planners' look-ahead: moves joined without a halt, the queue's end at rest."""
import math

import numpy as np
import pytest

from helpers.clock import FakeClock
from swiftpro_ros.sim.arm import SimulatedArm, move_duration
from swiftpro_ros.sim.firmware_v3 import Firmware3
from swiftpro_ros.sim.firmware_v4 import Firmware4
from swiftpro_ros.sim.planner import Block, Profile, deviation_junction_speed, entry_speeds, jerk_junction_speed


@pytest.mark.parametrize("length", [0.5, 3.0, 40.0])
def test_a_profile_from_rest_to_rest_takes_the_trapezoids_time(length):
    profile = Profile.plan(length, 0.0, 10.0, 0.0, 50.0)
    assert profile.duration == pytest.approx(move_duration(length, 10.0, 50.0))
    assert profile.distance_at(profile.duration) == pytest.approx(length)


def test_a_profile_moves_forward_and_keeps_to_its_speeds():
    profile = Profile.plan(10.0, 4.0, 10.0, 2.0, 20.0)
    times = np.linspace(0.0, profile.duration, 200)
    distances = np.array([profile.distance_at(t) for t in times])
    assert np.all(np.diff(distances) >= -1e-12)
    assert profile.speed_at(0.0) == pytest.approx(4.0)
    assert profile.speed_at(profile.duration) == pytest.approx(2.0)
    assert max(profile.speed_at(t) for t in times) <= 10.0 + 1e-9


def test_a_short_block_cannot_reach_an_exit_speed_beyond_its_acceleration():
    profile = Profile.plan(1.0, 0.0, 100.0, 100.0, 2.0)
    assert profile.exit == pytest.approx(math.sqrt(2 * 2.0 * 1.0))


def test_the_queue_ends_at_rest_and_every_block_can_still_stop():
    blocks = [Block(1.0, 10.0, 20.0, 10.0) for _ in range(5)]
    entries = entry_speeds(blocks, 0.0)
    assert entries[-1] == 0.0
    for k, block in enumerate(blocks):
        assert entries[k] ** 2 <= entries[k + 1] ** 2 + 2 * block.accel * block.length + 1e-9
        assert entries[k + 1] ** 2 <= entries[k] ** 2 + 2 * block.accel * block.length + 1e-9


def test_straight_on_the_junction_allows_the_cruise_speed_and_a_reversal_a_stop():
    ahead = np.array([1.0, 0.0, 0.0])
    assert deviation_junction_speed(ahead, ahead, 10.0, 0.01, 3.0) == pytest.approx(3.0)
    assert deviation_junction_speed(ahead, -ahead, 10.0, 0.01, 3.0) == 0.0
    corner = deviation_junction_speed(ahead, np.array([0.0, 1.0, 0.0]), 10.0, 0.01, 3.0)
    sin_half = math.sin(math.radians(45.0))
    assert corner == pytest.approx(math.sqrt(10.0 * 0.01 * sin_half / (1 - sin_half)))
    assert jerk_junction_speed(ahead, -ahead, 100.0, 5.0) == pytest.approx(2.5)
    assert jerk_junction_speed(ahead, ahead, 100.0, 5.0) == 100.0


def test_two_moves_queued_together_run_without_a_halt_and_take_less_than_two_stops():
    clock = FakeClock()
    arm = SimulatedArm(clock=clock)
    start = arm.planned_angles()
    step = np.array([10.0, 0.0, 0.0])
    first = arm.plan(start + step, 0.0, block=Block(10.0, 20.0, 200.0, 0.0))
    second = arm.plan(start + 2 * step, 0.0, block=Block(10.0, 20.0, 200.0, 20.0))
    queued = arm.queued_motions()
    assert len(queued) == 2 and queued[0].profile.exit == pytest.approx(20.0)
    assert second.end - queued[0].start == pytest.approx(20.0 / 20.0 + 20.0 / 200.0)
    assert second.end - queued[0].start < 2 * move_duration(10.0, 20.0, 200.0)
    clock.t += queued[0].duration  # at the junction: still at cruise speed, no halt
    assert arm.is_moving()
    assert arm.commanded_angles() == pytest.approx(start + step, abs=1e-9)
    del first


def test_a_move_joined_to_a_running_one_keeps_the_arm_where_it_is():
    clock = FakeClock()
    arm = SimulatedArm(clock=clock)
    start = arm.planned_angles()
    arm.plan(start + [10.0, 0.0, 0.0], 0.0, block=Block(10.0, 20.0, 200.0, 0.0))
    clock.t += 0.3
    before = arm.commanded_angles()
    running = arm.queued_motions()[0]
    speed = running.profile.speed_at(arm.now() - running.start)
    arm.plan(start + [20.0, 0.0, 0.0], 0.0, block=Block(10.0, 20.0, 200.0, 20.0))
    assert arm.commanded_angles() == pytest.approx(before, abs=1e-9)
    assert arm.queued_motions()[0].profile.entry == pytest.approx(speed)  # and keeps its speed
    clock.t += 0.01
    assert arm.commanded_angles()[0] > before[0]
    clock.t += 10.0
    assert arm.commanded_angles() == pytest.approx(start + [20.0, 0.0, 0.0], abs=1e-9)


@pytest.mark.parametrize("make, feed", [(Firmware3, 20000.0), (Firmware4, 15.0)], ids=["3.2.0", "4.x"])
def test_a_stream_of_short_moves_along_a_line_runs_at_the_feed_not_stop_and_go(make, feed):
    """4.x: 20 joint degrees per second (planner units of 80 degrees a minute); 3.2.0: F 20000, at
    which each 2 mm move is one segment and reaches ~16 degrees per second (its speed law)."""
    clock = FakeClock()
    arm = SimulatedArm(clock=clock)
    fw = make(arm)
    fw.boot()
    fw.started()
    clock.t += 2.0
    fw.receive_line("#1 G0 X200 Y0 Z150 F5000")
    clock.t += arm.motion_end() - arm.now() + 0.01
    stops = arm.stops()
    t0 = arm.now()
    for k in range(2, 12):  # ten 2 mm steps queued at once
        fw.receive_line(f"#{k} G0 X{200 + 2 * (k - 1)} Y0 Z150 F{feed}")
    queued = arm.queued_motions()
    assert len(queued) == 10
    assert all(m.profile.exit > 0.5 * m.block.nominal for m in queued[:-1])  # no halt at a junction
    assert queued[-1].profile.exit == 0.0
    joined = arm.motion_end() - t0
    stop_and_go = sum(move_duration(m.block.length, m.block.nominal, m.block.accel) for m in queued)
    assert joined < 0.8 * stop_and_go
    clock.t += joined / 2
    assert arm.is_moving() and arm.stops() == stops
    clock.t += joined
    assert arm.stops() == stops + 1  # one, at the end of the queue
