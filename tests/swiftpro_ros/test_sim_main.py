"""`swiftpro_sim` as a user runs it: a separate process, a pty behind a symlink, a tracker over DDS."""
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from helpers.ros import ros_node, spin_until
from helpers.sdk_client import SdkClient
from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.processes import HELD_GRACE_S, SHUTDOWN_WITHIN_S
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import drawn

SIM = [sys.executable, "-m", "swiftpro_ros.sim_main"]


def start_sim(*args: str) -> subprocess.Popen:
    process = subprocess.Popen([*SIM, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    assert "serving a simulated Swift Pro" in line, line + process.stderr.read()
    return process


def stop_sim(process: subprocess.Popen) -> int:
    process.send_signal(signal.SIGINT)
    try:
        # Its threads are joined 2 s each at most, and a loaded machine (two cores, other test
        # processes) has been seen to need more than 10 s in all: the bound is the teardown's.
        return process.wait(timeout=SHUTDOWN_WITHIN_S + HELD_GRACE_S + 5.0)
    finally:
        if process.poll() is None:
            process.kill()


def test_perturb_7_serves_a_believable_arm_and_its_tracker_sees_the_true_tool(tmp_path):
    from geometry_msgs.msg import PointStamped

    link, truth = tmp_path / "ttySwiftPro", tmp_path / "truth.yaml"
    sim = start_sim("--perturb", "7", "--link", str(link), "--write-truth", str(truth), "--tracker",
                    "--tracker-noise", "0.0")
    try:
        assert np.array_equal(Geometry.load(truth).values, perturbed_geometry(7).values)
        with SdkClient(str(link)) as sdk:
            assert sdk.send("P2201") == ["ok", "VSwiftPro"]
            sdk.send("G0 X280 Y100 Z150 F6000", timeout=10)
            sdk.send("G2203", timeout=10)
            angles = [float(t[1:]) for t in sdk.send("P2200")[1:]]
        points = []
        with ros_node("tracker_listener") as (node, executor):
            node.create_subscription(PointStamped, "tracker/point", points.append, 10)
            spin_until(executor, lambda: len(points) >= 3, 30.0, "tracker/point messages")
        measured_mm = np.array([points[-1].point.x, points[-1].point.y, points[-1].point.z]) * 1000.0
        assert points[-1].header.frame_id == "tracker"
        # P2200 has 2 decimals of 12-bit encoder angles: the model from them is within a few tenths.
        # --perturb gives the arm its unmodelled errors too (encoders, compliance, tilt): the
        # tracker sees the tool where they put it, a millimetre from the rigid geometry's point.
        errors = drawn(7)
        truly = errors.tool_points(perturbed_geometry(7), errors.joint_from_reading(np.array(angles)))[0]
        assert measured_mm == pytest.approx(truly, abs=0.3)
        assert np.linalg.norm(measured_mm - vector_loop.tool_point(perturbed_geometry(7), *angles)[0]) > 0.3
        assert np.linalg.norm(measured_mm - [280, 100, 150]) > 0.7  # not where the firmware thinks
    finally:
        code = stop_sim(sim)
    assert code == 0
    assert not link.exists()


def test_firmware_4_is_served_when_asked_for(tmp_path):
    link = tmp_path / "ttySwiftPro"
    sim = start_sim("--firmware", "4.10.0", "--link", str(link))
    try:
        with SdkClient(str(link)) as sdk:
            assert sdk.send("P2203") == ["ok", "V4.10.0"]
            assert "@1" in sdk.reports and "device name : SwiftPro" in sdk.other_lines
    finally:
        assert stop_sim(sim) == 0


@pytest.mark.parametrize("args, message", [
    (["--firmware", "5.0"], "unknown firmware '5.0'"),
    (["--garble", "2"], "--garble is a probability"),
    (["--geometry", "/nonexistent.yaml"], "cannot read geometry file"),
    (["--time-scale", "0"], "--time-scale must be positive"),
    (["--perturbb", "7"], "unrecognized arguments: --perturbb"),  # a typo is no ROS argument
    (["--link", "/missing/dir/tty"], "no folder /missing/dir"),
    (["--unmodelled", "sag"], "unknown error(s) sag"),
    (["--emulate", "--garble", "0.1", "--line-timing", "--reply-delay", "1"],
     "--line-timing, --reply-delay: the simulator's own"),
    (["--image", "x.hex"], "--image is the emulated board's: add --emulate"),
])
def test_bad_arguments_exit_2_with_a_clear_message(args, message):
    result = subprocess.run([*SIM, *args], capture_output=True, text=True, timeout=30)
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_sim_exits_cleanly_on_sigterm(tmp_path):
    sim = start_sim("--link", str(tmp_path / "tty"))
    try:
        with SdkClient(str(tmp_path / "tty")) as sdk:  # serving: it answers
            assert sdk.send("P2201") == ["ok", "VSwiftPro"]
    except BaseException:
        sim.kill()  # never leave a simulator behind a failed test
        raise
    sim.terminate()
    try:
        code = sim.wait(timeout=30)
    except subprocess.TimeoutExpired:
        sim.kill()
        raise AssertionError("swiftpro_sim did not stop within 30 s of SIGTERM: " + sim.stderr.read()) from None
    assert code == 0
    assert not (tmp_path / "tty").exists()


def test_sigterm_handler_raises_rather_than_taking_a_lock():
    # A handler that set a threading.Event could deadlock on the lock the interrupted main thread
    # held inside Event.wait (it hung a SIGTERM'd simulator now and then); raising cannot.
    from swiftpro_ros import sim_main
    from swiftpro_ros.processes import stop_like_ctrl_c

    assert sim_main.stop_like_ctrl_c is stop_like_ctrl_c  # the one the simulator installs
    with pytest.raises(KeyboardInterrupt):
        stop_like_ctrl_c(signal.SIGTERM, None)


def test_emulate_says_in_one_line_what_it_lacks(tmp_path):
    env = {**os.environ, "SWIFTPRO_FIRMWARE_DIR": str(tmp_path / "none"), "SWIFTPRO_BOARD_LIB": str(tmp_path / "x.so")}
    result = subprocess.run([*SIM, "--emulate"], capture_output=True, text=True, timeout=30, env=env)
    assert result.returncode == 2
    assert "--emulate: no emulated board library" in result.stderr and "simavr" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
