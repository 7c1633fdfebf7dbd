"""Child processes that are always stopped: on normal exit, on failure and on Ctrl-C; SIGTERM taken as Ctrl-C."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Sequence
from types import TracebackType


def stop_like_ctrl_c(signum: int, frame: object) -> None:
    """A SIGTERM handler: the process ends as on Ctrl-C, through its ``except KeyboardInterrupt``."""
    # Raise, do not set an Event: Event.set() takes a lock that the interrupted main thread may
    # hold (inside Event.wait), and then never returns; that hung a SIGTERM'd simulator now and then.
    raise KeyboardInterrupt


class ChildProcesses:
    """Start helper processes; leaving the ``with`` block stops every one still running."""

    def __init__(self, stop_timeout_s: float = 5.0) -> None:
        self._children: list[subprocess.Popen[str]] = []
        self._stop_timeout_s = stop_timeout_s

    def start(self, argv: Sequence[str], **popen_kwargs) -> subprocess.Popen[str]:
        popen_kwargs.setdefault("text", True)
        # Own process group, so a stop reaches the child's children too.
        child = subprocess.Popen(list(argv), start_new_session=True, **popen_kwargs)
        self._children.append(child)
        return child

    def stop_all(self) -> None:
        for child in self._children:
            if child.poll() is None:
                _signal_group(child, signal.SIGINT)
        for child in self._children:
            try:
                child.wait(timeout=self._stop_timeout_s)
            except subprocess.TimeoutExpired:
                _signal_group(child, signal.SIGKILL)
                child.wait(timeout=self._stop_timeout_s)
        self._children.clear()

    def __enter__(self) -> ChildProcesses:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop_all()


def _signal_group(child: subprocess.Popen[str], sig: signal.Signals) -> None:
    try:
        os.killpg(child.pid, sig)
    except ProcessLookupError:
        pass


def python_module(module: str, *args: str) -> list[str]:
    """argv that runs ``python -m module args`` with this interpreter."""
    return [sys.executable, "-m", module, *args]
