"""A command on its way to the arm, and how it ended: what the link's machine and its caller share."""
from __future__ import annotations

import enum
import threading
from dataclasses import dataclass, field

from swiftpro_ros.protocol.commands import CommandSpec, spec_of
from swiftpro_ros.protocol.messages import Reply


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
    """A command on its way; ``wait()`` returns its reply or raises ``CommandError``.

    The link's machine sets its fields (``ended`` once it has an outcome); the transport then
    wakes whoever waits (``signal_done``): the machine itself has no threads."""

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

    @property
    def ended(self) -> bool:
        """It has its outcome (its waiters may not have been woken yet)."""
        return self.outcome is not Outcome.PENDING

    def signal_done(self) -> None:
        self._done.set()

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
        return self.reply  # None only for a move presumed done (``LinkMachine.presume_done``)
