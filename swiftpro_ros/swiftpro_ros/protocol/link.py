"""The host side of the serial link: the one owner of the arm's port.

Every command gets a ``#n`` id; replies are matched to their command by id; at most
``max_in_flight`` commands wait for replies (the firmware's receive buffer is small); each command
has a deadline that starts when the command ahead of it is answered (the firmware answers in
order, and a move holds the queue until it is nearly done). Every command ends exactly once:
acknowledged, rejected with the firmware's error, or failed with a reason (timeout, link lost,
unknown to the firmware) -- and is counted. When the port drops, every waiting command fails at
once, the link says so, and it reopens the port every ``retry_period_s`` until it returns.

A bad line never ends a command silently or twice. Replies are validated against what their
command must return (``commands.py``); a reply that is lost or garbled is noticed as soon as a
later one arrives (the firmware answers in order, 4.x within each order class), or by a probe
query when nothing follows it,
and the command is sent again with a new id where that is safe (queries always; absolute moves
and settings while nothing of their kind followed them) and fails with the reason where it is not.
Late replies to an old id still end their command, once. A report the firmware printed into the
middle of a reply (``@9`` comes from the stepper interrupt) is taken out and the reply mended.
"""
from __future__ import annotations

import collections
import enum
import logging
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import serial

from swiftpro_ros.protocol.commands import CommandSpec, Resend, reply_problem, spec_of
from swiftpro_ros.protocol.dialects import MARLIN_3, Dialect
from swiftpro_ros.protocol.messages import (MAX_ID, Echo, ProtocolError, Reply, Report, ReportKind, error_in_words,
                                            make_command, parse_reply_line)
from swiftpro_ros.protocol.reply_slots import FILLER_CODE, FILLER_PARAMS, OutOfStep, ReplySlots, bring_in_step

log = logging.getLogger("swiftpro_ros.link")
DEFAULT_TIMEOUT_S = 2.0
MAX_ATTEMPTS = 4  # sends of one command, the first included
RESEND_BACKOFF_S = 0.02  # before the second send; doubles with each further one
PROBE_AFTER_S = 0.25  # an unanswered command with nothing after it is probed after this long
# Past this long in flight the oldest line has left the receive buffer, even on 3.x, whose loop a
# report holds ~30 ms (measured on the emulated 3.2.0): a second probe behind a lost reply fits then.
OLDEST_TAKEN_AFTER_S = 0.15
MAX_PROBES = 2  # a dozen bytes each: never enough to fill the firmware's receive buffer
START_TIMEOUT_S = 15.0  # a freshly reset board answers within about 2 s (3.2.0: bootloader, swift_init)
NO_ANSWER_SAID_EVERY_S = 5.0  # a board that does not answer is said this often: nobody waits unheard
REALTIME_ACK_S = 0.5  # a realtime byte's bare `ok` comes within this, or not at all (0x18, now and then)
HOLD_ACK = "ok @9 V0"  # what 4.x prints for a feed hold ('!'), from its serial interrupt
FILLER_PACE_S = 0.004  # between fillers: each line a pass of 4.x's main loop, well within its 128 bytes
FILLER_ANSWER_S = 0.3  # at rest, a filler in step is answered within a few ms
HOLD_PASS_S = 2.0  # the pass after a feed hold prints its 20 slots (some 40 lines) well within this
_REPLY_ID = re.compile(r"^\$(\d+)\b", re.ASCII)
_EMPTY_REPLY = re.compile(r"^\$(\d+)$", re.ASCII)  # 4.x: a G-code error without a code
_REPLY_INSIDE = re.compile(r"\$\d+ (?:ok|E\d+)\b", re.ASCII)
_SPLICED_REPORT = re.compile(r"@\d+(?: [A-Z][-+0-9.]*)*$")


class Outcome(enum.Enum):
    PENDING = "pending"
    ACKNOWLEDGED = "acknowledged"
    REJECTED = "rejected"  # the firmware answered with an error code
    FAILED = "failed"  # no usable answer: timeout, link lost, unknown command
    SENT = "sent"  # written without an id (``send_untracked``): no reply says what became of it


class CommandError(Exception):
    """A command was rejected by the firmware or failed; ``reason`` says why in words."""

    def __init__(self, command_line: str, outcome: Outcome, reason: str) -> None:
        super().__init__(f"{command_line}: {outcome.value}: {reason}")
        self.command_line = command_line
        self.outcome = outcome
        self.reason = reason


@dataclass(eq=False)  # one command is one object: never equal to another with the same fields
class PendingCommand:
    """A command on its way; ``wait()`` returns its reply or raises ``CommandError``."""

    code: str
    line: str
    timeout_s: float
    id: int = 0
    outcome: Outcome = Outcome.PENDING
    reply: Reply | None = None
    reason: str = ""
    sent_at: float = 0.0
    deadline: float = 0.0
    answered_at: float = 0.0
    body: str = ""  # the line without its id (the line as given, until it is sent)
    attempts: int = 0  # how many times it was sent
    seq: int = 0  # order of its last send
    maybe_ran: bool = False  # failed after the firmware may have run it (its reply was lost)
    probe: bool = False  # the link's own query, sent to learn what happened to a lost reply
    not_before: float = 0.0  # a resend waits for its backoff
    untracked: bool = False  # written without an id, no reply waited for (``send_untracked``)
    _done: threading.Event = field(default_factory=threading.Event)

    def __post_init__(self) -> None:
        self.body = self.body or self.line

    @property
    def spec(self) -> CommandSpec:
        return spec_of(self.code)

    def done(self) -> bool:
        return self._done.is_set()

    def wait_done(self, timeout: float) -> bool:
        """Whether it has ended within ``timeout`` s (its outcome then says how)."""
        return self._done.wait(timeout)

    def wait(self, timeout: float | None = None) -> Reply | None:
        limit = timeout if timeout is not None else self.timeout_s + 60.0
        if not self._done.wait(limit):
            raise CommandError(self.line, Outcome.FAILED, f"still unanswered after {limit} s")
        if self.outcome is Outcome.SENT:
            return None
        if self.outcome is not Outcome.ACKNOWLEDGED:
            raise CommandError(self.line, self.outcome, self.reason)
        return self.reply  # None only for a move presumed done (``SerialLink.presume_done``)


@dataclass
class LinkStats:
    sent: int = 0
    acknowledged: int = 0
    rejected: int = 0
    failed: int = 0
    timeouts: int = 0
    bad_lines: int = 0
    reports: int = 0
    disconnects: int = 0
    reconnects: int = 0
    resent: int = 0  # sends again after a lost or garbled reply
    malformed: int = 0  # replies that were not what their command returns
    late_replies: int = 0  # replies to an id already answered or sent again
    spliced: int = 0  # reports taken out of the middle of another line
    probes: int = 0
    board_resets: int = 0  # start-up banners seen: the board restarted (port open, power glitch)
    presumed: int = 0  # commands whose reply was lost but whose effect was seen (presume_done)
    last_error: str = ""
    errors_by_code: dict[int, int] = field(default_factory=dict)


Opener = Callable[[], "serial.SerialBase"]


def open_port(port: str, baud: int) -> serial.SerialBase:
    """A pyserial port (a device path or any pyserial URL), taken exclusively where possible."""
    if "://" in port:
        return serial.serial_for_url(port, baudrate=baud, timeout=0.05, write_timeout=2.0)
    return serial.Serial(port, baudrate=baud, timeout=0.05, write_timeout=2.0, exclusive=True)


class SerialLink:
    """Owns the port; thread-safe; start with ``open()``, end with ``close()``."""

    def __init__(self, port: str, baud: int = 115200, max_in_flight: int = 2,
                 retry_period_s: float = 1.0, opener: Opener | None = None,
                 max_attempts: int = MAX_ATTEMPTS, probe_after_s: float = PROBE_AFTER_S) -> None:
        if max_in_flight < 1:
            raise ValueError("max_in_flight must be at least 1")
        if max_attempts < 1:
            raise ValueError("max_attempts must be at least 1")
        self.max_attempts = max_attempts
        self.probe_after_s = probe_after_s
        self.port, self.baud = port, baud
        self.max_in_flight = max_in_flight
        self.retry_period_s = retry_period_s
        self._opener = opener or (lambda: open_port(port, baud))
        self._serial: serial.SerialBase | None = None
        self._lock = threading.RLock()
        self._slot = threading.Condition(self._lock)
        self._queue: collections.deque[PendingCommand] = collections.deque()
        self._in_flight: collections.OrderedDict[int, PendingCommand] = collections.OrderedDict()
        self._untracked_unanswered = 0  # lines sent without an id whose bare reply has not come yet
        self._untracked_replies = 0  # bare replies to such lines, ever
        self._realtime_acks: list[float] = []  # until when each realtime byte's bare `ok` may still come
        self.reply_slots = ReplySlots()  # 4.x's G/M reply slots as the host counts them
        # Ids given up on (sent again, or failed): a late reply to one still ends its command, once.
        self._retired: collections.OrderedDict[int, PendingCommand] = collections.OrderedDict()
        self._last_of_kind: dict[str, int] = {}  # kind -> seq of the last command of it sent
        self._seq = 0
        self._splice_head = ""  # the first part of a line that a report cut in two
        self._next_id = 1
        self._stop = threading.Event()
        self._connected = threading.Event()
        self._threads: list[threading.Thread] = []
        self._report_callbacks: list[Callable[[Report], None]] = []
        self._connection_callbacks: list[Callable[[bool, str], None]] = []
        self._connect_hooks: list[Callable[[], None]] = []
        self._hooks_running = 0
        self._boot_expected = False  # a start-up banner now would be the open's, not a restart
        self._hook_threads: list[threading.Thread] = []
        self.dialect: Dialect = MARLIN_3  # until the firmware says otherwise (set_dialect)
        self.stats = LinkStats()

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
            self._slot.notify_all()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._drop_port("link closed", notify=False)
        with self._lock:
            hooks = list(self._hook_threads)
        for thread in hooks:  # they end once their requests fail: nothing is left running at exit
            thread.join(timeout=2.0)
        with self._lock:
            for command in list(self._queue):
                self._finish(command, Outcome.FAILED, "link closed before it was sent")
            self._queue.clear()

    def _try_open(self) -> bool:
        try:
            port = self._opener()
        except (serial.SerialException, OSError, ValueError) as error:
            self.stats.last_error = f"cannot open {self.port}: {error}"
            return False
        with self._lock:
            self._serial = port
            self._boot_expected = True  # opening the port resets the board (DTR): its banner follows
            self._hooks_running += len(self._connect_hooks)  # before anything can see the port open
            self._connected.set()
        first = self.stats.reconnects == 0 and self.stats.disconnects == 0
        if not first:
            self.stats.reconnects += 1
        self._notify(True, f"serial port {self.port} {'open' if first else 'reconnected'}")
        self._start_hooks(counted=True)
        return True

    def wait_closed(self, timeout_s: float) -> bool:
        """Sleep up to ``timeout_s``; True at once when the link is closed (or closing)."""
        return self._stop.wait(timeout_s)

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

    def _board_restarted(self) -> None:
        """The start-up banner: every command in flight is gone with the board's RAM, and the
        settings must be made again (unless the hooks are already at it: a port open resets)."""
        with self._lock:
            expected, self._boot_expected = self._boot_expected, False  # the port's open resets the board once
        if expected:
            log.info("the arm's board started (opening its port resets it): its settings follow")
        else:
            log.warning("the arm's board restarted by itself (its reset button, or the power dipped): what was in "
                        "flight fails, its settings are restored")
        with self._lock:
            self.stats.board_resets += 1
            self._untracked_unanswered = 0  # their replies went with the board's RAM
            self.reply_slots.reset()
            # Queries are asked again; anything else would reach a board without its settings
            # (a move in the boot's default mode): it fails, saying it may have run.
            for command in list(self._in_flight.values()):
                if command.spec.resend is Resend.ALWAYS:
                    self._lost(command, "the board restarted")
                else:
                    self._forget(command)
                    command.maybe_ran = True
                    self._finish(command, Outcome.FAILED, "the board restarted while it ran; not sent again")
            for command in [c for c in self._queue if c.spec.resend is not Resend.ALWAYS]:
                self._forget(command)
                self._finish(command, Outcome.FAILED, "the board restarted before it was sent")
            self._slot.notify_all()
            running = self._hooks_running > 0
            if not running:
                self._hooks_running += len(self._connect_hooks)
        if not running:
            self._start_hooks(counted=True)

    def _drop_port(self, reason: str, notify: bool = True) -> None:
        with self._lock:
            port, self._serial = self._serial, None
            was_connected = self._connected.is_set()
            self._connected.clear()
            for command in list(self._in_flight.values()):
                self._finish(command, Outcome.FAILED, f"serial link lost ({reason})")
            self._in_flight.clear()
            self._untracked_unanswered = 0
            for command in list(self._queue):
                self._finish(command, Outcome.FAILED, f"serial link lost ({reason})")
            self._queue.clear()
            self._slot.notify_all()
        if port is not None:
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass
        if was_connected and notify:
            self.stats.disconnects += 1
            self.stats.last_error = reason
            self._notify(False, f"serial port {self.port} lost: {reason}")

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
        """Queue a command; it is sent in order, at most ``max_in_flight`` unanswered at a time.
        ``urgent`` (a stop): it goes ahead of everything queued, beyond ``max_in_flight`` (still
        within the receive buffer), and the queued commands it undoes are called off."""
        body = make_command(code, None, **params).line()
        command = PendingCommand(code, body, timeout_s)
        with self._lock:
            if self._stop.is_set() or not self._connected.is_set():
                self._finish(command, Outcome.FAILED,
                             f"serial port {self.port} is not connected" + (f" ({self.stats.last_error})"
                                                                             if self.stats.last_error else ""))
                return command
            if urgent:
                undone = set(command.spec.undoes) | {command.spec.kind}
                called_off = [c for c in self._queue if c.spec.kind in undone]
                for queued in called_off:
                    self._forget(queued)
                    self._finish(queued, Outcome.FAILED, f"called off before it was sent: {code} came first",
                                 said=False)
                if called_off:  # what the stop meant to do: one line, not one per move
                    log.info("%s called off %d queued command(s)", code, len(called_off))
                if self._serial is not None and self._fits(command):
                    self._transmit(command)
                else:
                    self._queue.appendleft(command)
                    self._slot.notify_all()
                return command
            if not self._queue and self._busy() < self.max_in_flight and self._serial is not None \
                    and self._fits(command):
                # A free slot and nothing queued ahead: write now, without a hand-off to the writer
                # thread (the topic-to-serial latency is mostly thread wake-ups).
                self._transmit(command)
                return command
            self._queue.append(command)
            self._slot.notify_all()
        return command

    def send_untracked(self, code: str, **params: float | int | str) -> PendingCommand:
        """Queue a line without an id, written in order with the rest, its reply not waited for
        (it ends ``SENT`` once written). For 4.x's streamed moves only: that firmware holds every
        move's reply until the arm is idle and keeps 20, so a stream that waited for them would halt
        the arm every few moves; an id-less line's reply is a bare ``ok``, which the link counts off.
        Also the filler that keeps 4.x's reply slots in step (``reply_slots.py``)."""
        if code not in ("G0", "G1", FILLER_CODE):
            raise ValueError(f"only moves (and 4.x's reply slot filler) are sent without an id, not {code}")
        if not self.dialect.reads_ahead:
            # 3.x reads nothing while a move waits for planner space: lines written without waiting
            # for replies overflow its 64-byte buffer and are lost (E21 for what is left of them).
            raise ValueError(f"the {self.dialect.name} firmware loses lines sent without flow control: send them with ids")
        command = PendingCommand(code, make_command(code, None, **params).line(), DEFAULT_TIMEOUT_S, untracked=True)
        with self._lock:
            if self._stop.is_set() or not self._connected.is_set():
                self._finish(command, Outcome.FAILED, f"serial port {self.port} is not connected")
                return command
            if not self._queue and self._serial is not None:
                self._transmit(command)
            else:
                self._queue.append(command)
                self._slot.notify_all()
        return command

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

    def bring_reply_slots_in_step(self) -> int:
        """With the arm at rest: 4.x's reply slots left printing where the next line goes, however
        they stood (a path that stood still or ran dry mid-way, another program's stream, a stop),
        so that G/M replies come at once again (``reply_slots.bring_in_step``); how many lines had
        vanished into old slots. ``CommandError`` if they cannot be (the arm still moving)."""
        if not self.dialect.reply_slots:
            return 0
        try:
            vanished = bring_in_step(_LinkSlotBoard(self), self.reply_slots)
        except OutOfStep as error:
            raise CommandError(FILLER_CODE, Outcome.FAILED, str(error)) from None
        if vanished:
            log.info("4.x's reply slots were out of step by up to %d lines (more than %d G/M lines ran between "
                     "two moments of rest): back in step", vanished, self.dialect.reply_slots)
        with self._lock:
            self._untracked_unanswered = 0  # every reply still to come has come: the rest were lost on the way
        return vanished

    def _send_fillers(self, count: int) -> None:
        for _ in range(count):
            self.send_untracked(FILLER_CODE, **FILLER_PARAMS)
            time.sleep(FILLER_PACE_S)

    def _untracked_replies_settle(self, quiet_s: float, timeout_s: float) -> None:
        """Wait until no reply to a line without an id has come for ``quiet_s`` (at most ``timeout_s``):
        a pass of printed slots has ended. Not by counting: a line lost on the way is never answered."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            seen, quiet_until = self._untracked_replies, time.monotonic() + quiet_s
            while time.monotonic() < min(quiet_until, deadline):
                self._slot.wait(max(min(quiet_until, deadline) - time.monotonic(), 0.0))
                if self._untracked_replies != seen:
                    seen, quiet_until = self._untracked_replies, time.monotonic() + quiet_s

    def _filler_answered(self) -> bool:
        """Send one filler; whether a reply to a line without an id comes within FILLER_ANSWER_S."""
        with self._lock:
            before = self._untracked_replies
        self.send_untracked(FILLER_CODE, **FILLER_PARAMS)
        deadline = time.monotonic() + FILLER_ANSWER_S
        with self._lock:
            while self._untracked_replies == before:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._slot.wait(left)
        return True

    def request(self, code: str, timeout_s: float = DEFAULT_TIMEOUT_S, **params: float | int | str) -> Reply:
        """Send and wait for the reply; ``CommandError`` if rejected or failed."""
        reply = self.send(code, timeout_s, **params).wait(timeout_s + 30.0)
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

    def _write_loop(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                while not self._stop.is_set() and (
                        not self._queue or self._busy() >= self.max_in_flight or self._serial is None
                        or not self._fits(self._queue[0])):
                    self._slot.wait(0.1)
                if self._stop.is_set():
                    return
                wait = self._queue[0].not_before - time.monotonic()
                if wait > 0:
                    self._slot.wait(wait)
                    continue
                self._transmit(self._queue.popleft())

    def _fits(self, command: PendingCommand) -> bool:
        """Whether the command's bytes fit the board's receive buffer beside what may still wait
        there unread: every command in flight but the oldest (where the firmware has surely taken
        it: ``Dialect.oldest_taken``) and those its queue takes in while it runs. A lone command
        always goes."""
        if not self._in_flight:
            return True
        in_order = sorted(self._in_flight.values(), key=lambda c: c.seq)
        # 3.x: a report may hold the loop before it takes the oldest, but not for long
        oldest_taken = self.dialect.oldest_taken or time.monotonic() - in_order[0].sent_at > OLDEST_TAKEN_AFTER_S
        waiting = in_order[int(oldest_taken) + self.dialect.reads_ahead:]
        unread = sum(len(c.line) + 1 for c in waiting)
        return unread + len(command.body) + len(f"#{MAX_ID} \n") <= self.dialect.rx_bytes

    def _busy(self) -> int:
        """Commands holding a slot; a probe (a dozen bytes) may come on top."""
        return sum(not c.probe for c in self._in_flight.values())

    def _transmit(self, command: PendingCommand) -> None:
        """Give the command its id and deadline and write it; called with the lock held, so
        commands leave in the order they were sent."""
        self._seq += 1
        command.seq, command.sent_at = self._seq, time.monotonic()
        if command.untracked:
            command.line = command.body
        else:
            command.id = self._take_id()
            command.line = f"#{command.id} {command.body}"
            command.attempts += 1
            for kind in (command.spec.kind, *command.spec.undoes):
                self._last_of_kind[kind] = command.seq
            # The firmware answers in order (within the order class): this command's clock starts,
            # at the latest, when the one ahead of it is answered or times out.
            order = self.dialect.order_class(command.code)
            ahead = max((c.deadline for c in self._in_flight.values() if self.dialect.order_class(c.code) == order),
                        default=command.sent_at)
            command.deadline = max(command.sent_at, ahead) + command.timeout_s
            self._in_flight[command.id] = command
        try:
            self._serial.write((command.line + "\n").encode("ascii"))
        except (serial.SerialException, OSError) as error:
            self._drop_port(f"write failed: {error}")  # fails what is in flight
            if command.untracked:
                self._finish(command, Outcome.FAILED, f"write failed: {error}")
            return
        if self.dialect.reply_slots and self.dialect.order_class(command.code) == "sync":
            self.reply_slots.take()
        if command.probe:
            self.stats.probes += 1
        else:
            self.stats.sent += 1
        if command.untracked:
            self._untracked_unanswered += 1
            self._finish(command, Outcome.SENT, "written without an id")

    def _take_id(self) -> int:
        for _ in range(MAX_ID):
            candidate = self._next_id
            self._next_id = 1 if self._next_id >= MAX_ID else self._next_id + 1
            if candidate not in self._in_flight:
                self._retired.pop(candidate, None)
                return candidate
        raise RuntimeError("no free command id")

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
                chunk = port.read(port.in_waiting or 1)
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
        continued = line[:1] == " "  # 4.x: the rest of a reply slot's text (``reply_slots.py``)
        line = line.strip()
        if line == HOLD_ACK and self._realtime_ack_due():
            return
        if not line:
            if self._splice_head:  # the report cut in just before the line's end: the head is whole
                line, self._splice_head = self._splice_head, ""
                self.handle_line(line)
            return
        if self._splice_head:
            # The line before ended where a report cut into it: this is its rest.
            line, self._splice_head = self._splice_head + line, ""
        if line[0] not in "$@":
            inside = _REPLY_INSIDE.search(line)
            if inside:  # 4.x's P2231 prints debug text with no line end before its reply
                self.stats.bad_lines += 1
                log.warning("text before a reply from the arm: %r", line[:inside.start()])
                line = line[inside.start():]
        banner = MARLIN_3.boot_banner
        if line.endswith(banner) and line != banner and line[0] in "$@":
            # The reset cut a line short before its end (seen on the firmware itself: "$19 okstart"):
            # what was in flight is gone with the board's RAM, the restart's banner stands.
            self.stats.bad_lines += 1
            log.warning("a line cut short by the board's restart: %r", line[:-len(banner)])
            self._board_restarted()
            return
        empty = _EMPTY_REPLY.match(line) if self.dialect.split_classes else None
        if empty:
            self._handle_empty_reply(int(empty.group(1)))
            return
        spliced = _SPLICED_REPORT.search(line)
        if spliced and spliced.start() > 0 and line[0] in "$o@":
            self.stats.spliced += 1
            self._splice_head = line[:spliced.start()]
            line = spliced.group(0)
        try:
            parsed = parse_reply_line(line)
        except ProtocolError:
            self._handle_garbled(line)
            return
        if isinstance(parsed, Report) and parsed.kind == ReportKind.STARTED and not parsed.payload:
            self._board_restarted()  # 4.x's start: `@1`
        elif isinstance(parsed, Report):
            self.stats.reports += 1
            for callback in self._report_callbacks:
                self._guarded(callback, parsed)
        elif isinstance(parsed, Reply):
            self._handle_reply(parsed, line, continued)
        elif isinstance(parsed, Echo) and parsed.text.startswith("echo:Unknown command"):
            self._handle_unknown(parsed.text)
        elif isinstance(parsed, Echo) and parsed.text == MARLIN_3.boot_banner:
            self._board_restarted()
        elif isinstance(parsed, Echo) and parsed.text.startswith("E23"):
            self._buffer_full()

    def _handle_garbled(self, line: str) -> None:
        """A line that is not protocol: if it still names a command's id, that reply is lost."""
        self.stats.bad_lines += 1
        log.warning("garbled line from the arm: %r", line)
        match = _REPLY_ID.match(line)
        if match:
            with self._lock:
                command = self._in_flight.get(int(match.group(1)))
                if command is not None:
                    self._lost(command, f"its reply came garbled ({line!r})")

    def _handle_reply(self, reply: Reply, line: str, continued: bool = False) -> None:
        if reply.id is None and reply.ok and self._realtime_ack_due():
            log.debug("realtime acknowledgement from the arm: %r", line)  # 4.x's `ok` for 0x18, `~`, `!`
            return
        if reply.id is None and self._untracked_unanswered > 0:
            with self._lock:
                self._untracked_unanswered -= 1  # the reply to a line sent without an id
                self._untracked_replies += 1
                self.reply_slots.print_line(continued)
                self._slot.notify_all()
            if not reply.ok:
                self.stats.rejected += 1
                log.warning("a line sent without an id was refused: %r", line)
            return
        if reply.id is None and reply.ok and self.dialect.split_classes:
            log.debug("realtime acknowledgement from the arm: %r", line)
            return
        with self._lock:
            command = self._in_flight.get(reply.id) if reply.id is not None else None
            known = command or (self._retired.get(reply.id) if reply.id is not None else None)
            if known is not None and self.dialect.reply_slots and self.dialect.order_class(known.code) == "sync":
                self.reply_slots.print_line(continued)
            if command is None:
                late = self._retired.get(reply.id) if reply.id is not None else None
                if late is None:
                    self.stats.bad_lines += 1
                    log.warning("reply matches no command in flight: %r", line)
                    return
                self.stats.late_replies += 1
                if not late.done() and reply_problem(late.code, reply) is None:
                    # The reply to an earlier send of a command still on its way: it ran, so it
                    # ends here, once; the reply to the newer send will count as late.
                    self._forget(late)
                    self._conclude(late, reply)
                return
            # The firmware answers in order: whatever was sent before this one and is still
            # unanswered will never be answered.
            order = self.dialect.order_class(command.code)
            for earlier in [c for c in self._in_flight.values()
                            if c.seq < command.seq and self.dialect.order_class(c.code) == order]:
                self._lost(earlier, "its reply never came (a later command was answered)")
            problem = reply_problem(command.code, reply)
            if problem is not None:
                self.stats.malformed += 1
                self._lost(command, f"malformed reply {line!r}: {problem}")
                return
            self._forget(command)
            self._conclude(command, reply)

    def _conclude(self, command: PendingCommand, reply: Reply) -> None:
        if reply.accepted:
            self._finish(command, Outcome.ACKNOWLEDGED, "", reply)
        else:
            self.stats.errors_by_code[reply.error] = self.stats.errors_by_code.get(reply.error, 0) + 1
            self._finish(command, Outcome.REJECTED, f"firmware error {error_in_words(reply.error)}", reply)
        self._slot.notify_all()

    def _handle_empty_reply(self, command_id: int) -> None:
        """4.x answers a G-code error (a missing F, a bad word) with the bare id."""
        with self._lock:
            command = self._in_flight.get(command_id)
            if command is None:
                self.stats.bad_lines += 1
                return
            self._forget(command)
            self._finish(command, Outcome.REJECTED, "the firmware refused it without an error code (a G-code error)")
            self._slot.notify_all()

    def _buffer_full(self) -> None:
        """4.x's `E23 buffer full` (no id): the newest G/M command was not queued."""
        with self._lock:
            self.reply_slots.refused()
            newest = [c for c in self._in_flight.values() if self.dialect.order_class(c.code) == "sync"]
            if newest:
                self._lost(max(newest, key=lambda c: c.seq), "the firmware's command queue was full (E23)")

    def set_dialect(self, dialect: Dialect) -> None:
        """Speak as ``dialect``'s firmware does (the driver sets it from ``P2203``)."""
        with self._lock:
            self.dialect = dialect
            if dialect.reply_slots:
                self.reply_slots = ReplySlots(dialect.reply_slots)

    def send_realtime(self, byte: bytes, undoes: tuple[str, ...] = ()) -> None:
        """Write one realtime byte (4.x acts on it anywhere in the input: 0x18 stops at once);
        ``undoes``: the kinds of command it makes unsafe to resend (a stop: motion)."""
        with self._lock:
            self._seq += 1
            for kind in undoes:
                self._last_of_kind[kind] = self._seq
            if self._serial is None:
                raise CommandError(repr(byte), Outcome.FAILED, f"serial port {self.port} is not connected")
            try:
                self._serial.write(byte)
            except (serial.SerialException, OSError) as error:
                self._drop_port(f"write failed: {error}")
                raise CommandError(repr(byte), Outcome.FAILED, f"write failed: {error}") from None
            if self.dialect.split_classes:  # 4.x prints a bare `ok` for 0x18 (most often), `!` and `~`
                self._realtime_acks.append(time.monotonic() + REALTIME_ACK_S)

    def _realtime_ack_due(self) -> bool:
        """Whether a bare ``ok`` now is a realtime byte's (printed from the interrupt, before any
        reply the main loop prints after it), not the reply to a line sent without an id."""
        with self._lock:
            now = time.monotonic()
            self._realtime_acks = [until for until in self._realtime_acks if until > now]
            if not self._realtime_acks:
                return False
            self._realtime_acks.pop(0)
            return True

    def _handle_unknown(self, text: str) -> None:
        """3.x's ``echo:Unknown command: "<line>"``: the command whose text it is was not known; one
        whose text is only part of it arrived merged with another line (a reset or a lost line end
        between them) and did not run; a fragment of no command in flight concerns none."""
        with self._lock:
            for command in list(self._in_flight.values()):
                body = command.line.split(" ", 1)[1] if command.line.startswith("#") else command.line
                if f'"{body}"' in text:
                    self._forget(command)
                    self._finish(command, Outcome.FAILED, f"the firmware does not know {command.code}")
                    self._slot.notify_all()
                    return
                if body in text:
                    self._lost(command, f"its line arrived merged with another ({text!r})")
                    return
            self.stats.bad_lines += 1
            log.warning("the firmware did not know a line that is no command in flight: %r", text)

    def presume_done(self, command: PendingCommand, evidence: str) -> None:
        """The caller has seen the command's effect (``evidence``, in words) where its reply would
        have come by now: the reply is lost; the command counts as acknowledged, is never sent again
        and frees its place in flight."""
        with self._lock:
            if command.done():
                return
            self.stats.presumed += 1
            log.info("%s: its reply did not come, but %s: taken as done", command.line, evidence)
            self._forget(command)
            self._finish(command, Outcome.ACKNOWLEDGED, f"reply lost; {evidence}")
            self._slot.notify_all()

    def _lost(self, command: PendingCommand, reason: str) -> None:
        """The command's reply will not come (called with the lock held): send it again where that
        is safe, else fail it, saying that it may have run."""
        self._forget(command)
        self._slot.notify_all()
        if command.probe:
            return  # a probe has done its job, or the next one will
        why_not = self._why_not_resend(command)
        if why_not is None:
            self.stats.resent += 1
            log.info("%s: %s; sending it again", command.line, reason)
            command.not_before = time.monotonic() + RESEND_BACKOFF_S * 2 ** (command.attempts - 1)
            self._queue.appendleft(command)
            return
        command.maybe_ran = True
        self._finish(command, Outcome.FAILED, f"{reason}; not sent again: {why_not}")

    def _why_not_resend(self, command: PendingCommand) -> str | None:
        spec = command.spec
        if self._stop.is_set() or not self._connected.is_set():
            return "the link is closed"
        if command.attempts >= self.max_attempts:
            return f"already sent {command.attempts} times"
        if spec.resend is Resend.NEVER:
            return f"{command.code} ({spec.meaning}) is not safe to repeat"
        if spec.resend is Resend.IF_LAST_OF_KIND and self._last_of_kind.get(spec.kind) != command.seq:
            return f"a later command undoing {spec.kind} was already sent"
        return None

    def _forget(self, command: PendingCommand) -> None:
        """Out of flight and out of the queue; its ids stay known, so a reply to one counts as late."""
        self._in_flight.pop(command.id, None)
        self._retire(command)
        if any(c is command for c in self._queue):
            self._queue = collections.deque(c for c in self._queue if c is not command)

    def _retire(self, command: PendingCommand) -> None:
        self._retired[command.id] = command
        while len(self._retired) > 256:
            self._retired.popitem(last=False)

    def _watch_loop(self) -> None:
        """Time out unanswered commands; probe a lone late one; reopen a lost port every retry period."""
        next_try = 0.0
        while not self._stop.wait(0.02):
            now = time.monotonic()
            if not self._connected.is_set():
                if now >= next_try:
                    next_try = now + self.retry_period_s
                    self._try_open()
                continue
            with self._lock:
                expired = [c for c in self._in_flight.values() if now > c.deadline]
                for command in expired:
                    if not command.probe:
                        self.stats.timeouts += 1
                    self._lost(command, f"no reply within {command.timeout_s:g} s (lost, garbled or the arm is busy)")
                self._maybe_probe(now)

    def _maybe_probe(self, now: float) -> None:
        """When the last command sent waits longer than a reply takes and nothing follows it, send a
        query behind it: if its reply comes first, the firmware is merely busy with the command; if
        the query's reply comes alone, the command's reply was lost (and is dealt with at once).
        A probe's own reply can be lost too: a second one follows after twice the wait, no more."""
        # With commands queued behind free slots, the next send will tell; with every slot taken
        # (moves sent in pieces), or the next one kept back by the receive buffer (3.x counts every
        # line in flight: a lost reply's line would hold it back for ever), only a probe can.
        if (self._queue and self._busy() < self.max_in_flight and self._fits(self._queue[0])) \
                or not self._in_flight or self._serial is None:
            return
        probes = sum(c.probe for c in self._in_flight.values())
        last = next(reversed(self._in_flight.values()))
        if probes >= MAX_PROBES or now - last.sent_at < self.probe_after_s * 2 ** probes:
            return
        code = self.dialect.probe_for(last.code)
        if code is not None:
            probe = PendingCommand(code, code, DEFAULT_TIMEOUT_S, probe=True)
            if self._fits(probe):
                self._transmit(probe)

    def _finish(self, command: PendingCommand, outcome: Outcome, reason: str, reply: Reply | None = None,
                said: bool = True) -> None:
        """End the command once; a rejection or failure is counted and (``said``) logged."""
        if command.done():
            return
        command.outcome, command.reason, command.reply = outcome, reason, reply
        command.answered_at = time.monotonic()
        if command.probe:
            command._done.set()
            return
        if outcome is Outcome.ACKNOWLEDGED:
            self.stats.acknowledged += 1
        elif outcome is Outcome.SENT:
            pass  # nothing will say what became of it
        elif outcome is Outcome.REJECTED:
            self.stats.rejected += 1
            log.warning("%s rejected: %s", command.line, reason)
        else:
            self.stats.failed += 1
            self.stats.last_error = f"{command.line}: {reason}"
            if said:
                log.warning("%s failed: %s", command.line, reason)
        command._done.set()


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

    def filler_answered(self) -> bool:
        return self._link._filler_answered()
