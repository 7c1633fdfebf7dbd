"""The link's protocol machine played line by line on a fake clock: what it writes, what it ends."""
from __future__ import annotations

from swiftpro_ros.protocol.dialects import MARLIN_3, Dialect
from swiftpro_ros.protocol.machine import BoardRestarted, Ended, LinkMachine, ReportArrived
from swiftpro_ros.protocol.messages import Report, make_command
from swiftpro_ros.protocol.pending import PendingCommand
from swiftpro_ros.protocol.transport import WATCH_PERIOD_S


class MachineScript:
    """Feeds the machine as the transport does (writes what it lets go after every input; ticks
    every ``WATCH_PERIOD_S`` of fake time) and fails a test at once if a command ends twice."""

    def __init__(self, dialect: Dialect = MARLIN_3, **options) -> None:
        options.setdefault("probe_after_s", 60.0)  # no probe unless a test is about probes
        self.machine = LinkMachine("the scripted port", **options)
        self.machine.set_dialect(dialect)
        self.now = 0.0
        self.machine.port_opened(self.now)
        self._written: list[str] = []
        self.ended: list[PendingCommand] = []
        self.reports: list[Report] = []
        self.restarts: list[bool] = []  # each BoardRestarted's ``expected``

    @property
    def stats(self):
        return self.machine.stats

    def send(self, code: str, timeout_s: float = 2.0, urgent: bool = False, **params) -> PendingCommand:
        return self.submit(PendingCommand(code, make_command(code, None, **params).line(), timeout_s), urgent)

    def send_untracked(self, code: str, **params) -> PendingCommand:
        return self.submit(PendingCommand(code, make_command(code, None, **params).line(), 2.0, untracked=True))

    def submit(self, command: PendingCommand, urgent: bool = False) -> PendingCommand:
        self.machine.submit(command, self.now, urgent)
        self._flush()
        return command

    def realtime(self, undoes: tuple[str, ...] = ()) -> None:
        self.machine.realtime_written(undoes, self.now)

    def arm_says(self, *lines: str) -> None:
        for line in lines:
            self.machine.receive(line, self.now)
            self._flush()

    def elapse(self, seconds: float) -> None:
        """Let ``seconds`` of fake time pass, ticking as the transport's watcher does."""
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now = min(self.now + WATCH_PERIOD_S, end)
            self.machine.tick(self.now)
            self._flush()

    def lines(self) -> list[str]:
        """What the machine let go since the last call."""
        written, self._written = self._written, []
        return written

    def _flush(self) -> None:
        while (command := self.machine.next_line(self.now)) is not None:
            self._written.append(command.line)
            self.machine.written(command)
        for event in self.machine.drain():
            if isinstance(event, Ended):
                assert event.command not in self.ended, f"{event.command.line} ended twice"
                self.ended.append(event.command)
            elif isinstance(event, ReportArrived):
                self.reports.append(event.report)
            elif isinstance(event, BoardRestarted):
                self.restarts.append(event.expected)
