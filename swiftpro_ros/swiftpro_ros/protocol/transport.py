"""The serial link's transport: the one owner of the arm's port, feeding the protocol machine.

Three threads under one lock, and nothing that decides: the reader hands each line to the machine
(``machine.py``) with the time, the writer writes what the machine lets go, the watcher gives it
the time passing and reopens a lost port every ``retry_period_s``. Commands are sent from any
thread; a command that may go at once is written by its sender (the topic-to-serial latency is
mostly thread wake-ups). What the machine's events say is done here: waiters woken, report
callbacks, the connect hooks after every (re)connection and board restart. (The shape of pyserial's
``serial.threaded``: the protocol apart from the reader thread.)
"""
from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import serial

from swiftpro_ros.protocol.dialects import Dialect
from swiftpro_ros.protocol.machine import (
    DEFAULT_TIMEOUT_S,
    MAX_ATTEMPTS,
    PROBE_AFTER_S,
    BoardRestarted,
    Ended,
    Event,
    LinkMachine,
    LinkStats,
    ReportArrived,
)
from swiftpro_ros.protocol.messages import Reply, Report, make_command
from swiftpro_ros.protocol.pending import CommandError, Outcome, PendingCommand
from swiftpro_ros.protocol.reply_slots import FILLER_CODE, FILLER_PARAMS, OutOfStep, ReplySlots, bring_in_step

log = logging.getLogger("swiftpro_ros.link")
START_TIMEOUT_S = 15.0  # a freshly reset board answers within about 2 s (3.2.0: bootloader, swift_init)
NO_ANSWER_SAID_EVERY_S = 5.0  # a board that does not answer is said this often: nobody waits unheard
WATCH_PERIOD_S = 0.02  # the machine's clock ticks this often (timeouts, probes, backoffs)
FILLER_PACE_S = 0.004  # between fillers: each line a pass of 4.x's main loop, well within its 128 bytes
FILLER_ANSWER_S = 0.3  # at rest, a filler in step is answered within a few ms
HOLD_PASS_S = 2.0  # the pass after a feed hold prints its 20 slots (some 40 lines) well within this

__all__ = ["SerialLink", "open_port"]

Opener = Callable[[], "serial.SerialBase"]


def open_port(port: str, baud: int) -> serial.SerialBase:
    """A pyserial port (a device path or any pyserial URL), taken exclusively where possible."""
    if "://" in port:
        return serial.serial_for_url(port, baudrate=baud, timeout=0.05, write_timeout=2.0)
    return serial.Serial(port, baudrate=baud, timeout=0.05, write_timeout=2.0, exclusive=True)


@dataclass(frozen=True)
class SlotsInStep:
    """What bringing 4.x's reply slots back in step found."""

    vanished: int  # lines whose replies had gone into slots not printed until the pointer came round
    # Lines sent without an id whose reply never came, once every reply the firmware held was
    # printed: each line was lost on the way, or its reply was.
    unanswered: int


class SerialLink:
    """Owns the port; thread-safe; start with ``open()``, end with ``close()``."""

    def __init__(self, port: str, baud: int = 115200, max_in_flight: int = 2,
                 retry_period_s: float = 1.0, opener: Opener | None = None,
                 max_attempts: int = MAX_ATTEMPTS, probe_after_s: float = PROBE_AFTER_S) -> None:
        self.machine = LinkMachine(port, max_in_flight, max_attempts, probe_after_s)
        self.port, self.baud = port, baud
        self.retry_period_s = retry_period_s
        self._opener = opener or (lambda: open_port(port, baud))
        self._serial: serial.SerialBase | None = None
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)  # the machine took a line or the time: look again
        self._stop = threading.Event()
        self._connected = threading.Event()
        self._threads: list[threading.Thread] = []
        self._report_callbacks: list[Callable[[Report], None]] = []
        self._connection_callbacks: list[Callable[[bool, str], None]] = []
        self._connect_hooks: list[Callable[[], None]] = []
        self._hooks_running = 0
        self._hook_threads: list[threading.Thread] = []

    @property
    def stats(self) -> LinkStats:
        return self.machine.stats

    @property
    def dialect(self) -> Dialect:
        return self.machine.dialect

    @property
    def max_in_flight(self) -> int:
        return self.machine.max_in_flight

    @property
    def reply_slots(self) -> ReplySlots:
        return self.machine.reply_slots

    # ---- callbacks ----
    def on_report(self, callback: Callable[[Report], None]) -> None:
        self._report_callbacks.append(callback)

    def on_connection_change(self, callback: Callable[[bool, str], None]) -> None:
        """``callback(connected, message)`` when the port is lost or comes back."""
        self._connection_callbacks.append(callback)

    def on_connect(self, hook: Callable[[], None]) -> None:
        """Run after every (re)connection and board restart, e.g. to restore report settings; at
        once (in its own thread) when the port is open already."""
        with self._lock:
            self._connect_hooks.append(hook)
            now = self.connected
            if now:
                self._hooks_running += 1
        if now:
            self._spawn_hook(hook)

    @property
    def connected(self) -> bool:
        return self._connected.is_set()

    # ---- life cycle ----
    def open(self, wait_s: float = 0.0) -> bool:
        """Start the link; returns whether the port is open (it keeps retrying in the background)."""
        for target, name in ((self._read_loop, "link-rx"), (self._write_loop, "link-tx"),
                             (self._watch_loop, "link-watch")):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)
        return self._connected.wait(wait_s) if wait_s else self.connected

    def close(self) -> None:
        self._stop.set()
        with self._lock:
            self.machine.close()
            self._changed.notify_all()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._drop_port("link closed", notify=False)
        with self._lock:
            hooks = list(self._hook_threads)
        for thread in hooks:  # they end once their requests fail: nothing is left running at exit
            thread.join(timeout=2.0)

    def wait_closed(self, timeout_s: float) -> bool:
        """Sleep up to ``timeout_s``; True at once when the link is closed (or closing)."""
        return self._stop.wait(timeout_s)

    def set_dialect(self, dialect: Dialect) -> None:
        """Speak as ``dialect``'s firmware does (the driver sets it from ``P2203``)."""
        with self._lock:
            self.machine.set_dialect(dialect)

    def _try_open(self) -> bool:
        try:
            port = self._opener()
        except (serial.SerialException, OSError, ValueError) as error:
            self.stats.last_error = f"cannot open {self.port}: {error}"
            return False
        with self._lock:
            self._serial = port
            self.machine.port_opened(time.monotonic())
            self._hooks_running += len(self._connect_hooks)  # before anything can see the port open
            self._connected.set()
        first = self.stats.reconnects == 0 and self.stats.disconnects == 0
        if not first:
            self.stats.reconnects += 1
        self._notify(True, f"serial port {self.port} {'open' if first else 'reconnected'}")
        self._start_hooks(counted=True)
        return True

    def _drop_port(self, reason: str, notify: bool = True, unwritten: PendingCommand | None = None) -> None:
        with self._lock:
            port, self._serial = self._serial, None
            was_connected = self._connected.is_set()
            self._connected.clear()
            self.machine.port_lost(reason, time.monotonic(), unwritten)
            events = self.machine.drain()
            self._changed.notify_all()
        self._dispatch(events)
        if port is not None:
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass
        if was_connected and notify:
            self.stats.disconnects += 1
            self.stats.last_error = reason
            self._notify(False, f"serial port {self.port} lost: {reason}")

    # ---- connect hooks ----
    def _start_hooks(self, counted: bool = False) -> None:
        """Run every connect hook in its own thread (``counted``: ``_hooks_running`` already holds them)."""
        if not counted:
            with self._lock:
                self._hooks_running += len(self._connect_hooks)
        for hook in self._connect_hooks:
            self._spawn_hook(hook)

    def _spawn_hook(self, hook: Callable[[], None]) -> None:
        thread = threading.Thread(target=self._run_hook, args=(hook,), name="link-hook", daemon=True)
        with self._lock:
            self._hook_threads = [t for t in self._hook_threads if t.is_alive()] + [thread]
        thread.start()

    def _run_hook(self, hook: Callable[[], None]) -> None:
        try:
            hook()
        except Exception as error:  # reported, and the link carries on
            self.stats.last_error = f"restoring settings after connecting failed: {error}"
            log.warning("connect hook failed: %s", error)
        finally:
            with self._lock:
                self._hooks_running -= 1

    # ---- the machine's events ----
    def _dispatch(self, events: list[Event]) -> None:
        """Called without the lock: a callback may send."""
        for event in events:
            if isinstance(event, Ended):
                event.command.signal_done()
            elif isinstance(event, ReportArrived):
                for callback in self._report_callbacks:
                    self._guarded(callback, event.report)
            elif isinstance(event, BoardRestarted):
                # the settings are made again, unless the hooks are already at it (a port open resets)
                with self._lock:
                    running = self._hooks_running > 0
                    if not running:
                        self._hooks_running += len(self._connect_hooks)
                if not running:
                    self._start_hooks(counted=True)

    def _notify(self, connected: bool, message: str) -> None:
        if connected:
            log.info(message)
        else:
            log.error(message)
        for callback in self._connection_callbacks:
            self._guarded(callback, connected, message)

    @staticmethod
    def _guarded(callback: Callable[..., None], *args: object) -> None:
        """A user callback's failure is logged; it must never stop the link's threads."""
        try:
            callback(*args)
        except Exception:
            log.exception("a link callback failed")

    # ---- sending ----
    def send(self, code: str, timeout_s: float = DEFAULT_TIMEOUT_S, urgent: bool = False,
             **params: float | int | str) -> PendingCommand:
        """Queue a command (``LinkMachine.submit``); it is written at once when it may go."""
        command = PendingCommand(code, make_command(code, None, **params).line(), timeout_s)
        return self._submit(command, urgent)

    def send_untracked(self, code: str, **params: float | int | str) -> PendingCommand:
        """Queue a line without an id, written in order with the rest, its reply not waited for
        (it ends ``SENT`` once written). For 4.x's streamed moves only: that firmware holds every
        move's reply until the arm is idle and keeps 20, so a stream that waited for them would halt
        the arm every few moves; an id-less line's reply is a bare ``ok``, which the machine counts off.
        Also the filler that keeps 4.x's reply slots in step (``reply_slots.py``)."""
        if code not in ("G0", "G1", FILLER_CODE):
            raise ValueError(f"only moves (and 4.x's reply slot filler) are sent without an id, not {code}")
        if not self.dialect.reads_ahead:
            # 3.x reads nothing while a move waits for planner space: lines written without waiting
            # for replies overflow its 64-byte buffer and are lost (E21 for what is left of them).
            raise ValueError(f"the {self.dialect.name} firmware loses lines sent without flow control: "
                             "send them with ids")
        command = PendingCommand(code, make_command(code, None, **params).line(), DEFAULT_TIMEOUT_S, untracked=True)
        return self._submit(command, urgent=False)

    def _submit(self, command: PendingCommand, urgent: bool) -> PendingCommand:
        with self._lock:
            self.machine.submit(command, time.monotonic(), urgent)
            self._write_what_may_go()
            self._changed.notify_all()
            events = self.machine.drain()
        self._dispatch(events)
        return command

    def send_realtime(self, byte: bytes, undoes: tuple[str, ...] = ()) -> None:
        """Write one realtime byte (4.x acts on it anywhere in the input: 0x18 stops at once);
        ``undoes``: the kinds of command it makes unsafe to resend (a stop: motion)."""
        with self._lock:
            if self._serial is None:
                raise CommandError(repr(byte), Outcome.FAILED, f"serial port {self.port} is not connected")
            try:
                self._serial.write(byte)
            except (serial.SerialException, OSError) as error:
                self._drop_port(f"write failed: {error}")
                raise CommandError(repr(byte), Outcome.FAILED, f"write failed: {error}") from None
            self.machine.realtime_written(undoes, time.monotonic())

    def presume_done(self, command: PendingCommand, evidence: str) -> None:
        """``LinkMachine.presume_done``: the caller saw the command's effect, its reply is lost."""
        with self._lock:
            self.machine.presume_done(command, evidence, time.monotonic())
            self._changed.notify_all()
            events = self.machine.drain()
        self._dispatch(events)

    def request(self, code: str, timeout_s: float = DEFAULT_TIMEOUT_S, **params: float | int | str) -> Reply:
        """Send and wait for the reply; ``CommandError`` if rejected or failed."""
        reply = self.send(code, timeout_s, urgent=False, **params).wait(timeout_s + 30.0)
        if reply is None:  # only a move is ever presumed done, and a move is not asked for its reply
            raise CommandError(code, Outcome.FAILED, "no reply to read")
        return reply

    def wait_for_firmware(self, timeout_s: float | None = START_TIMEOUT_S) -> str:
        """The firmware's version (``P2203``), asked until the board answers: opening the port resets
        it, and what is sent while it boots is lost. ``None``: for as long as the port is open, saying
        every ``NO_ANSWER_SAID_EVERY_S`` that it does not answer yet; else ``CommandError`` after the timeout."""
        start = time.monotonic()
        warn_at = start + NO_ANSWER_SAID_EVERY_S
        while True:
            try:
                return self.request("P2203", 3.0).text_value()
            except CommandError as error:
                now = time.monotonic()
                if self._stop.is_set() or not self.connected or (timeout_s is not None and now - start > timeout_s):
                    raise
                if now > warn_at:
                    warn_at = now + NO_ANSWER_SAID_EVERY_S
                    log.warning("the arm on %s does not answer yet: %s", self.port, error.reason)

    def _write_what_may_go(self) -> None:
        """Write every line the machine lets go now (with the lock held: lines leave in order)."""
        while self._serial is not None:
            command = self.machine.next_line(time.monotonic())
            if command is None:
                return
            try:
                self._serial.write((command.line + "\n").encode("ascii"))
            except (serial.SerialException, OSError) as error:
                self._drop_port(f"write failed: {error}", unwritten=command if command.untracked else None)
                return
            self.machine.written(command)

    def _write_loop(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                self._write_what_may_go()
                events = self.machine.drain()
                due = self.machine.resend_due_at()
                if not events:
                    self._changed.wait(0.1 if due is None else min(max(due - time.monotonic(), 0.0), 0.1))
            self._dispatch(events)

    # ---- receiving ----
    def _read_loop(self) -> None:
        buffer = b""
        while not self._stop.is_set():
            port = self._serial
            if port is None:
                buffer = b""
                self._stop.wait(0.05)
                continue
            try:
                chunk = port.read(port.in_waiting or 1)  # type: ignore[attr-defined]  # pyserial: not on SerialBase
            except (serial.SerialException, OSError, TypeError, AttributeError) as error:
                if self._serial is port:
                    self._drop_port(f"read failed: {error}")
                continue
            buffer += chunk
            while b"\n" in buffer:
                raw, buffer = buffer.split(b"\n", 1)
                try:
                    self.handle_line(raw.decode("ascii", errors="replace"))
                except Exception:  # a bug here must not end the reader: the link would go deaf
                    log.exception("handling the line %r failed", raw)

    def handle_line(self, line: str) -> None:
        """One line as it came from the arm (the reader thread calls this for each)."""
        with self._lock:
            self.machine.receive(line, time.monotonic())
            self._changed.notify_all()
            events = self.machine.drain()
        self._dispatch(events)

    def _watch_loop(self) -> None:
        """Give the machine the time (timeouts, probes); reopen a lost port every retry period."""
        next_try = 0.0
        while not self._stop.wait(WATCH_PERIOD_S):
            now = time.monotonic()
            if not self._connected.is_set():
                if now >= next_try:
                    next_try = now + self.retry_period_s
                    self._try_open()
                continue
            with self._lock:
                self.machine.tick(now)
                self._changed.notify_all()
                events = self.machine.drain()
            self._dispatch(events)

    # ---- 4.x's reply slots (reply_slots.py) ----
    def close_reply_lap(self, lines_after: int) -> int:
        """Before the last ``lines_after`` G/M lines of a stream the arm runs without a halt: the
        fillers that make its lines come to whole laps of 4.x's reply slots (``ReplySlots.
        fillers_to_close``), sent now; how many. Nothing on a firmware without such slots."""
        if not self.dialect.reply_slots:
            return 0
        with self._lock:
            count = self.reply_slots.fillers_to_close(lines_after)
        self._send_fillers(count)
        return count

    def bring_reply_slots_in_step(self) -> SlotsInStep:
        """With the arm at rest: 4.x's reply slots left printing where the next line goes, however
        they stood (a path that stood still or ran dry mid-way, another program's stream, a stop),
        so that G/M replies come at once again (``reply_slots.bring_in_step``). ``CommandError`` if
        they cannot be (the arm still moving)."""
        if not self.dialect.reply_slots:
            return SlotsInStep(0, 0)
        try:
            vanished = bring_in_step(_LinkSlotBoard(self), self.reply_slots)
        except OutOfStep as error:
            raise CommandError(FILLER_CODE, Outcome.FAILED, str(error)) from None
        if vanished:
            log.info("4.x's reply slots were out of step by up to %d lines (more than %d G/M lines ran between "
                     "two moments of rest): back in step", vanished, self.dialect.reply_slots)
        with self._lock:
            unanswered = self.machine.replies_settled()
        if unanswered:
            log.info("%d line(s) sent without an id were never answered: lost on the line, or their replies were",
                     unanswered)
        return SlotsInStep(vanished, unanswered)

    def _send_fillers(self, count: int) -> None:
        for _ in range(count):
            self.send_untracked(FILLER_CODE, **FILLER_PARAMS)
            time.sleep(FILLER_PACE_S)

    def _untracked_replies_settle(self, quiet_s: float, timeout_s: float) -> None:
        """Wait until no reply to a line without an id has come for ``quiet_s`` (at most ``timeout_s``):
        a pass of printed slots has ended. Not by counting: a line lost on the way is never answered."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            seen, quiet_until = self.machine.untracked_replies, time.monotonic() + quiet_s
            while time.monotonic() < min(quiet_until, deadline):
                self._changed.wait(max(min(quiet_until, deadline) - time.monotonic(), 0.0))
                if self.machine.untracked_replies != seen:
                    seen, quiet_until = self.machine.untracked_replies, time.monotonic() + quiet_s

    def _filler_answered(self) -> bool:
        """Send one filler; whether a reply to a line without an id comes within FILLER_ANSWER_S."""
        with self._lock:
            before = self.machine.untracked_replies
        self.send_untracked(FILLER_CODE, **FILLER_PARAMS)
        deadline = time.monotonic() + FILLER_ANSWER_S
        with self._lock:
            while self.machine.untracked_replies == before:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._changed.wait(left)
        return True


class _LinkSlotBoard:
    """``reply_slots.SlotBoard`` over the link: realtime bytes, fillers, their replies."""

    def __init__(self, link: SerialLink) -> None:
        self._link = link

    def hold(self) -> None:
        self._link.send_realtime(b"!")

    def resume(self) -> None:
        self._link.send_realtime(b"~")
        self._link._untracked_replies_settle(FILLER_ANSWER_S, HOLD_PASS_S)

    def fillers(self, count: int) -> None:
        self._link._send_fillers(count)

    def fillers_answered(self, count: int) -> int:
        with self._link._lock:
            before = self._link.machine.untracked_replies
        self._link._send_fillers(count)
        self._link._untracked_replies_settle(FILLER_ANSWER_S, HOLD_PASS_S)
        with self._link._lock:
            return self._link.machine.untracked_replies - before

    def filler_answered(self) -> bool:
        return self._link._filler_answered()
