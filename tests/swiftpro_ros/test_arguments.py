"""Executables' command lines: only what follows --ros-args is ROS's; a typo before it is an error."""
import subprocess
import sys
from pathlib import Path

from swiftpro_ros.arguments import split_ros_args


def test_only_what_follows_ros_args_is_rosses():
    assert split_ros_args(["--count", "3", "--ros-args", "-r", "__ns:=/a"]) == (["--count", "3"],
                                                                                 ["--ros-args", "-r", "__ns:=/a"])
    assert split_ros_args(["--countt", "3"]) == (["--countt", "3"], [])


def test_a_typo_in_swiftpro_echo_is_an_error_not_a_ros_argument():
    result = subprocess.run([str(Path(sys.executable).parent / "swiftpro_echo"), "--countt", "3"],
                            capture_output=True, text=True, timeout=30)
    assert result.returncode == 2 and "unrecognized arguments: --countt" in result.stderr
    assert "Traceback" not in result.stderr
