"""The simulated arm's serial port: a real pseudo-terminal served like the board behind a USB cable.

Opening the port resets the board (the Arduino's DTR line): the firmware boots again, prints its
start lines, and bytes that arrive meanwhile are lost or wait, as its generation does. Input side:
bytes enter the firmware's receive buffer (``RX_BYTES``); whole lines move from it into the command
queue (``QUEUE_SLOTS``) while the command loop reads; while a command holds the loop nothing is read
(3.2.0: a G0 waiting for planner space, ``G2203``, ``G2004``, ``M17``'s delay; 4.x: a linear move
waiting for planner space); bytes that arrive while the receive buffer is full are lost. With
``line_timing`` every byte takes its 115200-baud time (10 bits) in both directions, and a report
printed from an interrupt can land inside another line.
"""
from __future__ import annotations

import collections
import errno
import os
import pty
import random
import re
import select
import threading
import time
import tty
from dataclasses import dataclass
from pathlib import Path

from swiftpro_ros.errors import SimulatorError
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.firmware_v3 import Firmware3
from swiftpro_ros.sim.firmware_v4 import Firmware4
from swiftpro_ros.sim.interpreter import Execution, Interpreter

BAUD = 115200
BYTE_TIME_S = 10.0 / BAUD
REPORT_PERIOD_S = 0.005
WIRE_CHUNK_BYTES = 4  # with line timing a line goes out in pieces, so an interrupt's line can cut in
DEFAULT_FIRMWARE = "3.2.0"


def firmware_for(version: str) -> type[Interpreter]:
    """The interpreter class of a firmware version (``3.2.0`` or ``4.10.0``)."""
    known = {cls.VERSION: cls for cls in (Firmware3, Firmware4)}
    if version not in known:
        raise ValueError(f"unknown firmware {version!r}: choose one of {', '.join(sorted(known))}")
    return known[version]


@dataclass
class Faults:
    """Fault injection for reliability tests (all off by default)."""

    garble_probability: float = 0.0  # per outgoing line: one character is replaced
    drop_probability: float = 0.0  # per outgoing line: it is never sent
    reply_delay_s: float = 0.0  # extra delay before every reply
    disconnect_after: int | None = None  # unplug the USB cable after this many commands ...
    reconnect_after_s: float = 1.0  # ... and plug it back in after this long (same --link path)
    seed: int = 0
    disconnect_every: int | None = None  # unplug after every this many commands (a flaky cable)
    drop_pattern: str | None = None  # every outgoing line this regular expression matches is lost ...
    drop_matches: tuple[int, ...] = ()  # ... or only these of its matches (PortStats.pattern_matches: 1, 2, ...)


@dataclass
class PortStats:
    lines_received: int = 0
    bytes_dropped: int = 0  # arrived while the receive buffer was full
    bytes_lost_at_boot: int = 0  # arrived while the bootloader had the line
    lines_sent: int = 0
    lines_garbled: int = 0
    lines_not_sent: int = 0
    disconnects: int = 0
    resets: int = 0  # boots after a port open (DTR)
    lines_dropped_by_stop: int = 0  # queued commands a quick stop threw away
    pattern_matches: int = 0  # outgoing lines Faults.drop_pattern matched


def faulted(line: str, faults: Faults, rng: random.Random, stats: PortStats) -> str | None:
    """``line`` (without its end) as a faulty cable delivers it to the client: None when it is
    dropped, one character replaced when it is garbled (``faults``' odds; counted in ``stats``)."""
    matched = faults.drop_pattern is not None and re.search(faults.drop_pattern, line) is not None
    if matched:
        stats.pattern_matches += 1
    if (faults.drop_probability and rng.random() < faults.drop_probability) or \
            (matched and (not faults.drop_matches or stats.pattern_matches in faults.drop_matches)):
        stats.lines_not_sent += 1
        return None
    if faults.garble_probability and rng.random() < faults.garble_probability and line:
        i = rng.randrange(len(line))
        line = line[:i] + rng.choice("#$@%&*~?") + line[i + 1:]
        stats.lines_garbled += 1
    return line


def check_link(link_path: Path | None) -> None:
    """``SimulatorError`` when the link cannot be ours: its folder is missing, or it is another live
    simulator's link or a file of some other kind."""
    if not link_path:
        return
    if not link_path.parent.is_dir():
        raise SimulatorError(f"no folder {link_path.parent} for the link {link_path}")
    if link_path.is_symlink() and link_path.exists():
        raise SimulatorError(f"{link_path} is the link of a port that is open ({os.readlink(link_path)}): another "
                             "simulator? Choose another --link (or remove it if none runs)")
    if link_path.exists() and not link_path.is_symlink():
        raise SimulatorError(f"{link_path} exists and is no link: not replaced")


def open_pty(link_path: Path | None) -> tuple[int, str]:
    """A raw pty's master and its device's path, linked from ``link_path`` (atomically)."""
    master, slave = pty.openpty()
    tty.setraw(slave)  # a serial line: no echo, no line editing, no CR/LF translation
    device_path = os.ttyname(slave)
    os.close(slave)  # held only by the client, so that its open and close can be seen (POLLHUP)
    if link_path:
        tmp = link_path.with_name(f".{link_path.name}.tmp")
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(device_path)
        os.replace(tmp, link_path)
    return master, device_path


def remove_link(link_path: Path | None, device_path: str) -> None:
    """Our link only: another simulator may have taken the name since."""
    if link_path and link_path.is_symlink() and os.readlink(link_path) == device_path:
        link_path.unlink()


class SimulatedPort:
    """Serves a ``SimulatedArm`` running ``firmware`` on a pty; ``device_path`` is what a client opens."""

    def __init__(self, arm: SimulatedArm, link_path: str | os.PathLike[str] | None = None,
                 line_timing: bool = False, faults: Faults | None = None,
                 firmware: str = DEFAULT_FIRMWARE) -> None:
        self.arm = arm
        self.firmware: Interpreter = firmware_for(firmware)(arm)
        self.link_path = Path(link_path) if link_path else None
        self.line_timing = line_timing
        self.faults = faults or Faults()
        self.stats = PortStats()
        self._random = random.Random(self.faults.seed)
        self._rx = bytearray()
        self._partial = bytearray()  # the start of a line longer than the buffer, already taken from it
        self._commands_queued: collections.deque[str] = collections.deque()
        self._cond = threading.Condition()
        self._holding = False  # the command loop is held by a command that reads nothing meanwhile
        self._reading = False  # lines move from the receive buffer into the command queue
        self._booting = True  # bytes are lost: the bootloader has the line
        self._reset = threading.Event()
        self.started = threading.Event()  # the firmware's command loop runs (cleared by a reset)
        self._replies: list[tuple[float, int, str | None]] = []  # (send at, order, line) for deferred replies
        self._reply_order = 0
        self._write_lock = threading.Lock()  # one line at a time on the wire
        self._wire_lock = threading.Lock()  # one chunk at a time (an interrupt's line takes only this)
        self._stop = threading.Event()
        self._connected = threading.Event()  # a client has the port open
        self._threads: list[threading.Thread] = []
        self._master = -1
        self.device_path = ""
        self.commands_run = 0  # commands the firmware ran since the port was made
        self._rx_clock = self._tx_clock = 0.0
        # (time.monotonic() when the line's last byte arrived, line) for every line, when enabled.
        self.line_log: list[tuple[float, str]] | None = None

    # ---- life cycle ----
    def start(self) -> str:
        """Open the pty (and make the link); ``SimulatorError`` when the link cannot be ours: its
        folder is missing, or it is another live simulator's link or a file of some other kind."""
        check_link(self.link_path)
        self._open_port()
        for target, name in ((self._read_loop, "sim-rx"), (self._firmware_loop, "sim-firmware"),
                             (self._report_loop, "sim-reports")):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)
        return self.device_path

    def stop(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._close_port()
        self._remove_link()

    def _remove_link(self) -> None:
        remove_link(self.link_path, self.device_path)

    def summary(self) -> str:
        st = self.stats
        return (f"{st.lines_received} lines received, {st.bytes_dropped} bytes dropped (receive buffer full), "
                f"{st.lines_sent} lines sent")

    def wait_started(self, timeout_s: float) -> None:
        """Block until a client has opened the port and the firmware has booted."""
        if not self.started.wait(timeout_s):
            raise TimeoutError(f"the simulated board did not start within {timeout_s} s")

    def __enter__(self) -> SimulatedPort:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _open_port(self) -> None:
        self._master, self.device_path = open_pty(self.link_path)

    def _close_port(self) -> None:
        self._connected.clear()
        if self._master >= 0:
            try:
                os.close(self._master)
            except OSError:
                pass
        self._master = -1

    def unplug(self, for_seconds: float) -> None:
        """Simulate pulling the USB cable: the port disappears, then a new one takes its place."""
        self.stats.disconnects += 1
        with self._write_lock, self._wire_lock:
            self._close_port()
            self._remove_link()

        def plug_back() -> None:
            if not self._stop.wait(for_seconds):
                with self._write_lock, self._wire_lock:
                    self._open_port()

        threading.Thread(target=plug_back, name="sim-replug", daemon=True).start()

    # ---- input: pty -> receive buffer ----
    def _read_loop(self) -> None:
        poller_of: dict[int, select.poll] = {}
        while not self._stop.is_set():
            master = self._master
            if master < 0:
                time.sleep(0.01)
                continue
            poller = poller_of.get(master)
            if poller is None:
                poller = poller_of[master] = select.poll()
                poller.register(master, select.POLLIN)
            try:
                events = poller.poll(50)
            except OSError:
                time.sleep(0.01)
                continue
            hung_up = any(flags & select.POLLHUP for _, flags in events)
            if hung_up:
                if self._connected.is_set():
                    self._connected.clear()  # the client closed the port
                time.sleep(0.01)
                continue
            if not self._connected.is_set():
                self._connected.set()  # a client opened the port: DTR resets the board
                self.reset_board()
            if not events:
                continue
            try:
                data = os.read(master, 16 if self.line_timing else 4096)
            except OSError as error:
                if error.errno in (errno.EBADF, errno.EIO):
                    time.sleep(0.01)
                    continue
                raise
            for byte in data:
                if self.line_timing:
                    self._rx_clock = self._pace(self._rx_clock, 1)
                self._receive_byte(byte)

    def reset_board(self) -> None:
        """The board restarts (a port open's DTR, the reset button, a brown-out): it boots again."""
        self.stats.resets += 1
        with self._cond:
            self._booting, self._reading = True, False
            self._rx.clear()
            self._partial.clear()
            self._commands_queued.clear()
            self._replies.clear()
            self.started.clear()
            self._reset.set()
            self._cond.notify_all()

    @staticmethod
    def _pace(clock: float, n_bytes: int) -> float:
        """Wait until n more bytes have had their line time; the schedule absorbs sleep overshoot."""
        now = time.monotonic()
        start = clock if clock > now - 0.001 else now  # an idle line starts a new schedule
        due = start + n_bytes * BYTE_TIME_S
        delay = due - now
        if delay > 0:
            time.sleep(delay)
        return due

    def _receive_byte(self, byte: int) -> None:
        if not self._booting:
            printed = self.firmware.realtime(byte)
            if printed is not None:
                for line in printed:
                    self._send(line, from_interrupt=True)
                if byte in self.firmware.INPUT_FLUSH_BYTES:
                    with self._cond:  # the re-initialisation after a reset byte flushes the input
                        self._rx.clear()
                return
        with self._cond:
            if self._booting:
                self.stats.bytes_lost_at_boot += 1
                return
            # A firmware that is reading keeps up with the line; only one that is held, or whose
            # command queue is full, lets bytes pile up in the receive buffer.
            if len(self._rx) >= self.firmware.RX_BYTES and self._reading and b"\n" not in self._rx:
                # A line longer than the buffer: the firmware's reader takes its characters as they
                # come (up to its command size, the rest is dropped).
                room = max(0, self.firmware.MAX_LINE - len(self._partial))
                self._partial += self._rx[:room]
                self._rx.clear()
            while len(self._rx) >= self.firmware.RX_BYTES and self._reading and not self._queue_full() \
                    and not self._stop.is_set():
                self._cond.wait(0.01)
            if len(self._rx) >= self.firmware.RX_BYTES:
                self.stats.bytes_dropped += 1
                return
            self._rx.append(byte)
            if byte == 0x0A:
                if self.line_log is not None:
                    start = self._rx.rfind(b"\n", 0, len(self._rx) - 1) + 1
                    self.line_log.append((time.monotonic(), self._rx[start:-1].decode(errors="replace").strip()))
                self._pull_lines()
                self._cond.notify_all()

    def _queue_full(self) -> bool:
        return len(self._commands_queued) >= self.firmware.QUEUE_SLOTS - (1 if self._holding else 0)

    def _pull_lines(self) -> None:
        """Move whole lines from the receive buffer into the command queue (with ``_cond`` held)."""
        while self._reading and b"\n" in self._rx and not self._queue_full():
            end = self._rx.index(b"\n")
            raw = bytes(self._partial + self._rx[:end])[: self.firmware.MAX_LINE]
            self._partial.clear()
            del self._rx[: end + 1]
            line = raw.decode("ascii", errors="replace").strip()
            if line:
                self._commands_queued.append(line)
        self._cond.notify_all()

    def _next_line(self) -> str | None:
        with self._cond:
            while not self._commands_queued:
                if self._stop.is_set() or self._reset.is_set():
                    return None
                self._pull_lines()
                if not self._commands_queued:
                    self._cond.wait(0.05)
            return self._commands_queued.popleft()

    # ---- the firmware's command loop ----
    def _firmware_loop(self) -> None:
        while not self._stop.is_set():
            if self._reset.is_set():
                self._boot()
                continue
            if not self._connected.is_set() and not self._commands_queued:
                self._stop.wait(0.02)
                continue
            line = self._next_line()
            if line is None:
                continue
            self.stats.lines_received += 1
            execution = self.firmware.receive_line(line)
            if execution is not None:
                self._run(execution)

    def _boot(self) -> None:
        with self._cond:
            self._reset.clear()
            self._booting, self._reading = True, False
        for i, (delay, line) in enumerate(self.firmware.boot()):
            if self._stop.wait(self.arm.real_delay(self.arm.now() + delay)) or self._reset.is_set():
                return
            if i == 0 and self.firmware.KEEPS_BYTES_DURING_INIT:
                with self._cond:
                    self._booting = False  # the bootloader has handed over; bytes now wait in the buffer
            if line:
                self._send(line)
        with self._cond:
            self._booting, self._reading = False, True
            self._pull_lines()
        self.firmware.started()
        self.started.set()

    def _run(self, execution: Execution) -> None:
        if execution.send_at is not None and not execution.blocks and not execution.when_idle:
            with self._cond:  # answered later, in order, while the loop goes on (4.x)
                self._reply_order += 1
                self._replies.append((execution.send_at, self._reply_order, execution.reply))
            return
        if execution.blocks and execution.send_at is not None:
            with self._cond:
                self._holding = True
                self._reading = execution.reads_while_blocked
                self._cond.notify_all()
            while not self._stop.is_set() and not self._reset.is_set():
                wait = self.arm.real_delay(execution.send_at)
                if wait <= 0:
                    break
                self._stop.wait(min(wait, 0.02))
            with self._cond:
                self._holding, self._reading = False, True
                self._pull_lines()
            if self._reset.is_set():
                return
        if self.faults.reply_delay_s:
            self._stop.wait(self.faults.reply_delay_s)
        if execution.when_idle:
            # Answered once no motion is left, as the firmware keeps and prints them (4.x's G/M).
            with self._cond:
                self.firmware.hold_reply(execution.reply)
                due = [] if self.firmware.busy() else self.firmware.idle_replies()
            for line in due:
                self._send(line)
            self._count_command()
            return
        if execution.reply is not None:
            self._send(execution.reply)
        if execution.drops_queued:
            with self._cond:
                self.stats.lines_dropped_by_stop += len(self._commands_queued)
                self._commands_queued.clear()
        self._count_command()

    def _count_command(self) -> None:
        self.commands_run += 1
        every = self.faults.disconnect_every
        if (self.faults.disconnect_after is not None and self.commands_run == self.faults.disconnect_after) or \
                (every and self.commands_run % every == 0):
            # Pulled just after the Nth reply left: give the client a moment to read it, since
            # closing a pty discards what is still in its buffer.
            self._stop.wait(0.05)
            self.unplug(self.faults.reconnect_after_s)

    # ---- output ----
    def _report_loop(self) -> None:
        while not self._stop.wait(REPORT_PERIOD_S):
            with self._cond:
                booting = self._booting or self._reset.is_set()
                now = self.arm.now()
                due = [line for _, _, line in sorted(r for r in self._replies if r[0] <= now)]
                self._replies = [r for r in self._replies if r[0] > now]
                if not self.firmware.busy():
                    due += self.firmware.idle_replies()
            if booting:
                continue
            for line in due:
                if line is not None:
                    self._send(line)
            for line in self.firmware.poll_reports():
                if line.startswith("@9"):
                    # Printed from the stepper interrupt the moment the planner runs dry: into the
                    # middle of whatever the main loop is printing.
                    threading.Thread(target=self._send, args=(line, True), daemon=True).start()
                else:
                    self._send(line)

    def _send(self, line: str, from_interrupt: bool = False) -> None:
        delivered = faulted(line, self.faults, self._random, self.stats)
        if delivered is None:
            return
        line = delivered
        data = (line + self.firmware.LINE_END).encode("ascii", errors="replace")
        if from_interrupt:
            self._write(data)  # printed from the stepper interrupt: it does not wait for a line to end
        else:
            with self._write_lock:
                step = WIRE_CHUNK_BYTES if self.line_timing else len(data)
                for i in range(0, len(data), step):
                    if not self._write(data[i:i + step]):
                        return
        self.stats.lines_sent += 1

    def _write(self, data: bytes) -> bool:
        with self._wire_lock:
            if not self._connected.is_set() or self._master < 0:
                return False
            try:
                os.write(self._master, data)
            except OSError:
                return False
            if self.line_timing:
                due = self._tx_clock = max(self._tx_clock, time.monotonic()) + len(data) * BYTE_TIME_S
        if self.line_timing:  # the bytes' line time, outside the lock: an interrupt's line may cut in
            time.sleep(max(0.0, due - time.monotonic()))
        return True
