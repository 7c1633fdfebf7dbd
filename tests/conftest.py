"""Test-wide set-up: every test run gets its own DDS domain, discovery stays on this machine."""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from helpers.domain import dds_domain  # noqa: E402 - the path above first

# Set before any rclpy import (in this process and in every child it starts), so parallel runs and
# other ROS traffic on the machine never meet these tests; a domain the user exported is kept.
os.environ["ROS_DOMAIN_ID"] = dds_domain(os.environ, os.getpid())
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("PYTHONUNBUFFERED", "1")

# The tiers (`-m unit` is `make check`'s): e2e by name (whole sessions, the firmware itself, every
# executable); ros where a test module speaks ROS; sim where it serves a port or starts processes;
# unit for the rest, the pure core's.
E2E_MODULES = {"test_demo.py", "test_demo_tracker_free.py", "test_demo_camera.py", "test_clean_exit.py",
               "test_colcon_workspace.py", "test_soak.py", "test_differential.py", "test_emulated.py",
               "test_on_the_firmware_itself.py", "test_sdk_examples.py", "test_two_arms.py", "test_executables.py",
               "test_launch_files.py"}
ROS_WORDS = ("rclpy", "helpers.ros", "helpers.bringup", "swiftpro_ros.nodes", "swiftpro_msgs", "swiftpro_ros.command")
SIM_WORDS = ("SimulatedPort", "ScriptedPort", "SerialLink", "EmulatedPort", "subprocess", "ChildProcesses", "pty")
_tiers: dict[str, str] = {}


def tier_of(path: Path) -> str:
    if str(path) not in _tiers:
        source = path.read_text()
        _tiers[str(path)] = ("e2e" if path.name in E2E_MODULES else "ros" if any(w in source for w in ROS_WORDS)
                             else "sim" if any(w in source for w in SIM_WORDS) else "unit")
    return _tiers[str(path)]


def pytest_collection_modifyitems(config, items) -> None:
    import pytest

    for item in items:
        item.add_marker(getattr(pytest.mark, tier_of(Path(item.fspath))))
