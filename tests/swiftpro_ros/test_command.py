"""`swiftpro` against a real driver over DDS (bringup in its own process, on a simulated arm)."""
import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers.waiting import wait_for

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.planning import candidate_poses
from swiftpro_ros.processes import ChildProcesses
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.port import SimulatedPort
from swiftpro_ros.sim.scene import Scene
from swiftpro_ros.sim.truth import perturbed_geometry

BIN = Path(sys.executable).parent


def swiftpro(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "swiftpro"), *args], capture_output=True, text=True, timeout=timeout)


def one_line_failure(result: subprocess.CompletedProcess, words: str) -> None:
    assert result.returncode == 2, result.stdout + result.stderr
    assert words in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert "Traceback" not in result.stderr


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    """A simulated arm with bringup and the calibration node running on it."""
    folder = tmp_path_factory.mktemp("command")
    simulated = SimulatedArm(perturbed_geometry(7), time_scale=10.0, scene=Scene())  # a table and a block
    with SimulatedPort(simulated, folder / "tty") as port, ChildProcesses() as children:
        log = (folder / "bringup.log").open("w")  # a pipe nobody reads would fill and block the driver
        bringup = children.start([str(BIN / "swiftpro_bringup"), "--ros-args", "-p", f"port:={port.link_path}"],
                                 stdout=log, stderr=log)
        calibration = children.start([str(BIN / "swiftpro_calibration_node"), "--ros-args",
                                      "-p", f"output:={folder / 'cal.yaml'}"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        first = swiftpro("state", "--timeout", "30")
        assert first.returncode == 0, first.stderr
        yield simulated, folder
        assert bringup.poll() is None, (folder / "bringup.log").read_text()[-2000:]
        for child in (bringup, calibration):
            child.send_signal(signal.SIGINT)
        log.close()


def test_state_prints_the_arm_once_or_as_json_lines(arm):
    plain = swiftpro("state")
    assert plain.returncode == 0 and "angles B=" in plain.stdout and "tool x=" in plain.stdout
    lines = swiftpro("state", "--json", "--count", "2").stdout.splitlines()
    assert len(lines) == 2 and {"x_mm", "left_deg", "pump"} <= set(json.loads(lines[0]))


def test_move_returns_when_there_and_prints_the_reached_point_and_an_unreachable_target_is_one_line(arm):
    simulated, _ = arm
    result = swiftpro("move", "210", "40", "110", "--speed", "9000")
    assert result.returncode == 0, result.stderr
    assert "reached x=" in result.stdout
    assert not simulated.is_moving()
    reached = [float(part.split("=")[1]) for part in result.stdout.split()[1:4]]
    assert reached == pytest.approx([210, 40, 110], abs=1.0)  # the firmware model of the encoders
    one_line_failure(swiftpro("move", "900", "0", "0"), "unreachable")


def test_a_second_motion_while_one_runs_is_refused_in_one_line_and_the_first_finishes(arm):
    assert swiftpro("move", "200", "0", "100").returncode == 0
    slow = subprocess.Popen([str(BIN / "swiftpro"), "move", "150", "-150", "60", "--speed", "150"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # under way: 170 mm at 150 mm/min, a minute, 7 s at time scale 10
        wait_for(arm[0].is_moving, 30.0, "the slow move")
        one_line_failure(swiftpro("move", "200", "0", "100"), "another move, probe or home is running")
        out, err = slow.communicate(timeout=60)
    finally:
        if slow.poll() is None:
            slow.kill()
    assert slow.returncode == 0, err
    assert swiftpro("move", "200", "0", "100").returncode == 0  # free again


def test_tools_and_motors_switch_and_the_state_shows_it(arm):
    for args in (("pump", "on"), ("gripper", "close"), ("wrist", "45"), ("detach",), ("attach",), ("home",),
                 ("stop",)):
        result = swiftpro(*args)
        assert result.returncode == 0, (args, result.stderr)
    state = json.loads(swiftpro("state", "--json").stdout)
    assert state["pump"] and state["gripper"] and state["attached"]
    assert state["wrist_deg"] == pytest.approx(45.0, abs=1.0)
    assert swiftpro("pump", "off").returncode == 0 and swiftpro("gripper", "open").returncode == 0
    one_line_failure(swiftpro("wrist", "200"), "outside 0..180")


def test_probe_touches_the_block_prints_the_angles_and_refuses_in_one_line_when_nothing_is_there(arm):
    simulated, _ = arm
    result = swiftpro("probe", "215", "40", "--z-start", "-60")
    assert result.returncode == 0, result.stderr
    assert "touched: angles B=" in result.stdout
    z = float(result.stdout.split("z=")[1].split()[0])
    assert z == pytest.approx(-70.0 - Scene().spring_travel_mm, abs=2.0)  # the block's top, by the firmware model
    assert not simulated.tip_switch
    one_line_failure(swiftpro("probe", "215", "40", "--z-start", "-60", "--depth", "5"), "nothing touched")


def test_param_list_get_set_describe_and_refusals(arm):
    assert "max_in_flight" in swiftpro("param", "list", "swiftpro_driver").stdout.split()
    assert swiftpro("param", "set", "swiftpro_driver", "speed", "3000").returncode == 0  # a float takes 3000
    assert float(swiftpro("param", "get", "swiftpro_driver", "speed").stdout) == 3000.0
    assert "range 1..4" in swiftpro("param", "describe", "swiftpro_driver", "max_in_flight").stdout
    one_line_failure(swiftpro("param", "set", "swiftpro_driver", "max_in_flight", "9"), "out of range")
    one_line_failure(swiftpro("param", "get", "swiftpro_driver", "nosuch"), "has no parameter nosuch")
    one_line_failure(swiftpro("param", "set", "swiftpro_driver", "speed", "fast"), "not a value")


def test_graph_lists_the_arms_nodes_topics_and_services(arm):
    result = swiftpro("graph")
    assert result.returncode == 0
    for name in ("/swiftpro_driver", "/SwiftproState_topic", "/swiftpro_driver/move_to",
                 "/swiftpro_calibration_node/calibrate"):
        assert name in result.stdout


def test_calibrate_calls_the_node_prints_the_report_and_the_driver_takes_the_file(arm):
    _, folder = arm
    angles = candidate_poses(80, seed=4)
    (folder / "poses.csv").write_text(PoseData(angles, measured_points(perturbed_geometry(7), angles, 0.02)).to_csv())
    result = swiftpro("calibrate", str(folder / "poses.csv"), "--out", str(folder / "mine.yaml"))
    assert result.returncode == 0, result.stderr
    assert "held-out (10-fold" in result.stdout and "the driver now uses it" in result.stdout
    assert swiftpro("param", "get", "swiftpro_driver", "calibration_file").stdout.strip() == str(folder / "mine.yaml")
    one_line_failure(swiftpro("calibrate", str(folder / "absent.csv")), "cannot read")


def test_collect_without_a_tracker_or_with_a_broken_plan_says_so_in_one_line(arm, tmp_path):
    plan = tmp_path / "plan.csv"
    plan.write_text("x_mm,y_mm,z_mm,base_deg,left_deg,right_deg\n200,0,100,90,60,40\n")
    one_line_failure(swiftpro("collect", str(plan), "--out", str(tmp_path / "d"), "--timeout", "2"),
                     "is the tracker running?")
    assert not (tmp_path / "d" / "poses.csv").exists() and not (tmp_path / "d" / "recording").exists()
    plan.write_text("x_mm,y_mm,z_mm,base_deg,left_deg,right_deg\n200,0,100,90,sixty,40\n")
    one_line_failure(swiftpro("collect", str(plan), "--out", str(tmp_path / "e")), "row 2: a value is not a number")


def test_without_a_driver_every_call_fails_in_one_line_within_its_timeout():
    one_line_failure(swiftpro("move", "200", "0", "100", "--ns", "/nobody", "--timeout", "2"),
                     "is the driver running?")
    one_line_failure(swiftpro("state", "--ns", "/nobody", "--timeout", "2"), "no SwiftproState_topic message")


def test_a_circle_path_starts_at_its_plus_x_point_runs_at_the_speed_and_closes():
    from swiftpro_ros.command import circle_path

    times, points = circle_path((200.0, 0.0, 100.0), 50.0, 40.0, 1.0)
    assert points[0] == pytest.approx([250.0, 0.0, 100.0]) and points[-1] == pytest.approx([250.0, 0.0, 100.0])
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1) / np.diff(times)
    assert np.median(steps) == pytest.approx(40.0, rel=1e-3)
    assert np.linalg.norm(points[:, :2] - [200.0, 0.0], axis=1) == pytest.approx(np.full(len(points), 50.0))


def test_a_path_csv_is_read_as_times_and_points(tmp_path):
    from swiftpro_ros.command import read_path_csv

    f = tmp_path / "p.csv"
    f.write_text("t_s,x_mm,y_mm,z_mm\n0,200,0,100\n1.5,210,5,90\n")
    times, points = read_path_csv(str(f))
    assert times.tolist() == [0.0, 1.5] and points[1].tolist() == [210.0, 5.0, 90.0]
