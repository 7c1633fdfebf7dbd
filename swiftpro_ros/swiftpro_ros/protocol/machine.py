"""The serial link's protocol machine: no threads, no I/O, no clock of its own.

Lines from the arm come in with the time (``receive``); commands go out when the machine says
(``next_line``, then ``written``); the time passing is ``tick``. What became of each command comes
out as events (``drain``): ``Ended`` (its outcome says answered, refused, failed and whether it may
have run), ``ReportArrived``, ``BoardRestarted``. The transport (``transport.py``) owns the port and
the threads and feeds it; everything that decides lives here.

Every command gets a ``#n`` id; replies are matched to their command by id; at most
``max_in_flight`` commands wait for replies (the firmware's receive buffer is small, and what may
wait unread in it is counted: the byte budget); each command has a deadline that starts when the
command ahead of it is answered (the firmware answers in order, and a move holds the queue until it
is nearly done). Every command ends exactly once: acknowledged, rejected with the firmware's error,
or failed with a reason (timeout, link lost, unknown to the firmware). When the port drops, every
waiting command fails at once.

A bad line never ends a command silently or twice. Replies are validated against what their
command must return (``commands.py``); a reply that is lost or garbled is noticed as soon as a
later one arrives (the firmware answers in order, 4.x within each order class: ``Dialect``), or by
a probe query when nothing follows it, and the command is sent again with a new id where that is
safe (queries always; absolute moves and settings while nothing of their kind followed them) and
fails with the reason where it is not. Late replies to an old id still end their command, once. A
report the firmware printed into the middle of a reply (``@9`` comes from the stepper interrupt) is
taken out and the reply mended.
"""
from __future__ import annotations

import collections
import logging
import re
from dataclasses import dataclass, field

from swiftpro_ros.protocol.commands import Resend, reply_problem
from swiftpro_ros.protocol.dialects import MARLIN_3, Dialect
from swiftpro_ros.protocol.messages import (
    MAX_ID,
    Echo,
    ProtocolError,
    Reply,
    Report,
    ReportKind,
    error_in_words,
    parse_reply_line,
)
from swiftpro_ros.protocol.pending import Outcome, PendingCommand
from swiftpro_ros.protocol.reply_slots import ReplySlots

log = logging.getLogger("swiftpro_ros.link")
DEFAULT_TIMEOUT_S = 2.0
MAX_ATTEMPTS = 4  # sends of one command, the first included
RESEND_BACKOFF_S = 0.02  # before the second send; doubles with each further one
PROBE_AFTER_S = 0.25  # an unanswered command with nothing after it is probed after this long
# Past this long in flight the oldest line has left the receive buffer, even on 3.x, whose loop a
# report holds ~30 ms (measured on the emulated 3.2.0): a second probe behind a lost reply fits then.
OLDEST_TAKEN_AFTER_S = 0.15
MAX_PROBES = 2  # a dozen bytes each: never enough to fill the firmware's receive buffer
REALTIME_ACK_S = 0.5  # a realtime byte's bare `ok` comes within this, or not at all (0x18, now and then)
HOLD_ACK = "ok @9 V0"  # what 4.x prints for a feed hold ('!'), from its serial interrupt
RETIRED_IDS_KEPT = 256  # ids given up on whose late reply still ends its command
_REPLY_ID = re.compile(r"^\$(\d+)\b", re.ASCII)
_EMPTY_REPLY = re.compile(r"^\$(\d+)$", re.ASCII)  # 4.x: a G-code error without a code
_REPLY_INSIDE = re.compile(r"\$\d+ (?:ok|E\d+)\b", re.ASCII)
_SPLICED_REPORT = re.compile(r"@\d+(?: [A-Z][-+0-9.]*)*$")


@dataclass(frozen=True)
class Ended:
    """The command has its outcome (``command.outcome``, ``.reason``, ``.maybe_ran``)."""

    command: PendingCommand


@dataclass(frozen=True)
class ReportArrived:
    report: Report


@dataclass(frozen=True)
class BoardRestarted:
    """The start-up banner; ``expected``: the port's open reset the board (not a restart by itself)."""

    expected: bool


Event = Ended | ReportArrived | BoardRestarted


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


class LinkMachine:
    """The host's side of the protocol as a state machine; one thread at a time (the transport's lock)."""

    def __init__(self, port_name: str = "the arm", max_in_flight: int = 2, max_attempts: int = MAX_ATTEMPTS,
                 probe_after_s: float = PROBE_AFTER_S) -> None:
        if max_in_flight < 1:
            raise ValueError("max_in_flight must be at least 1")
        if max_attempts < 1:
            raise ValueError("max_attempts must be at least 1")
        self.port_name = port_name
        self.max_in_flight = max_in_flight
        self.max_attempts = max_attempts
        self.probe_after_s = probe_after_s
        self.dialect: Dialect = MARLIN_3  # until the firmware says otherwise (set_dialect)
        self.stats = LinkStats()
        self.reply_slots = ReplySlots()  # 4.x's G/M reply slots as the host counts them
        self.connected = False
        self.closed = False
        self.untracked_unanswered = 0  # lines sent without an id whose bare reply has not come yet
        self.untracked_replies = 0  # bare replies to such lines, ever
        self._now = 0.0  # the time the current input came with
        self._queue: collections.deque[PendingCommand] = collections.deque()
        self._first: collections.deque[PendingCommand] = collections.deque()  # go before the queue: urgent, probes
        self._in_flight: collections.OrderedDict[int, PendingCommand] = collections.OrderedDict()
        # Ids given up on (sent again, or failed): a late reply to one still ends its command, once.
        self._retired: collections.OrderedDict[int, PendingCommand] = collections.OrderedDict()
        self._last_of_kind: dict[str, int] = {}  # kind -> seq of the last command of it sent
        self._realtime_acks: list[float] = []  # until when each realtime byte's bare `ok` may still come
        self._seq = 0
        self._next_id = 1
        self._splice_head = ""  # the first part of a line that a report cut in two
        self._boot_expected = False  # a start-up banner now would be the open's, not a restart
        self._events: list[Event] = []

    # ---- what comes out ----
    def drain(self) -> list[Event]:
        """The events since the last drain, in the order they happened."""
        events, self._events = self._events, []
        return events

    def in_flight(self) -> list[PendingCommand]:
        """Commands written and waiting for their reply, oldest first."""
        return list(self._in_flight.values())

    # ---- the port ----
    def set_dialect(self, dialect: Dialect) -> None:
        """Speak as ``dialect``'s firmware does (the driver sets it from ``P2203``)."""
        self.dialect = dialect
        if dialect.reply_slots:
            self.reply_slots = ReplySlots(dialect.reply_slots)

    def port_opened(self, now: float) -> None:
        self._now = now
        self.connected = True
        self._boot_expected = True  # opening the port resets the board (DTR): its banner follows

    def port_lost(self, reason: str, now: float, unwritten: PendingCommand | None = None) -> None:
        """Every command waiting fails at once (``unwritten``: the line whose write failed, too)."""
        self._now = now
        self.connected = False
        for command in [*self._in_flight.values(), *self._first, *self._queue]:
            self._finish(command, Outcome.FAILED, f"serial link lost ({reason})")
        if unwritten is not None:
            self._finish(unwritten, Outcome.FAILED, reason)
        self._in_flight.clear()
        self._first.clear()
        self._queue.clear()
        self.untracked_unanswered = 0

    def close(self) -> None:
        """The link is ending: nothing more is taken or sent again (``port_lost`` ends what waits)."""
        self.closed = True

    # ---- commands in ----
    def submit(self, command: PendingCommand, now: float, urgent: bool = False) -> None:
        """Take a command to send, in order, at most ``max_in_flight`` unanswered at a time.
        ``urgent`` (a stop): it goes ahead of everything queued, beyond ``max_in_flight`` (still
        within the receive buffer), and the queued commands it undoes are called off. A line without
        an id (``command.untracked``) goes at once when nothing is queued before it."""
        self._now = now
        if self.closed or not self.connected:
            detail = f" ({self.stats.last_error})" if self.stats.last_error else ""
            self._finish(command, Outcome.FAILED, f"serial port {self.port_name} is not connected{detail}")
            return
        if urgent:
            undone = set(command.spec.undoes) | {command.spec.kind}
            called_off = [c for c in self._queue if c.spec.kind in undone]
            for queued in called_off:
                self._forget(queued)
                self._finish(queued, Outcome.FAILED, f"called off before it was sent: {command.code} came first",
                             said=False)
            if called_off:  # what the stop meant to do: one line, not one per move
                log.info("%s called off %d queued command(s)", command.code, len(called_off))
            if self._fits(command):
                self._first.append(command)
            else:
                self._queue.appendleft(command)
        elif command.untracked and not self._queue:
            self._first.append(command)
        else:
            self._queue.append(command)

    def next_line(self, now: float) -> PendingCommand | None:
        """The command to write now, given its id and deadline (its ``line`` is what to write), or
        None: nothing may go yet. The transport writes it, then says ``written`` or ``port_lost``."""
        self._now = now
        if not self.connected:
            return None
        if self._first:
            command = self._first.popleft()
        elif (self._queue and self._busy() < self.max_in_flight and self._fits(self._queue[0])
              and self._queue[0].not_before <= now):
            command = self._queue.popleft()
        else:
            return None
        self._give_line(command)
        return command

    def resend_due_at(self) -> float | None:
        """When the next queued command's backoff ends, if that alone holds it back."""
        if self._queue and self._queue[0].not_before > self._now:
            return self._queue[0].not_before
        return None

    def written(self, command: PendingCommand) -> None:
        """The command's line went out whole."""
        if self.dialect.reply_slots and self.dialect.order_class(command.code) == "sync":
            self.reply_slots.take()
        if command.probe:
            self.stats.probes += 1
        else:
            self.stats.sent += 1
        if command.untracked:
            self.untracked_unanswered += 1
            self._finish(command, Outcome.SENT, "written without an id")

    def realtime_written(self, undoes: tuple[str, ...], now: float) -> None:
        """A realtime byte went out (4.x acts on it anywhere in the input); ``undoes``: the kinds of
        command it makes unsafe to resend (a stop: motion)."""
        self._now = now
        self._seq += 1
        for kind in undoes:
            self._last_of_kind[kind] = self._seq
        if self.dialect.split_classes:  # 4.x prints a bare `ok` for 0x18 (most often), `!` and `~`
            self._realtime_acks.append(now + REALTIME_ACK_S)

    def presume_done(self, command: PendingCommand, evidence: str, now: float) -> None:
        """The caller has seen the command's effect (``evidence``, in words) where its reply would
        have come by now: the reply is lost; the command counts as acknowledged, is never sent again
        and frees its place in flight."""
        self._now = now
        if command.ended:
            return
        self.stats.presumed += 1
        log.info("%s: its reply did not come, but %s: taken as done", command.line, evidence)
        self._forget(command)
        self._finish(command, Outcome.ACKNOWLEDGED, f"reply lost; {evidence}")

    def replies_settled(self) -> int:
        """Every reply to a line without an id that is still to come has come (4.x's slots brought
        in step): the rest were lost on the way; how many."""
        lost, self.untracked_unanswered = self.untracked_unanswered, 0
        return lost

    # ---- the time passing ----
    def tick(self, now: float) -> None:
        """Time out unanswered commands; probe a lone late one."""
        self._now = now
        if not self.connected:
            return
        for command in [c for c in self._in_flight.values() if now > c.deadline]:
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
                or not self._in_flight or any(c.probe for c in self._first):
            return
        probes = sum(c.probe for c in self._in_flight.values())
        last = next(reversed(self._in_flight.values()))
        if probes >= MAX_PROBES or now - last.sent_at < self.probe_after_s * 2 ** probes:
            return
        code = self.dialect.probe_for(last.code)
        if code is not None:
            probe = PendingCommand(code, code, DEFAULT_TIMEOUT_S, probe=True)
            if self._fits(probe):
                self._first.append(probe)

    # ---- lines in ----
    def receive(self, line: str, now: float) -> None:
        """One line as it came from the arm, without its line end."""
        self._now = now
        continued = line[:1] == " "  # 4.x: the rest of a reply slot's text (``reply_slots.py``)
        line = line.strip()
        if line == HOLD_ACK and self._realtime_ack_due():
            return
        if not line:
            if self._splice_head:  # the report cut in just before the line's end: the head is whole
                line, self._splice_head = self._splice_head, ""
                self.receive(line, now)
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
            self._empty_reply(int(empty.group(1)))
            return
        spliced = _SPLICED_REPORT.search(line)
        if spliced and spliced.start() > 0 and line[0] in "$o@":
            self.stats.spliced += 1
            self._splice_head = line[:spliced.start()]
            line = spliced.group(0)
        try:
            parsed = parse_reply_line(line)
        except ProtocolError:
            self._garbled(line)
            return
        if isinstance(parsed, Report) and parsed.kind == ReportKind.STARTED and not parsed.payload:
            self._board_restarted()  # 4.x's start: `@1`
        elif isinstance(parsed, Report):
            self.stats.reports += 1
            self._events.append(ReportArrived(parsed))
        elif isinstance(parsed, Reply):
            self._reply(parsed, line, continued)
        elif isinstance(parsed, Echo) and parsed.text.startswith("echo:Unknown command"):
            self._unknown(parsed.text)
        elif isinstance(parsed, Echo) and parsed.text == MARLIN_3.boot_banner:
            self._board_restarted()
        elif isinstance(parsed, Echo) and parsed.text.startswith("E23"):
            self._buffer_full()

    def _garbled(self, line: str) -> None:
        """A line that is not protocol: if it still names a command's id, that reply is lost."""
        self.stats.bad_lines += 1
        log.warning("garbled line from the arm: %r", line)
        match = _REPLY_ID.match(line)
        if match:
            command = self._in_flight.get(int(match.group(1)))
            if command is not None:
                self._lost(command, f"its reply came garbled ({line!r})")

    def _reply(self, reply: Reply, line: str, continued: bool) -> None:
        if reply.id is None and reply.ok and self._realtime_ack_due():
            log.debug("realtime acknowledgement from the arm: %r", line)  # 4.x's `ok` for 0x18, `~`, `!`
            return
        if reply.id is None and self.untracked_unanswered > 0:
            self.untracked_unanswered -= 1  # the reply to a line sent without an id
            self.untracked_replies += 1
            self.reply_slots.print_line(continued)
            if not reply.ok:
                self.stats.rejected += 1
                log.warning("a line sent without an id was refused: %r", line)
            return
        if reply.id is None and reply.ok and self.dialect.split_classes:
            log.debug("realtime acknowledgement from the arm: %r", line)
            return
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
            if not late.ended and reply_problem(late.code, reply) is None:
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
            assert reply.error is not None  # parse_reply_line: a reply not accepted always has an E<code>
            self.stats.errors_by_code[reply.error] = self.stats.errors_by_code.get(reply.error, 0) + 1
            self._finish(command, Outcome.REJECTED, f"firmware error {error_in_words(reply.error)}", reply)

    def _empty_reply(self, command_id: int) -> None:
        """4.x answers a G-code error (a missing F, a bad word) with the bare id."""
        command = self._in_flight.get(command_id)
        if command is None:
            self.stats.bad_lines += 1
            return
        self._forget(command)
        self._finish(command, Outcome.REJECTED, "the firmware refused it without an error code (a G-code error)")

    def _buffer_full(self) -> None:
        """4.x's `E23 buffer full` (no id): the newest G/M command was not queued."""
        self.reply_slots.refused()
        newest = [c for c in self._in_flight.values() if self.dialect.order_class(c.code) == "sync"]
        if newest:
            self._lost(max(newest, key=lambda c: c.seq), "the firmware's command queue was full (E23)")

    def _unknown(self, text: str) -> None:
        """3.x's ``echo:Unknown command: "<line>"``: the command whose text it is was not known; one
        whose text is only part of it arrived merged with another line (a reset or a lost line end
        between them) and did not run; a fragment of no command in flight concerns none."""
        for command in list(self._in_flight.values()):
            if f'"{command.body}"' in text:
                self._forget(command)
                self._finish(command, Outcome.FAILED, f"the firmware does not know {command.code}")
                return
            if command.body in text:
                self._lost(command, f"its line arrived merged with another ({text!r})")
                return
        self.stats.bad_lines += 1
        log.warning("the firmware did not know a line that is no command in flight: %r", text)

    def _realtime_ack_due(self) -> bool:
        """Whether a bare ``ok`` now is a realtime byte's (printed from the interrupt, before any
        reply the main loop prints after it), not the reply to a line sent without an id."""
        self._realtime_acks = [until for until in self._realtime_acks if until > self._now]
        if not self._realtime_acks:
            return False
        self._realtime_acks.pop(0)
        return True

    def _board_restarted(self) -> None:
        """The start-up banner: every command in flight is gone with the board's RAM, and the
        settings must be made again (the transport's connect hooks, on ``BoardRestarted``)."""
        expected, self._boot_expected = self._boot_expected, False  # the port's open resets the board once
        if expected:
            log.info("the arm's board started (opening its port resets it): its settings follow")
        else:
            log.warning("the arm's board restarted by itself (its reset button, or the power dipped): what was in "
                        "flight fails, its settings are restored")
        self.stats.board_resets += 1
        self.untracked_unanswered = 0  # their replies went with the board's RAM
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
        for command in [c for c in (*self._first, *self._queue) if c.spec.resend is not Resend.ALWAYS]:
            self._forget(command)
            self._finish(command, Outcome.FAILED, "the board restarted before it was sent")
        self._events.append(BoardRestarted(expected))

    # ---- what is in flight ----
    def _give_line(self, command: PendingCommand) -> None:
        """Give the command its id and deadline: it is written next."""
        self._seq += 1
        command.seq, command.sent_at = self._seq, self._now
        if command.untracked:
            command.line = command.body
            return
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

    def _take_id(self) -> int:
        for _ in range(MAX_ID):
            candidate = self._next_id
            self._next_id = 1 if self._next_id >= MAX_ID else self._next_id + 1
            if candidate not in self._in_flight:
                self._retired.pop(candidate, None)
                return candidate
        raise RuntimeError("no free command id")

    def _fits(self, command: PendingCommand) -> bool:
        """Whether the command's bytes fit the board's receive buffer beside what may still wait
        there unread: every command in flight but the oldest (where the firmware has surely taken
        it: ``Dialect.oldest_taken``) and those its queue takes in while it runs. A lone command
        always goes."""
        if not self._in_flight:
            return True
        in_order = sorted(self._in_flight.values(), key=lambda c: c.seq)
        # 3.x: a report may hold the loop before it takes the oldest, but not for long
        oldest_taken = self.dialect.oldest_taken or self._now - in_order[0].sent_at > OLDEST_TAKEN_AFTER_S
        waiting = in_order[int(oldest_taken) + self.dialect.reads_ahead:]
        unread = sum(len(c.line) + 1 for c in waiting)
        return unread + len(command.body) + len(f"#{MAX_ID} \n") <= self.dialect.rx_bytes

    def _busy(self) -> int:
        """Commands holding a slot; a probe (a dozen bytes) may come on top."""
        return sum(not c.probe for c in self._in_flight.values())

    def _lost(self, command: PendingCommand, reason: str) -> None:
        """The command's reply will not come: send it again where that is safe, else fail it,
        saying that it may have run."""
        self._forget(command)
        if command.probe:
            return  # a probe has done its job, or the next one will
        why_not = self._why_not_resend(command)
        if why_not is None:
            self.stats.resent += 1
            log.info("%s: %s; sending it again", command.line, reason)
            command.not_before = self._now + RESEND_BACKOFF_S * 2 ** (command.attempts - 1)
            self._queue.appendleft(command)
            return
        command.maybe_ran = True
        self._finish(command, Outcome.FAILED, f"{reason}; not sent again: {why_not}")

    def _why_not_resend(self, command: PendingCommand) -> str | None:
        spec = command.spec
        if self.closed or not self.connected:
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
        self._retired[command.id] = command
        while len(self._retired) > RETIRED_IDS_KEPT:
            self._retired.popitem(last=False)
        for waiting in (self._queue, self._first):
            if any(c is command for c in waiting):
                waiting.remove(command)  # a command is one object (eq=False): remove() finds it alone

    def _finish(self, command: PendingCommand, outcome: Outcome, reason: str, reply: Reply | None = None,
                said: bool = True) -> None:
        """End the command once; a rejection or failure is counted and (``said``) logged."""
        if command.ended:
            return
        command.outcome, command.reason, command.reply = outcome, reason, reply
        command.answered_at = self._now
        self._events.append(Ended(command))
        if command.probe:
            return
        if outcome is Outcome.ACKNOWLEDGED:
            self.stats.acknowledged += 1
        elif outcome is Outcome.REJECTED:
            self.stats.rejected += 1
            log.warning("%s rejected: %s", command.line, reason)
        elif outcome is Outcome.FAILED:
            self.stats.failed += 1
            self.stats.last_error = f"{command.line}: {reason}"
            if said:
                log.warning("%s failed: %s", command.line, reason)
