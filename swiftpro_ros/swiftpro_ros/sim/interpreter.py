"""What both simulated firmware generations share: the execution record, the settings a firmware
keeps, and the commands they answer alike. Each generation's own rules live in its module."""
from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Self

import numpy as np

from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Mode, ToolOffset
from swiftpro_ros.protocol.messages import Command, ProtocolError, parse_command
from swiftpro_ros.sim.arm import SimulatedArm, adc_counts

PUMP_GRABBING_COUNTS = 70  # both firmwares: a current sense at or below this (from 10) is "grabbing"


def stored(value: float, fmt: str) -> float | int:
    """``value`` as a C store into a ``struct`` format leaves it: a float stays, an integer wraps to
    its width (lower-case formats signed, as ``b`` and ``h``)."""
    if fmt.endswith("f"):
        return float(value)
    bits = 8 * struct.calcsize(fmt)
    wrapped = int(value) % (1 << bits)
    return wrapped - (1 << bits) if fmt[-1].islower() and wrapped >= 1 << (bits - 1) else wrapped


def pump_status(counts: int) -> int:
    """The pump's state from its current sense in ADC counts, as both firmwares tell it:
    0 not working (below 10), 2 grabbing (up to 70), 1 working."""
    return 0 if counts < 10 else 2 if counts <= PUMP_GRABBING_COUNTS else 1

Result = tuple[str, str, float | None]  # (status "ok" / "E21" / "ok E22", payload, reply time or None)
Handler = Callable[["Interpreter", Command], Result]


@dataclass
class Execution:
    """What running one command produced: the reply line, when it leaves, what the loop does meanwhile."""

    reply: str | None
    send_at: float | None = None  # simulated time; None = at once
    blocks: bool = False  # the command loop runs nothing else until send_at
    reads_while_blocked: bool = False  # serial lines keep filling the command queue meanwhile
    drops_queued: bool = False  # the commands already queued behind it vanish without a reply
    when_idle: bool = False  # the reply waits until no motion is left (4.x's G/M replies)


@dataclass
class FirmwareState:
    """The settings a firmware keeps in RAM; a reset brings back these defaults."""

    wrist_deg: float = 90.0  # last commanded wrist servo angle, degrees
    pump: bool = False
    gripper: bool = False
    mode: Mode = Mode.NORMAL
    tool: ToolOffset = firmware.MODE_OFFSETS[Mode.NORMAL]
    report_interval_s: float = 0.0
    motion_report: bool = False
    buttons_reported: bool = False  # M2213 V0: @4 events instead of the firmware's own actions
    last_target: tuple[float, float, float] | None = None  # mm, the last move's target


class Interpreter:
    """A firmware's command interpreter over a ``SimulatedArm``; subclasses fill ``HANDLERS``."""

    VERSION = ""
    HANDLERS: dict[str, Callable[[Self, Command], Result]] = {}  # a subclass's handlers take an instance of it
    RX_BYTES = 64  # the serial receive buffer
    QUEUE_SLOTS = 4  # whole lines read ahead of the one running
    LINE_END = "\r\n"
    KEEPS_BYTES_DURING_INIT = True  # bytes that arrive after the bootloader wait for the command loop
    INPUT_FLUSH_BYTES: frozenset[int] = frozenset()  # realtime bytes after which the input is flushed
    MAX_LINE = 95  # characters of a line the firmware keeps (Marlin: MAX_CMD_SIZE 96); the rest is lost

    def __init__(self, arm: SimulatedArm) -> None:
        self.arm = arm
        self.state = FirmwareState()
        self.commands_executed = 0
        self._next_report = 0.0
        self._stops_seen = arm.stops()

    def execute(self: Self, command: Command) -> Execution:  # Self: what its handlers take
        """Run one command as the firmware would."""
        with self.arm.lock:
            self.commands_executed += 1
            handler = self.HANDLERS.get(command.code)
            if handler is None:
                return self.unknown(command.code)
            try:
                status, payload, send_at = handler(self, command)
            except ProtocolError:
                status, payload, send_at = "E21", "", None
            return self.shape(command, status, payload, send_at)

    def receive_line(self, line: str) -> Execution | None:
        """One line from the command queue (never empty); None: no reply at all."""
        try:
            command = parse_command(line)
        except ProtocolError:
            body = line.split(" ", 1)[1] if line.startswith("#") and " " in line else line
            return self.unknown(body)
        return self.execute(command)

    def realtime(self, byte: int) -> list[str] | None:
        """A byte acted on as it arrives, anywhere in a line (4.x's ``!``, 0x18 ...): the lines it
        prints; None: an ordinary byte."""
        return None

    def unknown(self, text: str) -> Execution:
        raise NotImplementedError

    def shape(self, command: Command, status: str, payload: str, send_at: float | None) -> Execution:
        raise NotImplementedError

    def boot(self) -> list[tuple[float, str]]:
        """Reset to the defaults; the lines printed while starting, each with its delay (simulated
        seconds after the one before); the command loop runs after the last."""
        raise NotImplementedError

    def poll_reports(self) -> list[str]:
        raise NotImplementedError

    def started(self) -> None:
        """The command loop has begun."""

    def busy(self) -> bool:
        """Replies held until idle (``Execution.when_idle``) wait while this is true."""
        return self.arm.is_moving()

    def hold_reply(self, reply: str | None) -> None:
        """Keep a reply that waits until idle (only a firmware whose executions are ``when_idle``)."""
        raise NotImplementedError(f"firmware {self.VERSION} holds no replies")

    def idle_replies(self) -> list[str]:
        """The held replies printed now that the arm is idle, in the firmware's order."""
        return []

    # ---- shared helpers ----
    def pump_counts(self) -> int:
        """The pump's current sense (A9) in ADC counts while its motor runs."""
        return adc_counts(self.arm.pump_sense_mv(running=True))

    def pump_reading(self) -> int:
        """getPumpStatus / get_pump_status: 0 with the pump's motor off, else by its current sense."""
        return pump_status(self.pump_counts()) if self.state.pump else 0

    def encoder_reading(self) -> np.ndarray:
        """The joint angles (B, L, R) as the firmware computes them from its encoders."""
        return self.arm.encoder_angles()

    def reported_position(self) -> tuple[float, float, float]:
        b, l, r = self.encoder_reading()
        x, y, z = firmware.fk(b, l, r, self.state.tool)
        return float(x), float(y), float(z)

    def planned_xyz(self) -> np.ndarray:
        b, l, r = self.arm.planned_angles()
        return np.array(firmware.fk(b, l, r, self.state.tool), dtype=float)

    def position_report(self, decimals: int) -> str:
        x, y, z = self.reported_position()
        return f"@3 X{x:.{decimals}f} Y{y:.{decimals}f} Z{z:.{decimals}f} R{self.reported_wrist_deg():.{decimals}f}"

    def reported_wrist_deg(self) -> float:
        """The wrist angle in ``@3``: the last commanded one, unless the firmware reads it back."""
        return self.state.wrist_deg

    def interval_reports(self, decimals: int) -> list[str]:
        interval = self.state.report_interval_s
        t = self.arm.now()
        if interval > 0 and t >= self._next_report:
            self._next_report = max(self._next_report + interval, t)
            return [self.position_report(decimals)]
        return []

    def set_report_interval(self, interval: float) -> None:
        self.state.report_interval_s = interval
        self._next_report = self.arm.now() + interval

    def motion_stopped(self) -> bool:
        """True once each time the arm has come to rest since the last call."""
        self.arm.settle()
        stops = self.arm.stops()
        stopped, self._stops_seen = stops > self._stops_seen, stops
        return stopped

    def set_tool(self, mode: Mode | None = None, height: float | None = None, front: float | None = None) -> None:
        tool = firmware.MODE_OFFSETS[mode] if mode is not None else self.state.tool
        if mode is not None:
            self.state.mode = mode
        self.state.tool = ToolOffset(tool.height_mm if height is None else height,
                                     tool.front_mm if front is None else front)


def constant(text: str) -> Handler:
    return lambda fw, c: ("ok", f"V{text}", None)
