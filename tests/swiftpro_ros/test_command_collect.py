"""`swiftpro collect` as a user runs it: a plan, a simulated arm with its tracker in its own process,
the driver and the calibration node over DDS; stopped with Ctrl-C, resumed, calibrated."""
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers.waiting import wait_for
from swiftpro_calibration.data import read_csv
from swiftpro_calibration.recording import read_samples
from swiftpro_ros.processes import ChildProcesses
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import drawn

BIN = Path(sys.executable).parent
PLAN_POSES = 24


def run(*argv: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / argv[0]), *argv[1:]], capture_output=True, text=True, timeout=timeout)


def simulated_arm_with_driver(folder: Path, sim_args: list[str], ns: str = "", calibration: bool = False):
    """``swiftpro_sim`` with ``sim_args``, bringup (and the calibration node), each its own process,
    in the namespace ``ns``; yields the folder, checks the driver lived, stops them all."""
    ros = ["--ros-args", "-r", f"__ns:={ns}"] if ns else ["--ros-args"]
    with ChildProcesses() as children:
        logs = [(folder / f"{name}.log").open("w") for name in ("sim", "bringup", "calibration")]
        children.start([str(BIN / "swiftpro_sim"), *sim_args, "--time-scale", "10", "--link", str(folder / "tty"),
                        *(ros if ns else [])], stdout=logs[0], stderr=logs[0])
        wait_for(lambda: (folder / "tty").exists(), 30.0, "the simulator's link")
        bringup = children.start([str(BIN / "swiftpro_bringup"), *ros, "-p", f"port:={folder / 'tty'}"],
                                 stdout=logs[1], stderr=logs[1])
        if calibration:
            children.start([str(BIN / "swiftpro_calibration_node"), *ros, "-p", f"output:={folder / 'cal.yaml'}"],
                           stdout=logs[2], stderr=logs[2])
        ready = run("swiftpro", "state", "--timeout", "30", *(["--ns", ns] if ns else []))
        assert ready.returncode == 0, ready.stderr + (folder / "bringup.log").read_text()[-2000:]
        yield folder
        assert bringup.poll() is None, (folder / "bringup.log").read_text()[-2000:]
        children.stop_all()
        for log in logs:
            log.close()


@pytest.fixture(scope="module")
def tracked_arm(tmp_path_factory):
    """``swiftpro_sim --perturb 7 --tracker``, bringup and the calibration node."""
    yield from simulated_arm_with_driver(tmp_path_factory.mktemp("collect"), ["--perturb", "7", "--tracker"],
                                         calibration=True)


def recorded_rows(path: Path) -> int:
    return max(len(path.read_text().splitlines()) - 1, 0) if path.exists() else 0


def test_collect_stops_on_ctrl_c_with_what_it_has_resumes_and_the_calibration_takes_the_folder(tracked_arm):
    folder = tracked_arm
    plan, out = folder / "plan.csv", folder / "data"
    planned = run("swiftpro_calibrate", "plan", "--count", str(PLAN_POSES), "--seed", "3", "--out", str(plan))
    assert planned.returncode == 0, planned.stderr
    collect = [str(BIN / "swiftpro"), "collect", str(plan), "--out", str(out), "--window", "0.3"]

    first = subprocess.Popen(collect, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: recorded_rows(out / "poses.csv") >= 3 or first.poll() is not None, 90.0, "three poses")
        first.send_signal(signal.SIGINT)
        stdout, stderr = first.communicate(timeout=30)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 130, stdout + stderr
    said = stderr.strip().splitlines()
    assert len(said) == 2 and "the same command resumes" in said[0] and "the arm was stopped" in said[1]
    assert "Traceback" not in stderr
    kept = read_csv(out / "poses.csv")  # complete: every row whole
    assert 3 <= len(kept) < PLAN_POSES
    recording = read_samples(out / "recording")  # the session's recording was closed and reads back
    assert len(recording.angles) > 10 and len(recording.points) > 10

    second = run("swiftpro", "collect", str(plan), "--out", str(out), "--window", "0.3", timeout=180)
    assert second.returncode == 0, second.stdout + second.stderr
    assert f"resuming: {len(kept)} of {PLAN_POSES} poses" in second.stdout
    assert f"{PLAN_POSES}/{PLAN_POSES} poses" in second.stdout and "about" in second.stdout
    rows = [line.split(",") for line in (out / "poses.csv").read_text().splitlines()[1:]]
    assert sorted(int(row[0]) for row in rows) == list(range(PLAN_POSES))  # each pose once
    assert (out / "recording-2").is_dir()

    # The poses are the plan's, and the points the tracker's view of the true tool at them.
    data, targets = read_csv(out / "poses.csv"), read_csv(plan)  # the plan's angles, its targets
    order = [int(row[0]) for row in rows]
    assert np.abs(data.angles_deg - targets.angles_deg[order]).max() < 1.0  # the encoders of an imperfect arm
    errors = drawn(7)
    truly = errors.tool_points(perturbed_geometry(7), errors.joint_from_reading(data.angles_deg))
    assert np.linalg.norm(data.points_mm - truly, axis=1).max() < 0.6  # backlash and noise only

    again = run("swiftpro", "collect", str(plan), "--out", str(out))
    assert again.returncode == 0 and "recorded in" in again.stdout and "already" in again.stdout

    calibrated = run("swiftpro", "calibrate", str(out), "--out", str(folder / "mine.yaml"), timeout=300)
    assert calibrated.returncode == 0, calibrated.stderr
    assert f"{PLAN_POSES} poses" in calibrated.stdout and "the driver now uses it" in calibrated.stdout


def test_check_moves_to_targets_and_prints_what_the_tracker_measures_there_with_the_rms(tracked_arm, tmp_path):
    targets = [(220.0, 40.0, 110.0), (180.0, -90.0, 60.0), (260.0, 20.0, 150.0)]
    argv = ["swiftpro", "check", *[v for t in targets for v in ("--target", *map(str, t))],
            "--out", str(tmp_path / "c"), "--window", "0.3"]
    result = run(*argv, timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    printed = [float(line.split("off by ")[1].split()[0]) for line in result.stdout.splitlines() if "off by" in line]
    assert len(printed) == len(targets)
    # Each error is the tracker's settled point less its target; that point is the simulator's true
    # tool at the angles the arm stood at (its truth, not the model's), within backlash and noise.
    data = read_csv(tmp_path / "c" / "poses.csv")
    rows = [int(line.split(",")[0]) for line in (tmp_path / "c" / "poses.csv").read_text().splitlines()[1:]]
    expected = np.linalg.norm(data.points_mm - np.array(targets)[rows], axis=1)
    assert printed == pytest.approx(list(expected[np.argsort(rows)]), abs=1e-3)
    rms = float(result.stdout.split("RMS ")[1].split()[0])
    assert rms == pytest.approx(float(np.sqrt(np.mean(expected ** 2))), abs=1e-3)
    errors = drawn(7)
    truly = errors.tool_points(perturbed_geometry(7), errors.joint_from_reading(data.angles_deg))
    assert np.linalg.norm(data.points_mm - truly, axis=1).max() < 0.6
    strict = run(*argv[:-4], "--out", str(tmp_path / "d"), "--window", "0.3", "--max-error", "0.001", timeout=180)
    assert strict.returncode == 2 and "does not hold" in strict.stderr


def test_check_without_targets_or_with_both_is_refused_in_one_line(tmp_path):
    for argv in (("swiftpro", "check"), ("swiftpro", "check", "plan.csv", "--target", "1", "2", "3")):
        result = run(*argv)
        assert result.returncode == 2 and "give a plan CSV or --target" in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1


@pytest.mark.usefixtures("tracked_arm")
def test_collect_refuses_another_plan_into_a_used_folder_in_one_line(tmp_path):
    (tmp_path / "a.csv").write_text("x_mm,y_mm,z_mm,base_deg,left_deg,right_deg\n200,0,100,90,60,40\n")
    (tmp_path / "b.csv").write_text("x_mm,y_mm,z_mm,base_deg,left_deg,right_deg\n210,0,100,90,61,40\n")
    assert run("swiftpro", "collect", str(tmp_path / "a.csv"), "--out", str(tmp_path / "d"),
               "--window", "0.3").returncode == 0
    result = run("swiftpro", "collect", str(tmp_path / "b.csv"), "--out", str(tmp_path / "d"))
    assert result.returncode == 2 and "another plan" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def scene_arm(tmp_path_factory):
    """``swiftpro_sim --perturb 7 --scene`` (no tracker) and bringup, in a namespace."""
    yield from simulated_arm_with_driver(tmp_path_factory.mktemp("scene"), ["--perturb", "7", "--scene"], ns="/scene")


def test_collect_probes_contacts_and_seats_holes_unattended_then_attaches_again(scene_arm):
    import json

    from swiftpro_ros.sim.scene import Scene

    folder = scene_arm
    plan = folder / "plan.csv"
    plan.write_text("x_mm,y_mm,z_mm,surface,grid_x_mm,grid_y_mm,template\n"
                    ",,,table,0,0,on_table\n"  # a hole first in the plan: still seated after the contacts
                    "215,40,-60,block,,,\n"
                    "170,-130,-80,table,,,\n"
                    "240,60,-60,block,,,\n"
                    ",,,table,40,16,on_table\n"
                    ",,,block,24,8,on_block\n")
    result = run("swiftpro", "collect", str(plan), "--out", str(folder / "data"), "--ns", "/scene", "--window", "0.3",
                 "--seat-service", "/scene/swiftpro_scene/seat", timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    data = read_csv(folder / "data" / "poses.csv")
    assert int(data.is_contact.sum()) == 3 and int(data.is_hole.sum()) == 3
    # Each contact where the true tool gave the cup's spring travel; each hole where the tip sits in it.
    scene, errors, truth = Scene(), drawn(7), perturbed_geometry(7)
    tool = errors.tool_points(truth, errors.joint_from_reading(data.angles_deg))
    heights = [scene.height_above_surface(p) for p in tool[data.is_contact]]
    assert heights == pytest.approx([-scene.spring_travel_mm] * 3, abs=0.3)
    holes = np.vstack([scene.hole(t, g[None]) for t, g in zip(np.array(data.template)[data.is_hole],
                                                               data.grid_mm[data.is_hole])])
    assert np.linalg.norm(tool[data.is_hole] - holes, axis=1).max() < 0.3  # the 12-bit readings' step
    state = json.loads(run("swiftpro", "state", "--json", "--ns", "/scene").stdout)
    assert state["attached"]  # the motors are on again


def test_collect_asks_for_each_hole_by_hand_and_takes_the_angles_once_held_still(scene_arm):
    import queue
    import threading

    from helpers.ros import call_idempotent, ros_node, spin_until
    from swiftpro_msgs.srv import SeatTip
    from swiftpro_ros.sim.scene import Scene

    folder = scene_arm
    plan = folder / "by_hand.csv"
    plan.write_text("surface,grid_x_mm,grid_y_mm,template\ntable,8,8,on_table\nblock,16,0,on_block\n")
    collect = subprocess.Popen([str(BIN / "swiftpro"), "collect", str(plan), "--out", str(folder / "by_hand"), "--ns",
                                "/scene", "--window", "0.3"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in collect.stdout], daemon=True).start()

    def next_prompt(words: str = "seat the tip in") -> str:
        while True:
            line = lines.get(timeout=60)  # a prompt comes, or the test fails (queue.Empty)
            if words in line:
                return line
    try:
        next_prompt("Enter releases its motors")  # asked before they go: someone must hold the arm
        collect.stdin.write("\n")
        collect.stdin.flush()
        with ros_node("the_users_hand") as (node, executor):
            hand = node.create_client(SeatTip, "/scene/swiftpro_scene/seat")
            spin_until(executor, hand.service_is_ready, 20.0, "the simulator's hand")
            for template, grid in (("on_table", (8.0, 8.0)), ("on_block", (16.0, 0.0))):
                prompt = next_prompt()
                assert template in prompt and "press Enter" in prompt
                seated = call_idempotent(executor, hand, SeatTip.Request(placement=template, grid_x_mm=grid[0],
                                                                         grid_y_mm=grid[1]), 20.0, "seat")
                assert seated.success, seated.message
                collect.stdin.write("\n")
                collect.stdin.flush()
        assert collect.wait(timeout=60) == 0, collect.stderr.read()
    finally:
        if collect.poll() is None:
            collect.kill()
    data = read_csv(folder / "by_hand" / "poses.csv")
    assert list(data.template) == ["on_table", "on_block"] and data.is_hole.all()
    errors, truth, scene = drawn(7), perturbed_geometry(7), Scene()
    tool = errors.tool_points(truth, errors.joint_from_reading(data.angles_deg))
    holes = np.vstack([scene.hole("on_table", np.array([[8.0, 8.0]])), scene.hole("on_block", np.array([[16.0, 0.0]]))])
    assert np.linalg.norm(tool - holes, axis=1).max() < 0.3


def test_holes_without_a_terminal_to_press_enter_in_fail_in_one_line_and_the_motors_come_back(scene_arm):
    import json

    folder = scene_arm
    plan = folder / "no_tty.csv"
    plan.write_text("surface,grid_x_mm,grid_y_mm,template\ntable,8,8,on_table\n")
    result = subprocess.run([str(BIN / "swiftpro"), "collect", str(plan), "--out", str(folder / "no_tty"), "--ns",
                             "/scene"], stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "the input is closed" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (folder / "no_tty" / "poses.csv").exists()  # nothing recorded where nobody seated the tip
    assert json.loads(run("swiftpro", "state", "--json", "--ns", "/scene").stdout)["attached"]
