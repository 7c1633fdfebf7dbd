"""A serial client that speaks exactly what the maker's uArm-Python-SDK 2.0 sends and expects.

``#n`` ids from 1 to 9999, at most 2 commands in flight, a reply is a line ``$n`` whose second
token is ``ok`` (anything else is an error), ``@`` lines are reports, 2 s timeout per command.
It stands in for the SDK (which is not on PyPI) when testing the simulator.
"""
from __future__ import annotations

import threading
import time

import serial

TIMEOUT_S = 2.0
MAX_IN_FLIGHT = 2


class SdkClient:
    def __init__(self, port: str, wait_ready: bool = True) -> None:
        self.serial = serial.Serial(port, 115200, timeout=0.05)
        self._next_id = 1
        self._pending: dict[int, list[str] | None] = {}
        self._cond = threading.Condition()
        self.reports: list[str] = []
        self.other_lines: list[str] = []
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._read_loop, daemon=True)
        self._reader.start()
        if wait_ready:  # opening the port reset the board: what the SDK's user does next
            self.waiting_ready()

    def close(self) -> None:
        self._stop.set()
        self._reader.join(timeout=2)
        self.serial.close()

    def __enter__(self) -> SdkClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _read_loop(self) -> None:
        buffer = b""
        while not self._stop.is_set():
            try:
                buffer += self.serial.read(256)
            except (serial.SerialException, OSError):
                return
            while b"\n" in buffer:
                raw, buffer = buffer.split(b"\n", 1)
                line = raw.decode(errors="replace").strip()
                if line.startswith("$"):
                    tokens = line[1:].split(" ")
                    with self._cond:
                        if tokens[0].isdigit() and int(tokens[0]) in self._pending:
                            self._pending[int(tokens[0])] = tokens[1:]
                            self._cond.notify_all()
                elif line.startswith("@"):
                    self.reports.append(line)
                elif line:
                    self.other_lines.append(line)

    def send_async(self, command: str) -> int:
        with self._cond:
            deadline = time.monotonic() + TIMEOUT_S
            while sum(v is None for v in self._pending.values()) >= MAX_IN_FLIGHT:
                if not self._cond.wait(deadline - time.monotonic()):
                    raise TimeoutError("two commands in flight for 2 s")
            command_id = self._next_id
            self._next_id = 1 if self._next_id == 9999 else self._next_id + 1
            self._pending[command_id] = None
        self.serial.write(f"#{command_id} {command}\n".encode())
        return command_id

    def result(self, command_id: int, timeout: float = TIMEOUT_S) -> list[str]:
        """The reply's tokens after ``$n`` (``['ok', ...]`` or ``['E21', ...]``); TimeoutError after 2 s."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._pending.get(command_id) is not None, timeout):
                del self._pending[command_id]
                raise TimeoutError(f"no reply to #{command_id} within {timeout} s")
            return self._pending.pop(command_id)

    def send(self, command: str, timeout: float = TIMEOUT_S) -> list[str]:
        return self.result(self.send_async(command), timeout)

    def waiting_ready(self, timeout: float = 5.0) -> bool:
        """What the SDK's README has a user call after connecting: ask for the power status (P2234)
        until it is on, or an ``@5 V1`` report says so, for up to ``timeout`` s; returns it."""
        start = time.monotonic()
        while time.monotonic() - start < timeout:
            if "@5 V1" in self.reports:
                return True
            try:
                if self.send("P2234", 0.5) == ["ok", "V1"]:
                    return True
            except TimeoutError:
                pass
        return False
