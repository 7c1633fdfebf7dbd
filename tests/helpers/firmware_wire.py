"""The client's side of a served arm's port, the same for the simulator and the emulated board:
the bytes that came, and waits with timeouts. ``served`` runs either, so a differential test sends
one command stream to both."""
from __future__ import annotations

import re
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import serial

from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.emulated import EmulatedPort
from swiftpro_ros.sim.port import SimulatedPort

KINDS = ("simulator", "emulated")
# the start-up text each image prints, and the last of it (the command loop runs from then on)
START_TEXT = {"3.2.0": ("Marlin 1.1.0-RC7", "@5 V1"), "4.10.0": ("soft ver : V4.10.0", "@1")}


class Wire:
    """A pyserial client on ``path``: ``raw`` holds every byte read, ``text`` their decoding."""

    def __init__(self, path: str) -> None:
        self.serial = serial.Serial(path, 115200, timeout=0.05)
        self.raw = b""

    @property
    def text(self) -> str:
        return self.raw.decode(errors="replace")

    def read_for(self, seconds: float) -> bytes:
        """Everything that comes within ``seconds``."""
        start = len(self.raw)
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.raw += self.serial.read(4096)
        return self.raw[start:]

    def until(self, pattern: str | bytes, timeout_s: float, since: int = 0) -> re.Match:
        """The first match of ``pattern`` in what came from byte ``since`` on (str: in the text)."""
        deadline = time.monotonic() + timeout_s
        while True:
            found = (re.compile(pattern).search(self.raw, since) if isinstance(pattern, bytes)
                     else re.compile(pattern).search(self.text, since))
            if found:
                return found
            if time.monotonic() > deadline:
                raise AssertionError(f"no {pattern!r} within {timeout_s} s; the port said: {self.raw[-400:]!r}")
            self.raw += self.serial.read(4096)

    def send(self, line: str) -> int:
        """Write ``line`` and a line feed; the offset in ``raw`` its answers start after."""
        self.raw += self.serial.read(4096)
        since = len(self.raw)
        self.serial.write(f"{line}\n".encode())
        return since

    def ask(self, number: int, command: str, timeout_s: float = 20.0) -> str:
        """Send ``#n command`` and return its reply line (``$n ...``) without its line end."""
        since = self.send(f"#{number} {command}")
        return self.until(rf"\${number} ([^\r\n]*)\r?\n", timeout_s, since).group(1)

    def ask_raw(self, number: int, command: str, timeout_s: float = 20.0) -> bytes:
        """The reply line's bytes, its line end included (``$n ... CR LF``)."""
        since = self.send(f"#{number} {command}")
        return self.until(rb"\$%d [^\r\n]*\r?\n" % number, timeout_s, since).group(0)

    def close(self) -> None:
        self.serial.close()


@contextmanager
def served(kind: str, firmware: str, folder: Path, arm: SimulatedArm | None = None
           ) -> Iterator[tuple[SimulatedArm, SimulatedPort | EmulatedPort, Wire]]:
    """``arm`` (a nominal one by default) served by the simulator with line timing, or by the
    emulated board running the maker's ``firmware``; the client connected and the loop started."""
    arm = arm or SimulatedArm()
    link = folder / f"tty-{kind}-{firmware}"
    port: SimulatedPort | EmulatedPort
    if kind == "emulated":
        port = EmulatedPort(arm, link, firmware=firmware)
        port.say = lambda line: None  # a loaded machine lags the wall clock; counted in port.lags
    else:
        port = SimulatedPort(arm, link, line_timing=True, firmware=firmware)
    with port:
        wire = Wire(str(port.link_path))
        try:
            wire.until(re.escape(START_TEXT[firmware][1]), 30.0)
            yield arm, port, wire
        finally:
            wire.close()
