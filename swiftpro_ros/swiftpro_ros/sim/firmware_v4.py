"""Firmware 4.10.0 (Grbl 0.9 based), as its source shows it, over the simulated body.

Functions named in comments are the firmware's (``src/`` at tag V4.10.0: ``uarm_protocol.c``,
``protocol.c``, ``serial.c``, ``gcode.c``, ``motion_control.c``, ``planner.c``,
``uarm_peripheral.c``, ``uarm_angle.c``, ``uarm_swift.c``); the behaviour is described in our words.

How the firmware's command loop maps onto the port's (``sim/port.py``):

- A line is filtered as the main loop stores it (bytes <= 0x20 and ``/`` dropped, comments removed,
  a-z upper-cased; the 80th stored character prints ``error: E23`` and restarts the line), then
  routed by ``receive_cmd_line``: ``#n`` is the id, P and S commands are answered at once, anything
  else that starts with G, M or ``#`` is "sync", other lines get no reply at all.
- Sync commands are executed when they arrive (the firmware does not wait for motion either) and
  their replies are held until nothing moves (``Execution.when_idle``; ``report_parse_result``).
- While sync execution is paused (the 260 ms boot beep, an M2210 beep, a G2004 delay), commands
  still run when they arrive, but a move they plan starts when the pause ends (the arm stands still
  until then) and their replies wait for the pause too; up to 20 fit in the queue, the 21st gets
  ``E23 buffer full``. Simplified: their other effects (pump, gripper, modes) happen at once.
- A move that finds the planner full (17 blocks: a long G1-type move, or many queued moves) holds
  the whole loop until its last block is queued (``Execution.blocks``; nothing is read, no P reply
  and no report meanwhile).
- Realtime bytes (``!``, ``~``, ``?``, ``@``, 0x18) act as they arrive (``realtime``). A feed hold
  stops the arm at once (no deceleration) and resumes the rest of every planned motion on ``~``.
- Lines printed before a reply (``sscanf 1``, the pump's ADC debug text, ``error: E23``) go out with
  that reply, not when the command ran.
"""
from __future__ import annotations

import math
import re
import struct
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import SupportsFloat

import numpy as np

from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics import firmware_v4 as kin
from swiftpro_ros.kinematics.firmware import ENCODER_STEP_DEG, Mode, Reach, ToolOffset
from swiftpro_ros.kinematics.firmware_v4 import WorkMode
from swiftpro_ros.protocol.messages import Command
from swiftpro_ros.sim.arm import Motion, SimulatedArm, move_duration
from swiftpro_ros.sim.firmware_v3 import BOOTLOADER_S
from swiftpro_ros.sim.interpreter import Execution, FirmwareState, Interpreter, pump_status, stored
from swiftpro_ros.sim.planner import Block, deviation_junction_speed

DEVICE_NAME = "SwiftPro"
HARDWARE_VERSION = "V3.3.1"  # read_hardware_version: from the board's pins (V3.3.0 .. V3.3.4)
FIRMWARE_VERSION = "V4.10.0"
API_VERSION = "V4.0.5"
BLE_UUID = "D43639C1A2B3"  # P2205 prints 12 raw EEPROM bytes (the Bluetooth MAC)

LINE_BUFFER = 80  # protocol.h LINE_BUFFER_SIZE: 79 characters and the terminator
SYNC_SLOTS = 20  # uarm_protocol.h PACK_MAX_SIZE
PLANNER_BLOCKS = 17  # planner.h BLOCK_BUFFER_SIZE 18, one slot always free
DEG_PER_PU = 80.0  # 6400 microsteps per planner unit, 80 microsteps per joint degree
ACCELERATION_PU_S2 = 10.0  # defaults_generic.h DEFAULT_*_ACCELERATION (10*60*60 pu/min^2)
JUNCTION_DEVIATION_PU = 0.01  # defaults_generic.h DEFAULT_JUNCTION_DEVIATION ($11), in planner units
MAX_RATE_PU_MIN = 100000.0  # defaults_generic.h DEFAULT_*_MAX_RATE
LINEAR_FEED_CAP = 100.0  # mc_line: G1-type moves never go faster than F100
LINEAR_SEGMENTS_PER_MM_F = 30.0  # mc_line: dist * 30 / F points ...
LINEAR_MIN_SEGMENTS = 10  # ... and at least 10
LINEAR_BASE_ACCEL_MAX = 1.3  # mc_line: the base axis's G1 acceleration cap, pu/s^2
BEEP_S = 0.26  # uarm_swift_init: beep_tone(260, 1000), sounding once interrupts are on
INIT_S = 0.03  # reset to the command loop: delay_ms(10), IIC and EEPROM reads (an estimate)
POWER_CHECK_S = 0.03  # report_parse_result checks the power every 257 loop passes (an estimate)
SERVO_START_DEG = 89.1  # servo_get_angle of the 1.51 ms start duty
EFFECTOR_HOMING_S = {WorkMode.STEPPER_FLAT: 10.24, WorkMode.STEPPER_STANDARD: 5.12}  # end_effector_get_origin
REFERENCE_POINT_B = np.array([90.0, 32.758930, 88.980537])  # uarm_angle.c POINT_B_* (B, L, R)
POWER_ADC = 600  # A5 with 12 V present (> 100 means power)

# Grbl status codes (report.h) and the uArm ones (uarm_protocol.h) that handlers return.
OK = 0
EXPECTED_LETTER, BAD_NUMBER, NEGATIVE_VALUE = 1, 2, 4
UNSUPPORTED, MODAL_VIOLATION, UNDEFINED_FEED, NOT_INTEGER, WORD_REPEATED, UNUSED_WORDS = 20, 21, 22, 23, 25, 36
CMD_ERROR, COORD_ERROR, ENCODER_ERROR, ENABLE_ERROR = 50, 51, 52, 53
SILENT = {*range(1, 12), MODAL_VIOLATION, UNDEFINED_FEED}  # add_result_to_report adds no status for these
UARM_STATUS = {CMD_ERROR: "E21", COORD_ERROR: "E22", ENCODER_ERROR: "E26", ENABLE_ERROR: "E27"}

_FLOAT = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)")  # nuts_bolts.c:read_float: no exponent
_FIELDS = {"f": r"([0-9+\-.]+)", "u": r"([0-9.]+)", "d": r"([+-]?\d+)", "s": r"(\S+)"}  # %[0-9-+.], %[0-9.], %d, %s
_ID = re.compile(r"\d*")


@dataclass
class Status:
    """What one command did: the status code, the reply's payload, text printed just before it,
    and when the command loop may go on (``None``: at once)."""

    code: int = OK
    payload: str = ""
    prefix: str = ""
    send_at: float | None = None
    blocks: bool = False


EXTERNAL_EEPROM_BYTES = 65536
EXTERNAL_TYPES = {1: "b", 2: ">h", 4: "<f"}  # T: a char, an int read high byte first, a float
SSCANF_FAILED = Status(CMD_ERROR, prefix="sscanf 1\r\n")  # the failure branch prints (sscanf(...) < n) == 1


@dataclass
class Eeprom:
    """What 4.x keeps in EEPROM: it survives a reset (``read_sys_param``, ``settings_init``)."""

    mode: int = WorkMode.NORMAL
    height_mm: float = kin.MODE_OFFSETS[WorkMode.NORMAL].height_mm
    front_mm: float = kin.MODE_OFFSETS[WorkMode.NORMAL].front_mm
    user_height_mm: float = kin.MODE_OFFSETS[WorkMode.NORMAL].height_mm
    user_front_mm: float = kin.MODE_OFFSETS[WorkMode.NORMAL].front_mm
    effector_angle_offset: float = 0.0
    acceleration_pu_s2: float = ACCELERATION_PU_S2  # Grbl $120..$122 (M204 A)
    reference: tuple[int, int, int] | None = None  # raw encoder counts at point B (B, L, R)
    bias_deg: np.ndarray = field(default_factory=lambda: np.zeros(3))  # angles read minus the body's encoders
    # the external I2C EEPROM (0xA0), which M2211/M2212 N1 read and write: a real arm's chip; its
    # bytes blank here (what the maker stores in it is not known)
    external: bytearray = field(default_factory=lambda: bytearray(b"\xff" * EXTERNAL_EEPROM_BYTES))


@dataclass
class Pending:
    """A motion held by a feed hold, to be started again on resume."""

    end_angles: np.ndarray  # body angles
    duration: float
    straight: bool
    until: float | None = None  # a wait for a paused queue: it ends at this time, hold or not


def filter_line(line: str) -> tuple[int, str]:
    """protocol.c:protocol_main_loop storing a line: the number of overflows (``error: E23``) and
    what is left. Bytes <= 0x20 and '/' are dropped, '(..)' and ';..' comments removed, a-z
    upper-cased; at the 80th stored character the buffer restarts and that character is lost."""
    kept: list[str] = []
    overflows = 0
    comment = ""
    for c in line:
        if comment:
            if comment == "(" and c == ")":
                comment = ""
            continue
        if c <= " " or c == "/":
            continue
        if c in "(;":
            comment = c
            continue
        if len(kept) >= LINE_BUFFER - 1:
            overflows += 1
            kept = []
            continue
        kept.append(c.upper() if "a" <= c <= "z" else c)
    return overflows, "".join(kept)


def read_float(text: str, i: int = 0) -> tuple[float, int] | None:
    """nuts_bolts.c:read_float at ``i``: the value and the index after it, or None without digits."""
    match = _FLOAT.match(text, i)
    return (float(match.group()), match.end()) if match else None


def scan(payload: str, spec: str) -> list[str] | None:
    """The fixed-order ``sscanf`` patterns of uarm_protocol.c: ``spec`` pairs a literal letter with a
    field kind (f: ``%[0-9-+.]``, u: ``%[0-9.]``, d: ``%d``, s: ``%s``), e.g. "SfRfHfFf"; None unless
    all match."""
    pattern = "".join(re.escape(spec[k]) + _FIELDS[spec[k + 1]] for k in range(0, len(spec), 2))
    match = re.match(pattern, payload)
    return list(match.groups()) if match else None


def number(field_text: str) -> float | None:
    """read_float on a scanned field: None when it holds no digits (e.g. '-' or '.')."""
    parsed = read_float(field_text)
    return parsed[0] if parsed else None


def numbers(fields: list[str]) -> list[float] | None:
    """``number`` of every field; None when any of them holds no digits."""
    values: list[float] = []
    for field_text in fields:
        value = number(field_text)
        if value is None:
            return None
        values.append(value)
    return values


def status_text(code: int) -> str:
    """add_result_to_report's word for a status code ('' for the codes it prints nothing for)."""
    if code == OK:
        return "ok"
    if code in SILENT:
        return ""
    return UARM_STATUS.get(code, "E20")


def _fixed(values: Iterable[SupportsFloat], letters: str) -> str:
    """dtostrf(v, 5, 4) payload words, e.g. 'X200.0000 Y0.0000 Z150.0000'."""
    return " ".join(f"{letter}{float(v):.4f}" for letter, v in zip(letters, values))


def _flag(payload: str, letter: str, highest: int) -> int | None:
    """The uArm one-digit parameter check (``line[0]=='V' && line[1] in '0'..'n'``)."""
    if len(payload) >= 2 and payload[0] == letter and "0" <= payload[1] <= str(highest):
        return int(payload[1])
    return None


GHandler = Callable[["Firmware4", str], Status]


class ReplyRing:
    """uarm_protocol.c's ``syn_queue``: 20 slots, each a G/M line and its reply text, taken in turn
    as lines arrive (``receive_cmd_line``), marked done once run (``parse_cmd_line``), printed in
    slot order from where printing last stopped, up to the first slot not done and at most 20, and
    only while the arm is idle (``report_parse_result``).

    Nothing stops a line from taking a slot whose reply is not printed yet: the slot's text is
    overwritten by the new line's ``$n`` (a line with an id) or kept and the new reply appended (a
    line without one: printed as two lines, ``ok`` and `` ok``). So when more than 20 lines run
    between two idle moments, the next print empties all 20 slots and stops where it began, while
    new lines go on from the slot after the last one taken: from then on each reply waits until
    the lines after it reach the slot where printing stands."""

    def __init__(self) -> None:
        self._texts: list[list[str]] = [[] for _ in range(SYNC_SLOTS)]
        self._done = [False] * SYNC_SLOTS
        self._receive = 0  # syn_receive_sp
        self._report = 0  # syn_report_sp

    def store(self, reply: str | None) -> None:
        """A line takes the next slot with the reply of its run (``$n ...`` when it had an id);
        None: it has not run, and nothing after it is printed."""
        slot, self._receive = self._receive, (self._receive + 1) % SYNC_SLOTS
        if reply is None:
            self._texts[slot] = []
            return
        kept = [] if reply.startswith("$") else self._texts[slot]  # sprintf "$n" only with an id
        self._texts[slot] = kept + [(" " if kept else "") + reply]
        self._done[slot] = True

    def print_idle(self) -> list[str]:
        """What one pass of report_parse_result prints while the arm is idle."""
        lines: list[str] = []
        for _ in range(SYNC_SLOTS):
            if not self._done[self._report]:
                break
            lines += self._texts[self._report]
            self._texts[self._report], self._done[self._report] = [], False
            self._report = (self._report + 1) % SYNC_SLOTS
        return lines


class Firmware4(Interpreter):
    """The 4.10.0 command interpreter: P/S answered at once, G/M replies held until idle, realtime bytes."""

    VERSION = "4.10.0"
    RX_BYTES = 128  # serial.h RX_BUFFER_SIZE
    QUEUE_SLOTS = SYNC_SLOTS
    LINE_END = "\n"  # uArm replies end in LF alone; lines that end in CR LF carry their CR
    KEEPS_BYTES_DURING_INIT = False  # main.c: serial_reset_read_buffer before the command loop
    MAX_LINE = 10_000  # receive_line deals with long lines itself (error: E23 at 80 characters)
    INPUT_FLUSH_BYTES = frozenset({0x18})  # after this realtime byte the re-init flushes the receive buffer

    def __init__(self, arm: SimulatedArm) -> None:
        super().__init__(arm)
        self.eeprom = Eeprom(reference=self._raw_counts(REFERENCE_POINT_B))
        self._clear_ram()
        self._update_motor_position()

    # ---- state ----
    def _clear_ram(self) -> None:
        """What a reset brings back (memset of uarm, sys, gc_state; the EEPROM stays)."""
        self.state = FirmwareState(wrist_deg=SERVO_START_DEG, tool=self._eeprom_tool())
        self._pump = 0  # 0 off, 1 on, 2 suction (M2231 V2)
        self._last_block_direction: np.ndarray | None = None  # planner.c's previous_unit_vec
        self._laser = False
        self._feed = 0.0  # gc_init: F is 0
        self._incremental = False  # G90
        self._motion_mode = 0  # G0
        self._gc_position = np.zeros(3)  # gc_state.position: G0/G1's missing axes
        self._init_angles = np.zeros(3)  # uarm.init_*_angle, firmware angles (B, L, R)
        self._steps_zero = np.zeros(3)  # where sys.position was zeroed, in the body's angles
        self._target = np.zeros(3)  # uarm.target_step as angles: the commanded position
        self._motor_bits = 0x0F  # uarm.motor_state_bits: 0x01 left, 0x02 right, 0x04 base, 0x08 effector
        self._held = False  # STATE_HOLD (feed hold, safety door)
        self._held_motions: list[Pending] = []
        self._planner_ends: list[float] = []  # when each queued planner block finishes
        self._loop_blocked_until = -math.inf  # mc_line waiting for planner space
        self._beep_until = -math.inf  # uarm.beep_ldie false until then
        self._delay_until = -math.inf  # uarm.gcode_delay_flag until then (inf: G2004 P0)
        self._queued = 0  # sync commands received while execution is paused (the queue holds 20)
        self._replies_wait_until = -math.inf  # the replies of commands run during a pause wait for its end
        self._run_flag = False  # uarm.run_flag: a move was planned since the last @9
        self._power_check_at: float | None = None  # the command loop has not started
        self._power_reported = False  # report_parse_result's states start at 0
        self._tip_reported = False
        self._replies = ReplyRing()  # static in uarm_protocol.c: only a reset empties it (not 0x18)

    def _eeprom_tool(self) -> ToolOffset:
        return ToolOffset(self.eeprom.height_mm, self.eeprom.front_mm)

    @property
    def work_mode(self) -> int:
        """``P2400``'s value (a ``WorkMode``); ``state.mode`` keeps 3.2.0's modes only."""
        return self.eeprom.mode

    def _measured(self) -> np.ndarray:
        """calculate_current_angle for B, L, R: the encoders through the stored reference."""
        return self.arm.encoder_angles() + self.eeprom.bias_deg

    def _raw_counts(self, body_angles: np.ndarray) -> tuple[int, int, int]:
        """What the 12-bit encoder registers hold at these body angles (B, L, R)."""
        counts = np.round(np.asarray(body_angles, dtype=float) / ENCODER_STEP_DEG).astype(int) % 4096
        return int(counts[0]), int(counts[1]), int(counts[2])

    def _update_motor_position(self) -> None:
        """uarm_peripheral.c:update_motor_position: sys (and with it gc_state.position) zeroed, the
        encoders become the start angles and the commanded position."""
        self.arm.take_encoders_as_position()
        self._steps_zero = self.arm.commanded_angles()
        self._init_angles = self._measured()
        self._target = self._init_angles.copy()
        self._gc_position = np.zeros(3)

    def _paused_until(self) -> float:
        """parse_cmd_line runs no sync command while a G2004 delay or a beep lasts."""
        return max(self._beep_until, self._delay_until)

    # ---- start-up ----
    def boot(self) -> list[tuple[float, str]]:
        self.arm.halt()
        self.arm.motors_on = [True] * 4
        self._clear_ram()
        self._update_motor_position()  # uarm_swift_init reads the encoders (IIC) before it prints
        # Everything waits in the TX ring until sei(); the command loop starts as it goes out.
        lines = [(BOOTLOADER_S, ""),
                 (INIT_S, f"angle offset:{self.eeprom.effector_angle_offset:.4f}\r"),  # read_sys_param
                 (0.0, f"device name : {DEVICE_NAME}\r"), (0.0, f"soft ver : {FIRMWARE_VERSION}\r"),
                 (0.0, f"api ver : {API_VERSION}\r"), (0.0, f"work mode : {self.eeprom.mode}\r"), (0.0, "@1")]
        homing = EFFECTOR_HOMING_S.get(WorkMode(self.eeprom.mode))
        if homing:  # protocol_main_loop only watches the effector's limit switch until it times out
            lines.append((homing, "effect check timeout!\r"))
        return lines

    def started(self) -> None:
        """The command loop runs: the boot beep sounds, the power is checked a few ms later."""
        now = self.arm.now()
        self._beep_until = now + BEEP_S
        self._power_check_at = now + POWER_CHECK_S

    def busy(self) -> bool:
        """report_parse_result prints sync replies only when the state is IDLE (no motion, no hold)
        and no beep sounds; replies of commands that wait out a pause wait too."""
        with self.arm.lock:
            now = self.arm.now()
            return self.arm.is_moving() or self._held or now < max(self._beep_until, self._replies_wait_until)

    # ---- lines in, replies out ----
    def hold_reply(self, reply: str | None) -> None:
        self._replies.store(reply)

    def idle_replies(self) -> list[str]:
        return self._replies.print_idle()

    def execute(self, command: Command) -> Execution:
        """Run a command as if its line (``Command.line()``) arrived on the serial port."""
        return self.receive_line(command.line()) or Execution(None)

    def receive_line(self, line: str) -> Execution | None:
        """protocol_main_loop + uarm_protocol.c:receive_cmd_line for one line; None: no reply."""
        with self.arm.lock:
            overflows, text = filter_line(line)
            printed = "error: E23\n\r\n" * overflows  # report_status_message(STATUS_OVERFLOW)
            routed = self._route(text)
            if routed is None:
                return Execution(printed[:-1]) if printed else None
            id_text, command = routed
            self.commands_executed += 1
            if command[:1] in ("P", "S"):  # async: executed and answered in the same loop pass
                return Execution(printed + self._reply(id_text, self._gc_execute(command)))
            now = self.arm.now()
            paused_until = self._paused_until()
            if now >= paused_until:
                self._queued = 0
            else:
                if self._queued >= SYNC_SLOTS:
                    return Execution(printed + "E23 buffer full\r")  # no id, the command is dropped
                self._queued += 1
                if math.isinf(paused_until):  # G2004 P0: the queue never runs again
                    return Execution(printed[:-1] if printed else None, when_idle=True)
                self._replies_wait_until = paused_until
            outcome = self._gc_execute(command)
            return Execution(printed + self._reply(id_text, outcome), outcome.send_at, outcome.blocks,
                             when_idle=True)

    @staticmethod
    def _route(text: str) -> tuple[str, str] | None:
        """receive_cmd_line: (id digits, command) for lines starting with '#', G, M, P or S."""
        if not text:
            return None
        if text[0] == "#":
            match = _ID.match(text, 1)
            assert match is not None  # \d* matches anywhere, if only the empty string
            digits = match.group()  # sscanf "#%[0-9]": leading zeros are kept
            return digits, text[1 + len(digits):]
        if text[0] in "GMPS":
            return "", text
        return None  # '$' (Grbl's system commands) is not modelled; everything else has no reply

    @staticmethod
    def _reply(id_text: str, outcome: Status) -> str:
        """add_result_to_report: '$n', the status and the payload, spaces only between non-empty parts."""
        words = [w for w in (f"${id_text}" if id_text else "", status_text(outcome.code)) if w]
        line = " ".join(words)
        if outcome.payload:
            line += f" {outcome.payload}"
        return outcome.prefix + line

    def unknown(self, text: str) -> Execution:
        return Execution("E20", when_idle=text[:1] not in ("P", "S"))

    def shape(self, command: Command, status: str, payload: str, send_at: float | None) -> Execution:
        line = " ".join(w for w in (f"${command.id}" if command.id is not None else "", status, payload) if w)
        return Execution(line, send_at, send_at is not None, when_idle=command.code[:1] in ("G", "M"))

    # ---- gc_execute_line ----
    def _gc_execute(self, line: str) -> Status:
        """gcode.c:gc_execute_line: G/M/P/S words go to the uArm handlers first (with the rest of the
        line); otherwise the few Grbl words modelled here (G0, G1, G90, G91 and no-op modal words)."""
        words: dict[str, float] = {}
        motion: int | None = None
        distance: int | None = None
        i = 0
        while i < len(line):
            letter = line[i]
            if not "A" <= letter <= "Z":
                return Status(EXPECTED_LETTER)
            parsed = read_float(line, i + 1)
            if parsed is None:
                return Status(BAD_NUMBER)
            value, i = parsed
            code = math.trunc(value)
            fraction = round(100 * (value - code))
            if letter in "MPS" and fraction > 0:
                return Status(NOT_INTEGER)
            if letter in "GMPS":
                handler = self.COMMANDS[letter].get(code)
                if handler is not None:
                    return handler(self, line[i:])
            if letter == "G":
                if fraction > 0:
                    return Status(NOT_INTEGER)
                if code in (0, 1):
                    if motion is not None:
                        return Status(MODAL_VIOLATION)
                    motion = code
                elif code in (90, 91):
                    distance = code
                elif code not in (17, 21, 40, 54, 61, 94):  # plane XY, mm, no cutter comp, G54, exact path, per min
                    return Status(UNSUPPORTED)  # everything else Grbl has (G4, G10, G28, G92 ...) is not modelled
                continue
            if letter == "M":
                if code not in (1, 3, 4, 5, 8, 9):  # optional stop, spindle and coolant: nothing on the arm
                    return Status(UNSUPPORTED)  # M0/M2/M30 (program flow) are not modelled
                continue
            if letter == "P":
                continue  # an unknown P code: Grbl marks a stale word bit (ambiguous in the source); ok
            if letter not in "FIJKLNPRSTXYZ":
                return Status(UNSUPPORTED)
            if letter in words:
                return Status(WORD_REPEATED)
            if letter in "FNPTS" and value < 0:
                return Status(NEGATIVE_VALUE)
            words[letter] = value
        axes = {k: words[k] for k in "XYZ" if k in words}
        mode = self._motion_mode if motion is None else motion
        feed = words.get("F", self._feed)  # F is modal
        moving = bool(axes)  # axis words alone mean the modal motion
        if (motion is not None or moving) and mode == 1 and feed == 0:
            return Status(UNDEFINED_FEED)
        if set(words) - {"F", "N", "S", "T", "X", "Y", "Z"}:  # I, J, K, L, R: no G2/G3 here
            return Status(UNUSED_WORDS)
        self._feed = feed
        if distance is not None:
            self._incremental = distance == 91
        self._motion_mode = mode
        if not moving:
            return Status(OK)
        target = self._gc_position.copy()
        for k, axis in enumerate("XYZ"):
            if axis in axes:
                target[k] = axes[axis] + (target[k] if self._incremental else 0.0)
        outcome = self._mc_line(mode == 1, target, feed)
        self._gc_position = target  # the parser takes the target whatever mc_line answered
        self.state.last_target = (float(target[0]), float(target[1]), float(target[2]))
        return outcome

    # ---- motion ----
    def _mc_line(self, linear: bool, target: np.ndarray, feed: float) -> Status:
        """motion_control.c:mc_line. E27 unless the three motors are enabled, E22 unless the target's
        angles are legal, F = 0: ok and nothing moves. G0 (``linear`` False): one joint-space block.
        G1-type: the Cartesian line from the commanded position in max(10, dist*30/F) points at
        F <= 100, each point a block, points with illegal angles skipped, slower acceleration."""
        if self._motor_bits & 0x07 != 0x07:
            return Status(ENABLE_ERROR)
        tool = self.state.tool
        end = np.array(kin.ik(target[0], target[1], target[2], tool), dtype=float)
        if int(kin.joint_reach(*end)) != Reach.OK:
            return Status(COORD_ERROR)
        if feed == 0:
            return Status(OK)
        accel = np.full(3, self.eeprom.acceleration_pu_s2)  # settings_init: the stored values again
        if linear:
            feed = min(feed, LINEAR_FEED_CAP)
            start = np.array(kin.fk(self._target[0], self._target[1], self._target[2], tool), dtype=float)
            n = max(LINEAR_MIN_SEGMENTS, int(np.linalg.norm(target - start) * LINEAR_SEGMENTS_PER_MM_F / abs(feed)))
            points = start + (np.arange(1, n + 1) / n)[:, None] * (target - start)
            angles = np.stack(kin.ik(points[:, 0], points[:, 1], points[:, 2], tool), axis=1)
            angles = angles[kin.joint_reach(*angles.T) == Reach.OK]
            a = 0.5 + 4.5 * feed / 100.0
            accel = np.array([min(a, LINEAR_BASE_ACCEL_MAX), a, a])  # (B, L, R): the base is Grbl's Z
        else:
            angles = end[None, :]
        path = np.vstack([self._target, angles])
        length_deg = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        block = self._block(path[-1] - path[0], length_deg, feed, accel)
        send_at = self._queue_blocks(angles, move_duration(block.length, block.nominal, block.accel), linear, block)
        self._target = angles[-1].copy()
        self._run_flag = True
        return Status(OK, send_at=send_at, blocks=send_at is not None)

    def _block(self, direction_deg: np.ndarray, length_deg: float, feed: float, accel: np.ndarray) -> Block:
        """planner.c:plan_buffer_line's limits: F pu/min along the joint-space vector, the rate and
        acceleration scaled down so that no axis exceeds its own; the junction with the block before
        by Grbl's junction deviation."""
        norm = float(np.linalg.norm(direction_deg))
        if length_deg <= 0 or norm == 0:
            return Block(0.0, 1.0, 1.0, 0.0)
        unit = np.abs(direction_deg) / norm
        used = unit > 0
        axis_rate = float(np.min(MAX_RATE_PU_MIN / unit[used]))
        rate = axis_rate if feed < 0 else min(feed, axis_rate)  # a negative F means the rapid rate
        acceleration = float(np.min(accel[used] / unit[used]))
        previous, self._last_block_direction = self._last_block_direction, np.asarray(direction_deg, dtype=float)
        max_entry = 0.0 if previous is None else \
            deviation_junction_speed(previous, direction_deg, acceleration, JUNCTION_DEVIATION_PU, rate / 60.0)
        return Block(length_deg / DEG_PER_PU, rate / 60.0, acceleration, max_entry)

    def _queue_blocks(self, angles: np.ndarray, duration: float, linear: bool,
                      block: Block | None = None) -> float | None:
        """Hand the motion to the body and count its planner blocks; when they overflow the planner,
        the time the loop gets going again (mc_line's wait for planner space), else None."""
        now = self.arm.now()
        if not self._held:
            resume = self._paused_until()  # a command run during a pause starts moving when it ends
            gap = resume - max(now, self.arm.motion_end())
            if math.isfinite(gap) and gap > 0:
                self.arm.plan(self.arm.planned_angles(), gap)
        motion = self._start_motion(angles[-1] - self.eeprom.bias_deg, duration,
                                    linear and bool(np.all(np.isfinite(angles))), block)
        if motion is None:  # held: nothing runs, so the planner does not drain (no wait modelled)
            return None
        count = len(angles)
        ends = [motion.start + motion.duration * (k + 1) / count for k in range(count)]
        self._planner_ends = sorted([t for t in self._planner_ends if t > now] + ends)
        overflow = len(self._planner_ends) - PLANNER_BLOCKS
        if overflow <= 0:
            return None
        self._loop_blocked_until = self._planner_ends[overflow - 1]
        return self._loop_blocked_until

    def _start_motion(self, body_end: np.ndarray, duration: float, straight: bool,
                      block: Block | None = None) -> Motion | None:
        """Plan one motion on the body (in the body's angles, without the reference bias)."""
        if self._held:
            self._held_motions.append(Pending(body_end, duration, straight))
            return None
        if not self.arm.power:
            # No 12 V: the steppers step but nothing turns; the firmware believes it arrived.
            self.arm.forget_position(body_end)
            motion = self.arm.plan(body_end, duration)
        elif straight:
            start = self.arm.planned_angles()
            tool = self.state.tool
            # The body moves straight in its own (3.2.0-frame) kinematics between the same angles.
            a = np.array(firmware.fk(start[0], start[1], start[2], tool), dtype=float)
            b = np.array(firmware.fk(body_end[0], body_end[1], body_end[2], tool), dtype=float)
            motion = self.arm.plan(body_end, duration, a, b, tool, block=block)
        else:
            motion = self.arm.plan(body_end, duration, block=block)
        return motion

    # ---- realtime bytes ----
    def realtime(self, byte: int) -> list[str] | None:
        """serial.c:USART0_RX_vect picks these off the stream wherever they come; they are not stored."""
        with self.arm.lock:
            if byte == ord("?"):
                return [self._status_report()]
            if byte == ord("!"):
                self._feed_hold()
                return ["ok @9 V0"]  # printed by the interrupt itself
            if byte == ord("~"):
                self._cycle_start()
                return ["ok"]
            if byte == ord("@"):
                self._feed_hold()  # safety door: held until '~' (no door switch: DOOR becomes HOLD)
                return ["[Check Door]\r"]
            if byte == 0x18:
                self._abort()
                return ["ok"]
            return None

    def _feed_hold(self) -> None:
        """protocol_execute_realtime, EXEC_FEED_HOLD: STATE_HOLD, and nothing moves until a cycle
        start. The arm stops where it is (Grbl decelerates first) and keeps what was left to run."""
        if self._held:
            return
        now = self.arm.now()
        pending = []
        for m in self.arm.queued_motions():  # as the look-ahead last planned them
            if m.end <= now:
                continue
            still = np.array_equal(m.start_angles, m.end_angles)
            pending.append(Pending(m.end_angles, m.end - max(now, m.start), m.start_xyz is not None,
                                   until=m.end if still else None))
        self.arm.halt()
        self._held = True
        self._held_motions = pending

    def _cycle_start(self) -> None:
        """EXEC_CYCLE_START after a hold: the rest of every motion runs, from where the arm stopped."""
        if not self._held:
            return
        self._held = False
        pending, self._held_motions = self._held_motions, []
        for p in pending:
            if p.until is not None:  # a pause's wait: its timer kept running through the hold
                gap = p.until - max(self.arm.now(), self.arm.motion_end())
                if gap > 0:
                    self.arm.plan(self.arm.planned_angles(), gap)
            else:
                self._start_motion(p.end_angles, p.duration, p.straight)

    def _abort(self) -> None:
        """0x18 (serial.c): mc_reset and plan_reset stop the steppers at once, update_motor_position
        re-reads the encoders, the state is IDLE; the main loop's re-init (main.c) then runs
        gc_init, so F is 0 again. The queue of sync commands is kept."""
        self.arm.halt()
        self._held, self._held_motions = False, []
        self._planner_ends, self._loop_blocked_until = [], -math.inf
        self._update_motor_position()
        self._feed, self._incremental, self._motion_mode = 0.0, False, 0

    def _status_report(self) -> str:
        """report.c:report_realtime_status: the state and the step counters (planner units, 3
        decimals) as MPos and WPos; Grbl's X, Y, Z axes drive L, R and B."""
        state = "Hold" if self._held else "Run" if self.arm.is_moving() else "Idle"
        steps = self._step_position()
        position = ",".join(f"{v:.3f}" for v in (steps[1], steps[2], steps[0]))
        return f"<{state},MPos:{position},WPos:{position}>\r"

    def _step_position(self) -> np.ndarray:
        """sys.position in planner units (B, L, R): the steps made since update_motor_position."""
        return (self.arm.commanded_angles() - self._steps_zero) / DEG_PER_PU

    # ---- reports ----
    def reported_position(self) -> tuple[float, float, float]:
        b, l, r = self._measured()
        x, y, z = kin.fk(b, l, r, self.state.tool)
        return float(x), float(y), float(z)

    def poll_reports(self) -> list[str]:
        """report_parse_result's reports in its order: ``@3`` at the M2120 period, ``@6`` on a tip
        switch change, ``@5`` on a power change, ``@9 V0`` once idle after a move (M2122 V1).
        Nothing while mc_line holds the loop."""
        with self.arm.lock:
            now = self.arm.now()
            if now < self._loop_blocked_until:
                return []
            lines = self.interval_reports(4)
            if self.arm.tip_switch != self._tip_reported:
                self._tip_reported = self.arm.tip_switch
                lines.append(f"@6 N0 V{int(self._tip_reported)}")
            if self._power_check_at is not None and now >= self._power_check_at:
                if self.arm.power != self._power_reported:
                    self._power_reported = self.arm.power
                    lines.append(f"@5 V{int(self._power_reported)}")
            if self.state.motion_report and self._run_flag and not self.arm.is_moving() and not self._held:
                self._run_flag = False
                lines.append("@9 V0")
            return lines

    # ---- G commands (uarm_protocol.c:uarm_execute_g_cmd) ----
    def _g2004(self, p: str) -> Status:
        fields = scan(p, "Pd")
        if fields is None:
            return SSCANF_FAILED
        ms = int(fields[0])
        # gcode_cmd_delay + tick_callback: the 1 ms tick ends the delay once its count passes ms, so
        # after ms + 1 ticks (one tick when negative); with ms = 0 the tick never looks: no end.
        start = max(self.arm.now(), self._paused_until())
        self._delay_until = math.inf if ms == 0 else start + (max(ms, 0) + 1) / 1000.0
        return Status(OK)

    def _polar_move(self, p: str, relative: bool) -> Status:
        """G2201 S R H F (absolute polar) and G2205 (relative to the commanded position)."""
        fields = scan(p, "SfRfHfFf")
        if fields is None:
            return SSCANF_FAILED
        values = numbers(fields)
        if values is None:
            return Status(OK)  # read_float failed: the handler returns false, which is UARM_CMD_OK
        s, r, h, feed = (float(v) for v in values)
        if relative:
            x, y, z = kin.fk(self._target[0], self._target[1], self._target[2], self.state.tool)
            s, r, h = float(np.hypot(x, y)) + s, float(self._target[0]) + r, float(z) + h
        target = np.array(firmware.cartesian_from_polar(s, r, h), dtype=float)
        return self._mc_line(True, target, feed)

    def _g2202(self, p: str) -> Status:
        fields = scan(p, "NdVfFf")
        if fields is None:
            return SSCANF_FAILED
        joint, value, feed = int(fields[0]), number(fields[1]), number(fields[2])
        if value is None or feed is None:
            return Status(OK)
        if joint == 3:
            self._set_effector_angle(value)
            return Status(OK)
        if joint not in (0, 1, 2):
            return Status(CMD_ERROR)
        angles = self._target.copy()  # the other joints: the commanded ones
        angles[joint] = value
        target = np.array(kin.fk(angles[0], angles[1], angles[2], self.state.tool), dtype=float)
        return self._mc_line(False, target, feed)

    def _set_effector_angle(self, angle: float) -> None:
        """uarm_peripheral.c:end_effector_set_angle: outside 0..360 ignored; the servo takes > 180 as 0."""
        if not 0.0 <= angle <= 360.0:
            return
        if self.eeprom.mode in EFFECTOR_HOMING_S:
            self.state.wrist_deg = angle  # a stepper effector (not simulated further)
            return
        angle = 0.0 if angle > 180.0 else angle
        self.state.wrist_deg = angle
        self.arm.wrist_pot_deg = angle

    def _g2204(self, p: str) -> Status:
        fields = scan(p, "XfYfZfFf")
        if fields is None:
            return SSCANF_FAILED
        values = numbers(fields)
        if values is None:
            return Status(OK)
        offset = np.array(values[:3], dtype=float)
        b, l, r = self._target
        target = np.array(kin.fk(b, l, r, self.state.tool), dtype=float) + offset
        return self._mc_line(True, target, float(values[3]))

    def _g2206(self, p: str) -> Status:
        fields = scan(p, "BfLfRfFf")
        if fields is None:
            return SSCANF_FAILED
        values = numbers(fields)
        if values is None:
            return Status(OK)
        target = np.array(kin.fk(values[0], values[1], values[2], self.state.tool), dtype=float)
        return self._mc_line(False, target, float(values[3]))

    # ---- M commands (uarm_execute_m_cmd) ----
    def _m17(self, p: str) -> Status:
        """uarm_cmd_m17: all drivers and the effector on, then the encoders again. No delay."""
        self.arm.motors_on = [True] * 4
        self._motor_bits = 0x0F
        self._update_motor_position()
        return Status(OK)

    def _m2019(self, p: str) -> Status:
        """uarm_cmd_m2019 (and M18): all drivers and the effector off; later moves answer E27."""
        self.arm.halt()
        self._held_motions = []  # what the planner still holds turns nothing
        self.arm.motors_on = [False] * 4
        self._motor_bits = 0x00
        return Status(OK)

    def _m204(self, p: str) -> Status:
        fields = scan(p, "Af")
        if fields is None:
            return SSCANF_FAILED
        value = number(fields[0])
        if value is None:
            return Status(CMD_ERROR)
        self.eeprom.acceleration_pu_s2 = value  # $120..$122, stored
        return Status(OK)

    def _m2120(self, p: str) -> Status:
        fields = scan(p, "Vs")
        if fields is None:
            return SSCANF_FAILED
        seconds = number(fields[0])
        if seconds is None:
            return Status(CMD_ERROR)
        ms = int(seconds * 1000)
        # cycle_report_start: a report every ms + 1 ticks of the 1 ms timer; 0 or less stops them.
        self.set_report_interval((ms + 1) / 1000.0 if ms > 0 else 0.0)
        return Status(OK)

    def _m2121(self, p: str) -> Status:
        self.set_report_interval(0.0)
        return Status(OK)

    def _m2122(self, p: str) -> Status:
        value = _flag(p, "V", 1)
        if value is None:
            return Status(CMD_ERROR)
        self._run_flag = False
        self.state.motion_report = value == 1
        return Status(OK)

    def _m2123(self, p: str) -> Status:
        """Closed-loop re-sync on/off (its own corrective G0s are not simulated); V1 re-reads the encoders."""
        value = _flag(p, "V", 1)
        if value is None:
            return Status(CMD_ERROR)
        if value == 1:
            self._update_motor_position()
        return Status(OK)

    def _m2124(self, p: str) -> Status:
        return Status(OK) if _flag(p, "V", 1) is not None else Status(CMD_ERROR)

    def _m2201(self, p: str) -> Status:
        """uarm_cmd_m2201: N0..N2 enable all three drivers but set one bit each (base 0x04, left 0x01,
        right 0x02); N3 the effector (0x08). Then the encoders again."""
        joint = _flag(p, "N", 3)
        if joint is None:
            return Status(CMD_ERROR)
        if joint == 3:
            self.arm.motors_on[3] = True
        else:
            self.arm.motors_on[:3] = [True, True, True]
        self._motor_bits |= (0x04, 0x01, 0x02, 0x08)[joint]
        self._update_motor_position()
        return Status(OK)

    def _m2202(self, p: str) -> Status:
        """uarm_cmd_m2202: disables that one driver (N0 base, N1 left, N2 right, N3 effector)."""
        joint = _flag(p, "N", 3)
        if joint is None:
            return Status(CMD_ERROR)
        if joint < 3:
            self.arm.halt()
        self.arm.motors_on[joint] = False
        self._motor_bits &= ~(0x04, 0x01, 0x02, 0x08)[joint]
        return Status(OK)

    def _m2203(self, p: str) -> Status:
        """uarm_cmd_m2203 tests bit 1 << N: N0 answers for the left motor, N1 the right, N2 the base."""
        joint = _flag(p, "N", 3)
        if joint is None:
            return Status(CMD_ERROR)
        return Status(OK, f"V{int(bool(self._motor_bits & (1 << joint)))}")

    def _m2210(self, p: str) -> Status:
        """beep_tone: the buzzer sounds T ms; sync commands and every sync reply wait meanwhile."""
        fields = scan(p, "FuTd")
        if fields is None:
            return SSCANF_FAILED
        if number(fields[0]) is None:
            return Status(CMD_ERROR)
        start = max(self.arm.now(), self._paused_until())
        self._beep_until = start + max(int(fields[1]), 0) / 1000.0
        return Status(OK)

    def _external_slot(self, fields: list[str]) -> tuple[int, str] | None:
        """uarm_cmd_m2211/m2212's checks: N1 (the external EEPROM) only, A up to 65524, T 1, 2 or 4."""
        device, address, kind = int(fields[0]), int(fields[1]), EXTERNAL_TYPES.get(int(fields[2]))
        if device != 1 or not 0 <= address <= 65524 or kind is None:
            return None
        return address, kind

    def _m2211(self, p: str) -> Status:
        """The external EEPROM's value at A as a T; a byte of 32 has 'yes' printed first (eeprom_read)."""
        fields = scan(p, "NdAdTd")
        if fields is None:
            return SSCANF_FAILED
        slot = self._external_slot(fields)
        if slot is None:
            return Status(CMD_ERROR)
        address, kind = slot
        (value,) = struct.unpack_from(kind, self.eeprom.external, address)
        if kind == "<f":
            return Status(OK, f"V{value:5.4f}")
        prefix = "yes\n" if kind == "b" and value == 32 else ""
        return Status(OK, f"V{int(value)}", prefix=prefix)

    def _m2212(self, p: str) -> Status:
        fields = scan(p, "NdAdTdVu")
        if fields is None:
            return SSCANF_FAILED
        slot, value = self._external_slot(fields[:3]), number(fields[3])
        if slot is None or value is None:
            return Status(CMD_ERROR)
        address, kind = slot
        struct.pack_into(kind, self.eeprom.external, address, stored(value, kind))
        return Status(OK)

    def _m2215(self, p: str) -> Status:
        self.eeprom.acceleration_pu_s2 = ACCELERATION_PU_S2  # settings_restore: Grbl's defaults
        return Status(OK)

    def _m2220(self, p: str) -> Status:
        """Coordinates to angles with no reach check: out of reach gives nan."""
        values = self._scan_numbers(p, "XfYfZf")
        if isinstance(values, Status):
            return values
        x, y, z = values
        b, l, r = kin.ik(x, y, z, self.state.tool)
        return Status(OK, _fixed((b, l, r), "BLR"))

    def _m2221(self, p: str) -> Status:
        values = self._scan_numbers(p, "BfLfRf")
        if isinstance(values, Status):
            return values
        b, l, r = values
        return Status(OK, _fixed(kin.fk(b, l, r, self.state.tool), "XYZ"))

    def _m2222(self, p: str) -> Status:
        """is_angle_legal of a target (P1: X, Y, Z are S, R, H): ok V1 / ok V0."""
        fields = scan(p, "XfYfZfPd")
        if fields is None:
            return SSCANF_FAILED
        values = numbers(fields[:3])
        if values is None or int(fields[3]) not in (0, 1):
            return Status(CMD_ERROR)
        x, y, z = firmware.cartesian_from_polar(*values) if int(fields[3]) == 1 else values
        return Status(OK, f"V{int(int(kin.reach(x, y, z, self.state.tool)) == Reach.OK)}")

    def _scan_numbers(self, p: str, spec: str) -> list[float] | Status:
        """A bool handler's fields as numbers, or its failure (sscanf: E21 after 'sscanf 1'; read_float: E21)."""
        fields = scan(p, spec)
        if fields is None:
            return SSCANF_FAILED
        values = numbers(fields)
        if values is None:
            return Status(CMD_ERROR)
        return values

    def _m2231(self, p: str) -> Status:
        value = _flag(p, "V", 2)
        if value is None:
            return Status(CMD_ERROR)
        self._pump = value
        self.state.pump = value != 0
        return Status(OK)

    def _m2232(self, p: str) -> Status:
        value = _flag(p, "V", 1)
        if value is None:
            return Status(CMD_ERROR)
        self.state.gripper = value == 1
        return Status(OK)

    def _m2233(self, p: str) -> Status:
        value = _flag(p, "V", 1)
        if value is None:
            return Status(CMD_ERROR)
        self._laser = value == 1
        return Status(OK)

    def _pin_command(self, p: str, highest: int) -> Status:
        """M2240/M2241 N<pin>V<0|1> (digitalWrite / pinMode): checked, nothing to simulate."""
        fields = scan(p, "NdVd")
        if fields is None:
            return SSCANF_FAILED
        pin, value = int(fields[0]), int(fields[1])
        return Status(OK) if 0 <= pin <= highest and value in (0, 1) else Status(CMD_ERROR)

    def _m2400(self, p: str) -> Status:
        """uarm_cmd_m2400: one character after S (line[1] - '0'), so S10 is S1 and ':' is 10; an
        unknown value keeps the mode. Saved to EEPROM. A stepper mode homes its effector, which
        holds the loop until it times out (no such effector here)."""
        if len(p) < 2 or p[0] != "S" or not "0" <= p[1] <= "\x7f":
            return Status(CMD_ERROR)
        value = ord(p[1]) - ord("0")
        if not 0 <= value <= max(WorkMode):
            return Status(OK)
        mode = WorkMode(value)
        offsets = (ToolOffset(self.eeprom.user_height_mm, self.eeprom.user_front_mm) if mode is WorkMode.USER
                   else kin.MODE_OFFSETS[mode])
        self.eeprom.mode, self.eeprom.height_mm, self.eeprom.front_mm = int(mode), offsets.height_mm, offsets.front_mm
        self._apply_tool()
        if mode <= WorkMode.PEN:
            self.state.mode = Mode(int(mode))
        homing = EFFECTOR_HOMING_S.get(mode)
        if homing:  # protocol_main_loop only watches the effector's limit switch: no input, no reports
            self._loop_blocked_until = self.arm.now() + homing
            return Status(OK, prefix="effect check timeout!\r\n", send_at=self._loop_blocked_until, blocks=True)
        return Status(OK)

    def _apply_tool(self) -> None:
        self.state.tool = self._eeprom_tool()

    def _m2401(self, p: str) -> Status:
        """uarm_angle.c:single_point_reference, with no unlock code: the encoders' readings now become
        reference point B, stored; the start angles are read again (the step counts stay)."""
        body = self.arm.encoder_angles()
        self.eeprom.reference = self._raw_counts(body)
        self.eeprom.bias_deg = REFERENCE_POINT_B - body
        reread = self._measured()
        self._target = self._target - self._init_angles + reread
        self._init_angles = reread
        return Status(OK)

    def _m2410(self, p: str) -> Status:
        """The height offset becomes the arm's own z now (S is ignored): the tool point reads Z = 0."""
        b, l, r = self._measured()
        _, _, z = kin.fk(b, l, r, ToolOffset(0.0, 0.0))
        self.eeprom.height_mm = float(z)
        self._save_user_offsets()
        return Status(OK)

    def _offset(self, p: str, letter: str, height: bool) -> Status:
        """M2411 S<front> and M2413 H<height>: stored, and kept as the user mode's offsets."""
        values = self._scan_numbers(p, f"{letter}f")
        if isinstance(values, Status):
            return values
        if height:
            self.eeprom.height_mm = values[0]
        else:
            self.eeprom.front_mm = values[0]
        self._save_user_offsets()
        return Status(OK)

    def _save_user_offsets(self) -> None:
        """save_sys_param + save_user_endoffest."""
        self.eeprom.user_height_mm, self.eeprom.user_front_mm = self.eeprom.height_mm, self.eeprom.front_mm
        self._apply_tool()

    def _m2412(self, p: str) -> Status:
        values = self._scan_numbers(p, "Vf")
        if isinstance(values, Status):
            return values
        self.eeprom.effector_angle_offset = values[0]
        return Status(OK)

    # ---- P commands (uarm_execute_p_cmd) ----
    def _p2200(self, p: str) -> Status:
        return Status(OK, _fixed(self._measured(), "BLR"))

    def _p2206(self, p: str) -> Status:
        joint = _flag(p, "N", 3)
        if joint is None:
            return Status(CMD_ERROR)
        value = self.state.wrist_deg if joint == 3 else self._measured()[joint]  # N0 base, N1 left, N2 right
        return Status(OK, f"V{value:.4f}")

    def _p2220(self, p: str) -> Status:
        return Status(OK, _fixed(self.reported_position(), "XYZ"))

    def _p2221(self, p: str) -> Status:
        """S = the tool point's radius, R = the measured base angle, H = z."""
        x, y, z = self.reported_position()
        return Status(OK, _fixed((math.hypot(x, y), self._measured()[0], z), "SRH"))

    def _p2231(self, p: str) -> Status:
        """get_pump_status: with the pump output high it prints its two ADC readings first, with no
        line end, so they run into the reply."""
        if self._pump != 1:
            return Status(OK, "V0")
        adc = self.pump_counts()
        value = pump_status(adc)
        return Status(OK, f"V{value}", prefix=f"value:{adc}      value2:{adc}")

    def _p2236(self, p: str) -> Status:
        fields = scan(p, "Nd")
        if fields is None:
            return SSCANF_FAILED
        return Status(OK, "V1") if int(fields[0]) in (0, 1) else Status(CMD_ERROR)  # pulled up: released

    def _p2240(self, p: str) -> Status:
        fields = scan(p, "Nd")
        if fields is None:
            return SSCANF_FAILED
        return Status(OK, "V0") if 0 <= int(fields[0]) <= 69 else Status(CMD_ERROR)

    def _p2241(self, p: str) -> Status:
        fields = scan(p, "Nd")
        if fields is None:
            return SSCANF_FAILED
        pin = int(fields[0])
        if not 0 <= pin <= 15:
            return Status(CMD_ERROR)
        return Status(OK, f"V{POWER_ADC if pin == 5 and self.arm.power else 0}")

    def _p2242(self, p: str) -> Status:
        b, l, r = self.eeprom.reference or self._raw_counts(REFERENCE_POINT_B)
        return Status(OK, f"B{b} L{l} R{r}")

    def _p2243(self, p: str) -> Status:
        b, l, r = self._raw_counts(self.arm.encoder_angles())
        return Status(OK, f"B{b} L{l} R{r}")

    # ---- S commands (uarm_execute_s_cmd) ----
    def _s1000(self, p: str) -> Status:
        value = _flag(p, "V", 1)
        if value is None:
            return Status(CMD_ERROR)
        if value == 0:
            self._feed_hold()
        else:
            self._cycle_start()
        return Status(OK)

    def _s1100(self, p: str) -> Status:
        """mc_reset, then main.c's re-init without update_motor_position: the motion stops, F is 0 and
        gc_state.position becomes the step counters in planner units (ALARM mid-move: not modelled)."""
        self.arm.halt()
        self._held, self._held_motions, self._planner_ends = False, [], []
        steps = self._step_position()
        self._gc_position = np.array([steps[1], steps[2], steps[0]])
        self._feed, self._incremental, self._motion_mode = 0.0, False, 0
        return Status(OK)

    COMMANDS: dict[str, dict[int, GHandler]] = {
        "G": {
            2004: _g2004,
            2201: lambda fw, p: fw._polar_move(p, relative=False),
            2202: _g2202,
            2204: _g2204,
            2205: lambda fw, p: fw._polar_move(p, relative=True),
            2206: _g2206,
        },
        "M": {
            17: _m17,
            18: _m2019,
            204: _m204,
            2019: _m2019,
            2120: _m2120,
            2121: _m2121,
            2122: _m2122,
            2123: _m2123,
            2124: _m2124,
            2201: _m2201,
            2202: _m2202,
            2203: _m2203,
            2210: _m2210,
            2213: lambda fw, p: Status(OK),  # no button reports or actions in 4.x
            2211: _m2211,
            2212: _m2212,
            2215: _m2215,
            2220: _m2220,
            2221: _m2221,
            2222: _m2222,
            2231: _m2231,
            2232: _m2232,
            2233: _m2233,
            2234: lambda fw, p: Status(OK),
            2240: lambda fw, p: fw._pin_command(p, 69),
            2241: lambda fw, p: fw._pin_command(p, 69),
            2400: _m2400,
            2401: _m2401,
            2410: _m2410,
            2411: lambda fw, p: fw._offset(p, "S", height=False),
            2412: _m2412,
            2413: lambda fw, p: fw._offset(p, "H", height=True),
        },
        "P": {
            2200: _p2200,
            2201: lambda fw, p: Status(OK, DEVICE_NAME),  # no V
            2202: lambda fw, p: Status(OK, HARDWARE_VERSION),
            2203: lambda fw, p: Status(OK, FIRMWARE_VERSION),
            2204: lambda fw, p: Status(OK, API_VERSION),
            2205: lambda fw, p: Status(OK, f"V{BLE_UUID}"),
            2206: _p2206,
            2220: _p2220,
            2221: _p2221,
            2231: _p2231,
            2232: lambda fw, p: Status(OK, f"V{int(fw.state.gripper)}"),  # closed, nothing in it: 1
            2233: lambda fw, p: Status(OK, f"V{int(fw.arm.tip_switch)}"),
            2234: lambda fw, p: Status(OK, f"V{int(fw.arm.power)}"),
            2235: lambda fw, p: Status(OK, f"V{int(fw._laser)}"),
            2236: _p2236,
            2240: _p2240,
            2241: _p2241,
            2242: _p2242,
            2243: _p2243,
            2244: lambda fw, p: Status(OK, "V0"),  # all three encoders answer
            2400: lambda fw, p: Status(OK, f"V{fw.eeprom.mode}"),
        },
        "S": {
            1000: _s1000,
            1100: _s1100,
        },
    }
