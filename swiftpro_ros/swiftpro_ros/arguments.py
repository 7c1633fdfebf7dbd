"""Command lines of the executables: their own options, then ROS's after ``--ros-args``."""
from __future__ import annotations

import sys


def split_ros_args(argv: list[str] | None = None) -> tuple[list[str], list[str]]:
    """(ours, ROS's): only what follows ``--ros-args`` is ROS's, so an unknown option before it is
    an error of ours (a typo such as ``--perturbb 7`` must not pass silently)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    split = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    return argv[:split], argv[split:]
