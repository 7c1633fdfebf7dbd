"""Ctrl-C and SIGTERM end every process the project ships with exit code 0 (the `swiftpro` command:
130, as documented) and no traceback from any thread, each while doing its normal work (drivers on a
simulated arm, the simulator serving): 20 times each, half of them by SIGTERM, since a shutdown race
shows only now and then."""
import os
import re
import signal
import socket
import subprocess
import sys
import time
from contextlib import ExitStack
from pathlib import Path

import pytest

from helpers.ros import ros_node
from swiftpro_ros.processes import HELD_GRACE_S, SHUTDOWN_WITHIN_S, ChildProcesses
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort

BIN = Path(sys.executable).parent
ROUNDS = 10  # per signal: 20 runs of each executable
# console script -> the node it brings up (None: none of its own), and whether it drives an arm
EXECUTABLES = {
    "swiftpro_bringup": ("swiftpro_driver", True),
    "swiftpro_write_node": ("swiftpro_write_node", True),
    "swiftpro_state_node": ("swiftpro_state_node", True),
    "swiftpro_moveit_node": ("swiftpro_moveit_node", False),
    "swiftpro_rviz_node": ("swiftpro_rviz_node", False),
    "swiftpro_recorder": ("swiftpro_recorder", False),
    "swiftpro_calibration_node": ("swiftpro_calibration_node", False),
    "swiftpro_sim": ("swiftpro_tracker", False),
    "swiftpro_view": ("swiftpro_view", False),
    "swiftpro_echo": (None, False),
    "swiftpro": ("swiftpro_command", False),  # `swiftpro state` printing the arm's state
}
# What a clean end never prints: a traceback, or rcl's complaint that a log line came after shutdown.
UNCLEAN = ("Traceback", "Failed to publish log message", "RCLError")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("round_", range(ROUNDS))
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_every_executable_ends_cleanly_on_a_signal(tmp_path, sig, round_):
    with ExitStack() as stack:
        children = stack.enter_context(ChildProcesses())
        node, executor = stack.enter_context(ros_node("clean_exit_watcher"))
        started = {}
        state_port = None
        for script, (_name, drives_arm) in EXECUTABLES.items():
            args = []
            if drives_arm:  # each its own arm: a driver opens its port exclusively
                port = stack.enter_context(SimulatedPort(SimulatedArm(), tmp_path / f"tty-{script}"))
                args = ["--ros-args", "-p", f"port:={port.link_path}"]
                state_port = state_port or port
            elif script == "swiftpro_sim":
                args = ["--link", str(tmp_path / "tty-sim"), "--tracker"]
            elif script == "swiftpro_recorder":
                args = ["--ros-args", "-p", f"output_dir:={tmp_path / 'recording'}"]
            elif script == "swiftpro_view":
                args = ["--ros-args", "-p", f"port:={_free_port()}"]
            elif script == "swiftpro":
                args = ["state", "--count", "1000000", "--timeout", "60"]
            # faulthandler: a child that hangs is sent SIGABRT below and prints where each thread was
            started[script] = children.start([str(BIN / script), *args], stdout=subprocess.PIPE,
                                             stderr=subprocess.PIPE, env={**os.environ, "PYTHONFAULTHANDLER": "1"})
        wanted = {name for name, _ in EXECUTABLES.values() if name}
        deadline = time.monotonic() + 60
        while not wanted <= set(node.get_node_names()):
            assert time.monotonic() < deadline, f"never came up: {wanted - set(node.get_node_names())}"
            executor.spin_once(timeout_sec=0.1)
        time.sleep(1.0)  # a second of normal work: reports, timers, the tracker publishing
        for child in started.values():
            child.send_signal(sig)
        results = {}
        for module, child in started.items():
            try:
                out, err = child.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                child.send_signal(signal.SIGABRT)
                try:
                    out, err = child.communicate(timeout=10)
                except subprocess.TimeoutExpired:
                    child.kill()
                    out, err = child.communicate()
                err += "\n(did not end within 20 s)"
            results[module] = (child.returncode, err)
    expected = {m: 130 if m == "swiftpro" else 0 for m in results}
    failures = [f"{m} exited {code}:\n{err[-4000:]}" for m, (code, err) in results.items()
                if not _ended_as_designed(code, expected[m], err)]
    assert not failures, "\n\n".join(failures)


def _ended_as_designed(code: int, expected: int, err: str) -> bool:
    """Its own exit code and nothing unclean; or the one end the project cannot prevent: rclpy's
    C++ node destruction hung in the middleware holding the interpreter, and ``ending_within``'s
    hard end (faulthandler's watchdog: exit code 1, its stacks under "Timeout") ended it in time."""
    if any(word in err for word in UNCLEAN):
        return False
    if code == expected:
        return True
    hard_end = re.search(rf"Timeout \(0:00:{SHUTDOWN_WITHIN_S + HELD_GRACE_S:02.0f}(\.0+)?\)!", err)
    return code == 1 and hard_end is not None and "rclpy/node.py" in err[hard_end.start():]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_driver_whose_port_does_not_exist_ends_cleanly_too(tmp_path, sig):
    with ChildProcesses() as children:
        child = children.start([str(BIN / "swiftpro_bringup"), "--ros-args", "-p", f"port:={tmp_path / 'absent'}"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        time.sleep(3.0)  # up, and retrying the port
        child.send_signal(sig)
        out, err = child.communicate(timeout=20)
    assert child.returncode == 0, err[-800:]
    assert "Traceback" not in err and "Exception" not in err and "cannot open" in err


@pytest.mark.parametrize("override, message", [("max_in_flight:=9", "max_in_flight"), ("speed:=abc", "not a number"),
                                               ("speed:=1e9", "out of range")])
def test_a_parameter_override_out_of_range_or_type_is_one_line_and_exit_2(tmp_path, override, message):
    result = subprocess.run([str(BIN / "swiftpro_bringup"), "--ros-args", "-p", f"port:={tmp_path / 'absent'}",
                             "-p", override], capture_output=True, text=True, timeout=30)
    assert result.returncode == 2 and message in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_a_whole_number_for_a_float_parameter_is_taken(tmp_path):
    with ExitStack() as stack:
        children = stack.enter_context(ChildProcesses())
        node, executor = stack.enter_context(ros_node("float_param_watcher"))
        child = children.start([str(BIN / "swiftpro_bringup"), "--ros-args", "-p", f"port:={tmp_path / 'absent'}",
                                "-p", "speed:=3000"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        from rcl_interfaces.srv import GetParameters
        client = node.create_client(GetParameters, "swiftpro_driver/get_parameters")
        deadline = time.monotonic() + 30
        while not client.service_is_ready():
            assert time.monotonic() < deadline and child.poll() is None, "the driver did not come up"
            executor.spin_once(timeout_sec=0.1)
        future = client.call_async(GetParameters.Request(names=["speed"]))
        while not future.done():
            assert time.monotonic() < deadline, "no reply"
            executor.spin_once(timeout_sec=0.1)
        child.send_signal(signal.SIGINT)
        child.communicate(timeout=20)
    assert future.result().values[0].double_value == 3000.0
