"""Two simulated arms on one graph, each in its namespace with its own simulator, tracker, driver and
calibration node: both move at once, their models and diagnostics are told apart, and each collects
and calibrates on its own."""
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers.ros import Inbox, ros_node, spin_until
from helpers.waiting import wait_for
from swiftpro_calibration.data import read_csv
from swiftpro_ros.kinematics.joints import JOINT_NAMES
from swiftpro_ros.processes import ChildProcesses

BIN = Path(sys.executable).parent
ARMS = {"arm1": (3, (200.0, 60.0, 100.0)), "arm2": (4, (170.0, -80.0, 130.0))}  # seed, a target (mm)


def run(*argv: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / argv[0]), *argv[1:]], capture_output=True, text=True, timeout=timeout)


def start(children: ChildProcesses, folder: Path, name: str, *argv: str) -> subprocess.Popen:
    log = (folder / f"{name}.log").open("w")  # a pipe nobody reads would fill and block the process
    return children.start([str(BIN / argv[0]), *argv[1:]], stdout=log, stderr=log)


@pytest.fixture(scope="module")
def two_arms(tmp_path_factory):
    folder = tmp_path_factory.mktemp("two_arms")
    with ChildProcesses() as children:
        processes = []
        for arm, (seed, _) in ARMS.items():
            ns = ["--ros-args", "-r", f"__ns:=/{arm}"]
            start(children, folder, f"{arm}_sim", "swiftpro_sim", "--perturb", str(seed), "--tracker", "--time-scale",
                  "10", "--link", str(folder / f"{arm}.tty"), "--seed", str(seed), *ns)
            wait_for(lambda arm=arm: (folder / f"{arm}.tty").exists(), 30.0, f"{arm}'s simulator")
            processes.append(start(children, folder, f"{arm}_bringup", "swiftpro_bringup", *ns, "-p",
                                   f"port:={folder / f'{arm}.tty'}", "-p", f"frame_prefix:={arm}_"))
            start(children, folder, f"{arm}_calibration", "swiftpro_calibration_node", *ns,
                  "-p", f"output:={folder / f'{arm}.yaml'}")
        for arm in ARMS:
            ready = run("swiftpro", "state", "--ns", f"/{arm}", "--timeout", "30")
            assert ready.returncode == 0, ready.stderr + (folder / f"{arm}_bringup.log").read_text()[-2000:]
        yield folder
        for process, arm in zip(processes, ARMS):
            assert process.poll() is None, (folder / f"{arm}_bringup.log").read_text()[-2000:]
        children.stop_all()


def both_at_once(*commands: list[str], timeout: float = 180.0) -> list[tuple[int, str, str]]:
    running = [subprocess.Popen([str(BIN / c[0]), *c[1:]], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
               for c in commands]
    try:
        outputs = [p.communicate(timeout=timeout) for p in running]
        return [(p.returncode, out, err) for p, (out, err) in zip(running, outputs)]
    finally:
        for p in running:
            if p.poll() is None:
                p.kill()


def test_both_arms_move_at_once_each_to_its_own_target(two_arms):
    results = both_at_once(*(["swiftpro", "move", *(str(v) for v in target), "--ns", f"/{arm}"]
                             for arm, (_, target) in ARMS.items()))
    for (code, out, err), (arm, (_, target)) in zip(results, ARMS.items()):
        assert code == 0, (arm, err)
        reached = [float(part.split("=")[1]) for part in out.split()[1:4]]
        assert reached == pytest.approx(target, abs=1.0), arm
        state = json.loads(run("swiftpro", "state", "--json", "--ns", f"/{arm}").stdout)
        assert [state["x_mm"], state["y_mm"], state["z_mm"]] == pytest.approx(target, abs=1.0), arm


def test_models_joint_states_and_diagnostics_tell_the_arms_apart(two_arms):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with ros_node("two_arms_listener") as (node, executor):
        joints = {arm: Inbox(node, JointState, f"/{arm}/joint_states") for arm in ARMS}
        models = {arm: Inbox(node, String, f"/{arm}/robot_description", latched) for arm in ARMS}
        diagnostics = Inbox(node, DiagnosticArray, "/diagnostics")
        names = lambda: {s.name for msg in diagnostics.messages for s in msg.status}  # noqa: E731
        spin_until(executor, lambda: all(j.messages for j in joints.values())
                   and all(m.messages for m in models.values()) and len(names()) >= 2,
                   20.0, "both arms' joint states, models and diagnostics")
        for arm in ARMS:
            assert list(joints[arm].last.name) == [f"{arm}_{name}" for name in JOINT_NAMES]
            links = set(re.findall(r'<link name="([^"]+)"', models[arm].last.data))
            assert links and all(link.startswith(f"{arm}_") for link in links)
        assert {"arm1/swiftpro_driver: serial link", "arm2/swiftpro_driver: serial link"} <= names()
        ports = {s.name: s.hardware_id for msg in diagnostics.messages for s in msg.status}
        assert ports["arm1/swiftpro_driver: serial link"] != ports["arm2/swiftpro_driver: serial link"]
        # The joint states are the arm's own: the two arms stand in different poses.
        assert not np.allclose(joints["arm1"].last.position, joints["arm2"].last.position, atol=1e-3)


def test_graph_of_one_namespace_lists_only_that_arm(two_arms):
    result = run("swiftpro", "graph", "--ns", "/arm2")
    assert result.returncode == 0
    assert "/arm2/swiftpro_driver/move_to" in result.stdout and "/arm2/tracker/point" in result.stdout
    assert "/arm1/" not in result.stdout


def test_each_arm_collects_its_plan_and_calibrates_through_its_own_node(two_arms):
    folder = two_arms
    plan = folder / "plan.csv"
    assert run("swiftpro_calibrate", "plan", "--count", "24", "--seed", "5", "--out", str(plan)).returncode == 0
    results = both_at_once(*(["swiftpro", "collect", str(plan), "--out", str(folder / f"{arm}_data"),
                              "--window", "0.3", "--ns", f"/{arm}"] for arm in ARMS))
    for (code, _, err), arm in zip(results, ARMS):
        assert code == 0, (arm, err)
    first, second = (read_csv(folder / f"{arm}_data" / "poses.csv") for arm in ARMS)
    assert len(first) == len(second) == 24
    # Each folder holds its own arm's tracker: two different arms measure differently at one plan.
    assert np.abs(first.points_mm - second.points_mm).max() > 0.5
    for arm in ARMS:
        result = run("swiftpro", "calibrate", str(folder / f"{arm}_data"), "--ns", f"/{arm}", timeout=300)
        assert result.returncode == 0, (arm, result.stderr)
        assert "the driver now uses it" in result.stdout
        used = run("swiftpro", "param", "get", "swiftpro_driver", "calibration_file", "--ns", f"/{arm}")
        assert used.stdout.strip() == str(folder / f"{arm}.yaml")


def test_a_frame_prefix_that_is_no_name_is_refused_in_one_line(tmp_path):
    result = run("swiftpro_bringup", "--ros-args", "-p", f"port:={tmp_path / 'none'}", "-p", "frame_prefix:=arm 1",
                 timeout=60)
    assert result.returncode == 2 and "frame_prefix" in result.stderr and "Traceback" not in result.stderr
