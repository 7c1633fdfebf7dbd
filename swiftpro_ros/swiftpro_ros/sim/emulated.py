"""The maker's firmware itself on an emulated board (``sim/board.py``), moving the simulated body.

``EmulatedPort`` serves a pty as ``SimulatedPort`` does, but behind it runs a real firmware image
on an emulated ATmega2560, paced to the wall clock (``time_scale`` times as fast): its UART0 is the
pty, its steppers' steps move ``SimulatedArm``'s body (its imperfect truth, unmodelled errors,
scene and tip switch, hand moves), the body's joints are what its angle sensors read, and the
body's power, tip switch and buttons are its input pins. A client's open of the pty resets the
board, as DTR does on the arm's USB port.

Where the emulation differs from the chip, and why, is listed in docs/board.md.
"""
from __future__ import annotations

import errno
import os
import random
import select
import sys
import threading
import time
from pathlib import Path

import numpy as np

from swiftpro_ros.errors import SimulatorError
from swiftpro_ros.kinematics.firmware import ENCODER_STEP_DEG
from swiftpro_ros.sim.arm import Button, SimulatedArm, wrist_pot_mv
from swiftpro_ros.sim.board import CLOCK_HZ, Board, float_bytes, image_path
from swiftpro_ros.sim.port import Faults, PortStats, check_link, faulted, open_pty, remove_link

CHUNK_S = 0.002  # the board runs in slices this long (emulated time), between exchanges with the body
BEHIND_S = 0.25  # the board lagging the wall clock by more than this is counted, and said
LAG_SAID_EVERY_S = 10.0
BUTTON_CLICK_S, BUTTON_LONG_S = 0.2, 1.5

# What each firmware takes for its sensors' reference: the angle (B, L, R, degrees) at the count
# stored in its EEPROM (3.2.0 uArmCalibration.cpp set A; 4.10.0 uarm_angle.c "point B"), and its
# motors' steps per degree (3.2.0 Configuration.h 320; 4.10.0 uarm_coord_convert.h 80).
REFERENCE_DEG = {"3.2.0": (90.0, 33.154915, 90.231049), "4.10.0": (90.0, 32.758930, 88.980537)}
STEPS_PER_DEG = {"3.2.0": 320.0, "4.10.0": 80.0}
REFERENCE_COUNT = 2048  # stored for every sensor: counts never wrap over the joints' ranges
# Internal EEPROM (both firmwares): the references (three int16, B L R), the work mode, and the
# end-effector's height and front offsets (floats; 4.10.0 takes blank ones as NaN: every move E22).
EEPROM_REFERENCES, EEPROM_MODE, EEPROM_HEIGHT, EEPROM_FRONT = 800, 900, 910, 920
HEIGHT_OFFSET_MM, FRONT_OFFSET_MM = 74.55, 56.65
POWER_MV = 5000  # A5 through its divider from the 12 V supply: far above the 100-count threshold


TCCR4A, OCR4AL, OCR4AH = 0xA0, 0xA8, 0xA9  # Timer4: 4.10.0's wrist servo PWM on OC4A (PH3)
COM4A1 = 0x80


def wrist_angle_deg(board: Board, firmware: str) -> float | None:
    """Where the wrist servo turns for the pulses the firmware drives on PH3, degrees as the firmware
    means them; None before any pulse. 3.2.0: its Servo ISR's software pulses, 600 + 10 us a degree;
    4.10.0: Timer4's PWM (phase and frequency correct, prescaler 8: its high time is OCR4A us),
    0.5 ms at 180 degrees to 2.5 ms at 0 (reversed). Docs/board.md, 4.4."""
    if firmware == "4.10.0":
        if not board.data(TCCR4A) & COM4A1:
            return None
        pulse_us = board.data(OCR4AL) | board.data(OCR4AH) << 8
        return 180.0 - (pulse_us / 1000.0 - 0.5) * 90.0
    pulse_us = board.servo_pulse_us()
    return (pulse_us - 600.0) / 10.0 if pulse_us else None


class EmulatedPort:
    """Serves ``arm``'s body run by the maker's ``firmware`` image on a pty; ``device_path`` is
    what a client opens (``link_path``, when given, links to it)."""

    def __init__(self, arm: SimulatedArm, link_path: str | os.PathLike[str] | None = None,
                 firmware: str = "3.2.0", time_scale: float = 1.0, image: str | os.PathLike[str] | None = None,
                 faults: Faults | None = None) -> None:
        if firmware not in STEPS_PER_DEG:
            raise SimulatorError(f"no emulated board for firmware {firmware} (known: {', '.join(STEPS_PER_DEG)})")
        if time_scale <= 0:
            raise SimulatorError("time_scale must be positive")
        self.arm = arm
        self.firmware = firmware
        self.time_scale = time_scale
        self.image = Path(image) if image else image_path(firmware)
        self.link_path = Path(link_path) if link_path else None
        self.device_path = ""
        self.board: Board | None = None
        self.resets = 0
        self.behind_s = 0.0  # the largest lag behind the wall clock seen
        self.lags = 0  # times the board fell more than BEHIND_S behind
        self._master = -1
        self._connected = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._steps_at_zero = np.zeros(3)  # the steps counted when the motors stood at _motor_zero
        self._motor_zero = np.zeros(3)
        self._buttons: list[tuple[str, int, float]] = []  # (port, bit, release at board time)
        self.started = threading.Event()  # the board runs
        self._board_seconds = 0.0
        self._lag_said_at = -1e9
        self.say = lambda line: print(line, file=sys.stderr, flush=True)  # where falling behind is said
        # A faulty cable (garbled and dropped lines on the way to the client), as SimulatedPort's;
        # the firmware's output is held to its line ends for it. No unplugging: the board has no USB.
        self.faults = faults or Faults()
        if self.faults.disconnect_after is not None or self.faults.disconnect_every is not None or \
                self.faults.reply_delay_s:
            raise SimulatorError("the emulated board's faults are garbled and dropped lines only")
        self.stats = PortStats()
        self._random = random.Random(self.faults.seed)
        self._held = b""  # the firmware's output since its last line end (faults on)
        self._restart_asked = threading.Event()

    # ---- life cycle ----
    def start(self) -> str:
        check_link(self.link_path)
        if not self.image.exists():
            raise SimulatorError(f"no firmware image {self.image}")
        self.board = Board(self.image)
        self._power_up()
        self._master, self.device_path = open_pty(self.link_path)
        self._thread = threading.Thread(target=self._run, name="emulated-board", daemon=True)
        self._thread.start()
        return self.device_path

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._master >= 0:
            os.close(self._master)
            self._master = -1
        remove_link(self.link_path, self.device_path)
        if self.board is not None:
            self._board_seconds = self.board.seconds
            self.board.close()
            self.board = None

    def __enter__(self) -> EmulatedPort:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def summary(self) -> str:
        board_s = self.board.seconds if self.board is not None else self._board_seconds
        return (f"{self.resets} board resets, {board_s:.1f} s of board time; fell more than {BEHIND_S:g} s behind "
                f"the wall clock {self.lags} times (at most {self.behind_s:.2f} s)")

    def wait_started(self, timeout_s: float) -> None:
        if not self.started.wait(timeout_s):
            raise TimeoutError(f"the emulated board did not start within {timeout_s} s")

    # ---- the board's world ----
    def _power_up(self) -> None:
        board = self.board
        assert board is not None  # start() opened it
        board.write_eeprom(EEPROM_REFERENCES, np.array([REFERENCE_COUNT] * 3, dtype="<u2").tobytes())
        board.write_eeprom(EEPROM_MODE, bytes([0]))
        board.write_eeprom(EEPROM_HEIGHT, float_bytes(HEIGHT_OFFSET_MM))
        board.write_eeprom(EEPROM_FRONT, float_bytes(FRONT_OFFSET_MM))
        board.set_pin("E", 2, False)  # no Bluetooth connection (else 3.2.0 moves its port to Serial1)
        board.set_pin("B", 5, True)  # the switch on D11: pump mode, no Bluetooth
        for bit in range(2, 7):  # hardware version V3.3.0 (PJ2..PJ6 low)
            board.set_pin("J", bit, False)
        board.set_adc_mv(9, 0)
        self._motor_zero = self.arm.physical_angles()
        self._steps_at_zero = np.array(board.steps(), dtype=float)
        self._exchange()

    def counts(self) -> tuple[int, int, int]:
        """What the three sensors read: the body's joints (with the encoders' own error) as 12-bit
        counts about the firmware's reference."""
        with self.arm.lock:
            joint = self.arm.joint_angles()
            reading = joint + self.arm.errors.encoder_error_deg(joint) if self.arm.errors.any else joint
        reference = np.array(REFERENCE_DEG[self.firmware])
        counts = np.round((reading - reference) / ENCODER_STEP_DEG) + REFERENCE_COUNT
        return int(counts[0]), int(counts[1]), int(counts[2])

    def press(self, button: Button, long: bool = False) -> None:
        """A base button pressed for a click or a long press (menu PE7, play PE6; low while pressed)."""
        bit = 7 if button == Button.MENU else 6
        assert self.board is not None  # pressed while the port runs
        release = self.board.seconds + (BUTTON_LONG_S if long else BUTTON_CLICK_S)
        self._buttons.append(("E", bit, release))

    def _exchange(self) -> None:
        """Between two slices: the steps move the body, the body sets the sensors and the inputs."""
        board, arm = self.board, self.arm
        assert board is not None  # called from start() and the board's loop only
        enabled = board.enabled()
        if not arm.power:
            # The motor drivers have no 12 V: the firmware's steps turn nothing and nothing holds
            # the joints; once the power is back the steps count from where the body then stands.
            self._motor_zero = arm.physical_angles()
            self._steps_at_zero = np.array(board.steps(), dtype=float)
            enabled = (False, False, False)
        steps = np.array(board.steps(), dtype=float) - self._steps_at_zero
        arm.follow_motors(self._motor_zero + steps / STEPS_PER_DEG[self.firmware], enabled)
        board.set_counts(self.counts())
        board.set_adc_mv(5, POWER_MV if arm.power else 0)
        wrist = wrist_angle_deg(board, self.firmware)
        if wrist is not None and 0.0 <= wrist <= 180.0:  # a servo goes no further
            arm.wrist_pot_deg = wrist
        board.set_adc_mv(3, wrist_pot_mv(arm.wrist_pot_deg))
        board.set_adc_mv(9, int(round(arm.pump_sense_mv(running=board.output("G", 4) == 1))))  # PG4: the pump's motor
        board.set_pin("G", 3, not arm.tip_switch)  # low: pressed
        for button, long in arm.take_button_events():
            self.press(button, long)
        now = board.seconds
        held = {(port, bit) for port, bit, release in self._buttons if release > now}
        self._buttons = [b for b in self._buttons if b[2] > now]
        for bit in (6, 7):
            board.set_pin("E", bit, ("E", bit) not in held)

    def reset_board(self) -> None:
        """The board resets on its own (its reset button, a brown-out) while the port stays open:
        the firmware boots again, in the board's own thread at its next slice."""
        self._restart_asked.set()

    def _reset(self) -> None:
        """The reset line pulled (DTR at a port open): the firmware boots again; the body stays."""
        self.resets += 1
        self._held = b""
        assert self.board is not None  # the board's loop runs it
        self.board.reset()
        self._motor_zero = self.arm.physical_angles()
        self._steps_at_zero = np.array(self.board.steps(), dtype=float)

    # ---- the loop ----
    def _run(self) -> None:
        board = self.board
        assert board is not None  # start() opened it; stop() closes it after this loop ends
        cycles = int(CHUNK_S * CLOCK_HZ)
        poller = select.poll()
        poller.register(self._master, select.POLLIN)
        wall0, board0 = time.monotonic(), board.seconds
        self.started.set()
        while not self._stop.is_set():
            ahead = (board.seconds - board0) / self.time_scale - (time.monotonic() - wall0)
            if ahead > 0.002:
                time.sleep(ahead - 0.001)
            elif -ahead > BEHIND_S:
                self.lags += 1
                self.behind_s = max(self.behind_s, -ahead)
                if time.monotonic() - self._lag_said_at > LAG_SAID_EVERY_S:
                    self._lag_said_at = time.monotonic()
                    self.say(f"emulated board: {-ahead:.2f} s behind the wall clock (this machine cannot keep it at "
                             f"time scale {self.time_scale:g}); its own time runs on from here")
                wall0, board0 = time.monotonic(), board.seconds  # said; pace on from here
            self._serve_pty(poller)
            if self._restart_asked.is_set():
                self._restart_asked.clear()
                self._reset()
            board.run(cycles)
            out = board.take_output()
            if out and self._connected:
                self._deliver(out)
            self._exchange()

    def _serve_pty(self, poller: select.poll) -> None:
        try:
            events = poller.poll(0)
        except OSError:
            return
        if any(flags & select.POLLHUP for _, flags in events):
            self._connected = False  # the client closed the port
            return
        if not self._connected:
            self._connected = True  # a client opened the port: DTR resets the board
            self._reset()
        assert self.board is not None  # the board's loop runs it
        if not events or self.board.input_pending > 256:
            return
        try:
            data = os.read(self._master, 256)
        except OSError as error:
            if error.errno in (errno.EBADF, errno.EIO, errno.EAGAIN):
                return
            raise
        self.board.give_input(data)

    def _deliver(self, out: bytes) -> None:
        if not (self.faults.drop_probability or self.faults.garble_probability or self.faults.drop_pattern):
            self._write(out)
            return
        *lines, self._held = (self._held + out).split(b"\n")
        for raw in lines:
            body, end = (raw[:-1], b"\r\n") if raw.endswith(b"\r") else (raw, b"\n")
            line = faulted(body.decode("ascii", errors="replace"), self.faults, self._random, self.stats)
            if line is not None:
                self._write(line.encode("ascii", errors="replace") + end)
                self.stats.lines_sent += 1

    def _write(self, data: bytes) -> None:
        try:
            os.write(self._master, data)
        except OSError as error:
            if error.errno not in (errno.EIO, errno.EBADF, errno.EAGAIN):
                raise
