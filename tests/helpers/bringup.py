"""`swiftpro_bringup` in its own process for a test, on a simulated arm's pty; always ended."""
from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

BRINGUP = [sys.executable, "-m", "swiftpro_ros.nodes.bringup"]


@contextmanager
def bringup(port: Path | str, log: Path, *parameters: str) -> Iterator[subprocess.Popen]:
    """The process, its output in ``log``; ``parameters`` as ``name:=value``."""
    args = [*BRINGUP, "--ros-args", "-p", f"port:={port}"]
    for parameter in parameters:
        args += ["-p", parameter]
    with open(log, "w") as out:
        process = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, text=True)
        try:
            yield process
        finally:
            process.terminate()
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()


def wait_first_state(node, executor, timeout_s: float = 30.0) -> None:
    """Until the driver's state node has published (the driver has started up)."""
    from helpers.ros import Inbox, spin_until
    from swiftpro_msgs.msg import SwiftproState

    states = Inbox(node, SwiftproState, "SwiftproState_topic")
    spin_until(executor, lambda: states.messages, timeout_s, "the driver's first state")
