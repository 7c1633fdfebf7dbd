"""Child processes that are always stopped: on normal exit, on failure and on Ctrl-C; SIGTERM taken as Ctrl-C."""
from __future__ import annotations

import faulthandler
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from types import TracebackType

_pending: list[int] = []  # signals taken while held and not raised yet (a list: appending takes no lock)
_held: list[bool] = []  # non-empty inside signals_held()


def stop_like_ctrl_c(signum: int, frame: object) -> None:
    """A SIGINT/SIGTERM handler: the process ends as on Ctrl-C, through its ``except KeyboardInterrupt``
    (inside ``signals_held()``, at the next ``interruption_point()``)."""
    # Raise, do not set an Event: Event.set() takes a lock that the interrupted main thread may
    # hold (inside Event.wait), and then never returns; that hung a SIGTERM'd simulator now and then.
    if _held:
        _pending.append(signum)
        return
    raise KeyboardInterrupt


@contextmanager
def signals_held(raise_at_end: bool = False) -> Iterator[None]:
    """Inside, a signal taken by ``stop_like_ctrl_c`` is raised only at an ``interruption_point()``
    (and, with ``raise_at_end``, when the block ends)."""
    # A KeyboardInterrupt raised anywhere may leave a library half-way through (rclpy's executor
    # and futures between a lock and its release); a client that then shuts rclpy down can hang.
    _held.append(True)
    try:
        yield
    finally:
        _held.pop()
        taken = bool(_pending) and not _held
        if not _held:
            _pending.clear()
    if taken and raise_at_end:
        raise KeyboardInterrupt


def interruption_point() -> None:
    """Raise ``KeyboardInterrupt`` if a signal was taken while held and not raised yet."""
    if _pending:
        _pending.clear()
        raise KeyboardInterrupt


SHUTDOWN_WITHIN_S = 10.0  # a process's last teardown (the ROS 2 middleware's) may take this long
HELD_GRACE_S = 2.0  # after that, how long the interpreter may stay held before the hard end


@contextmanager
def ending_within(who: str, code: int = 0, seconds: float = SHUTDOWN_WITHIN_S) -> Iterator[None]:
    """A process's last teardown: if it has not returned within ``seconds``, the process says so
    on stderr and exits with ``code`` all the same. Should the teardown hold the interpreter (no
    Python thread can run), faulthandler's watchdog ends it ``HELD_GRACE_S`` later: its stacks on
    stderr under "Timeout", exit code 1."""
    # Seen once in some hundred signalled ends: the DDS participant's teardown inside rclpy's
    # destroy_node never returned. Whoever pressed Ctrl-C expects the process to end. Seen once
    # in some thousand: that call held the GIL as it hung (rclpy's C++ node destruction does not
    # release it), so the Timer below never ran; faulthandler's watchdog is a C thread that needs
    # no GIL, and its exit code is fixed at 1.
    timer = threading.Timer(seconds, _give_up, args=(who, code, seconds))
    timer.daemon = True
    timer.start()
    hard_end = _stderr_fileno() is not None
    if hard_end:
        faulthandler.dump_traceback_later(seconds + HELD_GRACE_S, exit=True, file=sys.stderr)
    try:
        yield
    finally:
        timer.cancel()
        if hard_end:
            faulthandler.cancel_dump_traceback_later()


def _stderr_fileno() -> int | None:
    """The file descriptor under ``sys.stderr``, if it has one (not so under pytest's capture)."""
    try:
        return sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        return None


def _give_up(who: str, code: int, seconds: float) -> None:
    sys.stderr.write(f"{who}: the ROS 2 shutdown did not end within {seconds:g} s (its middleware hung); exiting\n")
    sys.stderr.flush()
    os._exit(code)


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

    def stop(self, *children: subprocess.Popen[str]) -> None:
        """Ctrl-C to each (its process group), then SIGKILL to one not gone within the timeout."""
        for child in children:
            if child.poll() is None:
                _signal_group(child, signal.SIGINT)
        for child in children:
            try:
                child.wait(timeout=self._stop_timeout_s)
            except subprocess.TimeoutExpired:
                _signal_group(child, signal.SIGKILL)
                child.wait(timeout=self._stop_timeout_s)
            if child in self._children:
                self._children.remove(child)

    def stop_all(self) -> None:
        self.stop(*self._children)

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
