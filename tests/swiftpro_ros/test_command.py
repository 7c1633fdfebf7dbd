"""`swiftpro` against a real driver over DDS (bringup in its own process, on a simulated arm)."""
import json
import signal
import subprocess
import sys
from collections.abc import Sequence
from contextlib import contextmanager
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


@contextmanager
def served_arm(folder: Path, firmware: str, ns: str = ""):
    """A simulated arm (perturbed, a table and a block) on ``firmware`` with bringup and the
    calibration node running on it (in namespace ``ns``)."""
    remap = ["-r", f"__ns:={ns}"] if ns else []
    simulated = SimulatedArm(perturbed_geometry(7), time_scale=10.0, scene=Scene())
    with SimulatedPort(simulated, folder / "tty", firmware=firmware) as port, ChildProcesses() as children:
        log = (folder / "bringup.log").open("w")  # a pipe nobody reads would fill and block the driver
        bringup = children.start([str(BIN / "swiftpro_bringup"), "--ros-args", *remap,
                                  "-p", f"port:={port.link_path}"], stdout=log, stderr=log)
        calibration = children.start([str(BIN / "swiftpro_calibration_node"), "--ros-args", *remap,
                                      "-p", f"output:={folder / 'cal.yaml'}"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        first = swiftpro("state", "--timeout", "30", *(["--ns", ns] if ns else []))
        assert first.returncode == 0, first.stderr
        yield simulated, folder
        assert bringup.poll() is None, (folder / "bringup.log").read_text()[-2000:]
        for child in (bringup, calibration):
            child.send_signal(signal.SIGINT)
        log.close()


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    with served_arm(tmp_path_factory.mktemp("command"), "3.2.0") as served:
        yield served


@pytest.fixture(scope="module")
def arm_4_10(tmp_path_factory):
    """The same on 4.10.0, in namespace /v4 beside the 3.2.0 arm."""
    with served_arm(tmp_path_factory.mktemp("command-4.10"), "4.10.0", ns="/v4") as (simulated, _):
        yield simulated, ["--ns", "/v4"]


@pytest.fixture(params=["3.2.0", "4.10.0"])
def either_arm(request):
    """(the simulated arm, the --ns arguments that reach its driver), on each firmware."""
    if request.param == "3.2.0":
        return request.getfixturevalue("arm")[0], []
    return request.getfixturevalue("arm_4_10")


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


@contextmanager
def slow_move(simulated: SimulatedArm, ns: Sequence[str] = ()):
    """`swiftpro move` of 170 mm at 100 mm/min (100 s; 10 s at time scale 10), once under way: long
    enough that an arm still moving 5 s after a stop was not stopped (at 300 mm/min the move ended
    by itself in 3.4 s, and hid a stop that let the rest of the move's pieces run). Its own timeout:
    the driver does not know the simulator's time scale, and its move_timeout is 60 s."""
    assert swiftpro("move", "200", "0", "100", *ns).returncode == 0
    slow = subprocess.Popen([str(BIN / "swiftpro"), "move", "150", "-150", "60", "--speed", "100", "--timeout", "200",
                             *ns],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(simulated.is_moving, 30.0, "the slow move")
        yield slow
    finally:
        if slow.poll() is None:
            slow.kill()
            slow.communicate()


def test_a_second_motion_while_one_runs_is_refused_in_one_line_and_the_first_finishes(arm):
    with slow_move(arm[0]) as slow:
        one_line_failure(swiftpro("move", "200", "0", "100"), "another move, probe or home is running")
        out, err = slow.communicate(timeout=60)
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
                     "is the driver (swiftpro_bringup) running?")
    one_line_failure(swiftpro("state", "--ns", "/nobody", "--timeout", "2"), "no SwiftproState_topic message")
    one_line_failure(swiftpro("calibrate", "--ns", "/nobody", "--timeout", "2"),
                     "is swiftpro_calibration_node running?")


def test_state_with_nothing_running_answers_within_its_stated_default():
    help_text = swiftpro("state", "--help").stdout
    assert "(default 5)" in help_text
    import time

    started = time.monotonic()
    result = swiftpro("state", "--ns", "/nobody")
    elapsed = time.monotonic() - started
    one_line_failure(result, "no SwiftproState_topic message within 5 s")
    assert elapsed < 5.0 + 10.0, elapsed  # the default, and the process's start (not the 300 s it once was)


@pytest.mark.parametrize("args, words", [(("state", "--count", "0"), "must be 1 or more"),
                                         (("state", "--count", "-1"), "must be 1 or more"),
                                         (("state", "--timeout", "-1"), "--timeout must be positive"),
                                         (("move", "200", "0", "100", "--speed", "0"), "outside 60..20000"),
                                         (("move", "200", "0", "100", "--speed", "-5"), "outside 60..20000"),
                                         (("move", "200", "0", "100", "--speed", "1e9"), "outside 60..20000"),
                                         (("circle", "200", "0", "100", "--radius", "0"), "--radius must be positive")])
def test_a_count_timeout_or_speed_that_is_no_such_thing_is_refused_before_anything_runs(args, words):
    result = swiftpro(*args)
    assert result.returncode == 2 and words in result.stderr, result.stderr
    assert "Traceback" not in result.stderr


def test_every_subcommand_says_its_timeout_default_in_its_help():
    from swiftpro_ros.command import build_parser

    parser = build_parser()
    subcommands = next(a for a in parser._actions if a.dest == "command").choices
    for name, sub in subcommands.items():
        timeout = next(a for a in sub._actions if a.dest == "timeout")
        assert "default" in timeout.help, name
    defaults = {name: sub.parse_args([*(["1", "2", "3"] if name in ("move", "circle") else []),
                                      *(["f.csv"] if name == "path" else []),
                                      *(["1", "2", "--z-start", "0"] if name == "probe" else []),
                                      *(["on"] if name == "pump" else ["close"] if name == "gripper" else []),
                                      *(["45"] if name == "wrist" else []), *(["list", "n"] if name == "param" else []),
                                      *(["--out", "d", "p.csv"] if name == "collect" else []),
                                      *(["640", "400"] if name == "pick-pixel" else []),
                                      ]).timeout
                for name, sub in subcommands.items() if name != "check"}
    assert defaults["state"] == 5.0 and defaults["calibrate"] == 300.0 and defaults["move"] is None
    assert defaults["pick-pixel"] is None  # a move's: its own duration
    assert defaults["stop"] <= 10.0  # one subcommand's default is no longer every subcommand's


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


def test_a_circle_from_elsewhere_says_where_it_starts_and_how_to_get_there_then_runs_from_there(arm):
    assert swiftpro("move", "200", "0", "100").returncode == 0
    one_line_failure(swiftpro("circle", "200", "0", "100", "--radius", "40"), "swiftpro move 240 0 100 first")
    assert swiftpro("move", "240", "0", "100").returncode == 0
    result = swiftpro("circle", "200", "0", "100", "--radius", "40", "--speed", "200")
    assert result.returncode == 0 and "RMS deviation from the path" in result.stdout, result.stderr


def test_stop_ends_a_running_move_at_once_and_frees_the_driver_for_the_next(either_arm):
    simulated, ns = either_arm
    with slow_move(simulated, ns) as slow:
        stopped = swiftpro("stop", *ns, timeout=15.0)
        assert stopped.returncode == 0, stopped.stderr
        out, err = slow.communicate(timeout=15)  # the waiting move is answered with the stop
    assert slow.returncode == 2 and "stopped" in err, err
    wait_for(lambda: not simulated.is_moving(), 5.0, "the arm to stand")
    assert swiftpro("move", "200", "0", "100", *ns).returncode == 0  # the one-motion lock is free again


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_on_a_move_stops_the_arm_says_so_and_the_next_move_goes(either_arm, sig):
    simulated, ns = either_arm
    with slow_move(simulated, ns) as slow:
        slow.send_signal(sig)
        out, err = slow.communicate(timeout=15)
    assert slow.returncode == 130 and "interrupted: the arm was stopped" in err, err
    wait_for(lambda: not simulated.is_moving(), 5.0, "the arm to stand")
    assert swiftpro("move", "200", "0", "100", *ns).returncode == 0


def test_the_help_of_every_command_that_moves_the_arm_says_ctrl_c_stops_it():
    from swiftpro_ros.command import INTERRUPT_HELP, MOVING, build_parser

    subcommands = next(a for a in build_parser()._actions if a.dest == "command").choices
    assert set(MOVING) <= set(subcommands)
    for name in MOVING:
        assert INTERRUPT_HELP in " ".join(subcommands[name].format_help().split()), name
