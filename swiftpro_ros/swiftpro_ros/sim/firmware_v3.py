"""Firmware 3.2.0 (Marlin 1.1.0-RC7 based), as its source shows it, over the simulated body.

Functions named in comments are the firmware's (``lib/Marlin/Marlin_main.cpp``, ``uArmSwift.cpp``,
``uArmService.cpp``, ``stepper.cpp``; tag 3.2.0); the behaviour is described in our words.
"""
from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import Literal

import numpy as np

from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Mode, Reach, ToolOffset
from swiftpro_ros.protocol.messages import Command
from swiftpro_ros.sim.arm import Button, adc_counts, move_duration, wrist_pot_mv
from swiftpro_ros.sim.interpreter import Execution, FirmwareState, Interpreter, Result, constant, stored
from swiftpro_ros.sim.planner import Block, jerk_junction_speed

DEVICE_NAME = "SwiftPro"
HARDWARE_VERSION = "3.3.0"
FIRMWARE_VERSION = "3.2.0"
API_VERSION = "3.2.0"
MAC = "D43639C1A2B3"
EEPROM_BYTES = 4096  # the ATmega2560's on-chip EEPROM
EEPROM_TYPES = {1: "B", 2: "<h", 4: "<f"}  # M2211/M2212 T: a byte, an AVR int (16 bits), a float

# line_to_destination cuts a move into segments of 1/100 s at F and queues each segment's angles with
# buffer_line(..., F/60): the planner's axes are degrees, so F is a joint-space rate, degrees/min.
DEFAULT_FEED = 1500.0  # feedrate_mm_m at boot; F is modal
MAX_JOINT_SPEED_DEG_S = firmware.MAX_FEED_DEG_S
ACCELERATION_DEG_S2 = firmware.ACCELERATION_DEG_S2
JERK_DEG_S = {Mode.NORMAL: 5.0, Mode.LASER: 0.5, Mode.PRINT_3D: 0.5, Mode.PEN: 0.5}  # uArmParams.h, XY and Z alike
PLANNER_LOOKAHEAD_S = 0.10  # measured on the firmware itself (the emulated board): a G0's ok comes this early
STOP_DISCARD_S = 0.5  # after M2000 the stepper ISR throws new blocks away (cleaning_buffer_counter 5000 x 100 us)
CALIBRATION_KEY = "22765"  # M2401 V22765 stores the encoder reference
# The angles (B, L, R) the stored reference counts stand for (uArmCalibration.cpp): set A, which
# M2401 V22765 stores, and set B, which M2401 B stores (and flags, so that the boot uses it).
REFERENCE_A_DEG = np.array([90.0, 33.154915, 90.231049])
REFERENCE_B_DEG = np.array([90.0, 33.138634, 88.795792])
M17_DELAY_S = 1.0  # gcode_M17: delay(1000), reading nothing meanwhile, then update_current_pos
# (the simulator reads the encoders at the start: with the motors on nothing moves them meanwhile)
BOOTLOADER_S = 0.5  # after the DTR reset, bytes go to the bootloader and are lost (an estimate)
INIT_S = 1.2  # setup() to the command loop: swift_init's delay(1000) and the rest
POWER_REPORT_S = 1.0  # the first @5 after the command loop starts (the service's power check)
# Marlin's setup: the banner, the reset cause (DTR: an external reset) and Config_PrintSettings.
BOOT_LINES = (
    "start", "echo: External Reset", "Marlin 1.1.0-RC7",
    "echo: Last Updated: 2016-07-31 12:00 | Author: (none, default config)", "Compiled: Sep 20 2017",
    "echo: Free Memory: 3017  PlannerBufferBytes: 1200", "echo:Hardcoded Default Settings Loaded",
    "echo:Steps per unit:", "echo:  M92 X320.00 Y320.00 Z320.00 E84.88",
    "echo:Maximum feedrates (mm/s):", "echo:  M203 X2000.00 Y2000.00 Z2000.00 E25.00",
    "echo:Maximum Acceleration (mm/s2):", "echo:  M201 X2000 Y2000 Z2000 E10000",
    "echo:Accelerations: P=printing, R=retract and T=travel", "echo:  M204 P25.00 R25.00 T100.00",
    "echo:Advanced variables: S=Min feedrate (mm/s), T=Min travel feedrate (mm/s), B=minimum segment time (ms), "
    "X=maximum XY jerk (mm/s),  Z=maximum Z jerk (mm/s),  E=maximum E jerk (mm/s)",
    "echo:  M205 S0.00 T0.00 B20000 X1.00 Z1.00 E5.00", "echo:Home offset (mm)", "echo:  M206 X0.00 Y0.00 Z0.00",
    "echo:PID settings:", "echo:  M301 P22.20 I1.08 D114.00", "echo:Filament settings: Disabled",
    "echo:  M200 D1.75", "echo:  M200 D0",
)
NO_POWER = "No Power Connected!"  # update_current_pos without 12 V, and @3 in its place
UNSET_ANGLES = np.zeros(3)  # what the firmware believes after a boot that could not read the encoders
# process_next_command sets needReply for these: "ok " + the reply + println (CR LF), or "E<n> " + the
# reply + CR LF; every other known command gets ok_to_send's bare "ok" + LF, whatever it did.
NEEDS_REPLY = frozenset({
    "G0", "G1", "G2201", "G2204", "G2205",
    "M2200", "M2203", "M2211", "M2220", "M2221", "M2222", "M2245", "M2304", "M2305", "M2306", "M2307", "M2401",
    "P2200", "P2201", "P2202", "P2203", "P2204", "P2205", "P2206", "P2220", "P2221", "P2231", "P2232", "P2233",
    "P2234", "P2240", "P2241", "P2242", "P2245", "P2400",
})
CR = "\r"  # the port ends every line with LF (SERIAL_EOL); println and the reports' "\r\n" add this first


class Firmware3(Interpreter):
    """The 3.2.0 command interpreter: one command loop, replies in order, moves block the loop."""

    VERSION = FIRMWARE_VERSION
    LINE_END = "\n"  # Marlin's SERIAL_EOL; lines that end in CR LF carry their CR
    RX_BYTES = 64  # HardwareSerial's ring (Arduino core, SERIAL_RX_BUFFER_SIZE)
    QUEUE_SLOTS = 4  # Marlin BUFSIZE: the running command and three read ahead

    def __init__(self, arm) -> None:
        super().__init__(arm)
        self._feed = DEFAULT_FEED
        self._discard_until = -1.0
        self._commanded_xyz: np.ndarray | None = None  # current_position after a queued move
        self._last_block_direction: np.ndarray | None = None  # of the last segment queued (joint degrees)
        self._power_reported: bool | None = None
        self._next_power_report: float | None = None
        self._tip_reported = arm.tip_switch
        nominal = firmware.MODE_OFFSETS[Mode.NORMAL]
        self._stored_tool = (Mode.NORMAL, nominal.height_mm, nominal.front_mm)  # the on-chip EEPROM's
        # the on-chip EEPROM's reference, as what it adds to the body's encoder readings: none as
        # the arm left the factory, the reading less the body's once M2401 stored the pose anew
        self._reference_bias = np.zeros(3)
        # M2211/M2212's view of the on-chip EEPROM: bytes by address, blank (0xFF) as it leaves the
        # factory. What the firmware itself keeps there (reference, mode, offsets) is modelled by
        # meaning above, not at its addresses (docs/firmware.md).
        self._eeprom = bytearray(b"\xff" * EEPROM_BYTES)

    # ---- start-up ----
    def boot(self) -> list[tuple[float, str]]:
        self.state = FirmwareState()
        self._restore_tool()
        self._feed, self._discard_until, self._commanded_xyz = DEFAULT_FEED, -1.0, None
        self.arm.halt()
        self.arm.motors_on = [True] * 4
        lines = [(BOOTLOADER_S, BOOT_LINES[0])] + [(0.0, line) for line in BOOT_LINES[1:]]
        if self.arm.power:
            self.arm.take_encoders_as_position(self._reference_bias)  # swift_init: update_current_pos
        else:
            self.arm.forget_position(UNSET_ANGLES)  # the encoders need the 12 V: nothing is read
            self._commanded_xyz = np.zeros(3)  # and current_position stays as RAM starts: P2220 says 0, 0, 0
            lines.append((0.0, NO_POWER + CR))
        self._power_reported = None
        self._next_power_report = None
        return lines + [(INIT_S, "")]

    def _update_current_pos(self) -> None:
        """uArmSwift.cpp:update_current_pos: the encoders become the position (with 12 V only)."""
        self._commanded_xyz = None
        if self.arm.power:
            self.arm.take_encoders_as_position(self._reference_bias)

    def encoder_reading(self) -> np.ndarray:
        return self.arm.encoder_angles() + self._reference_bias

    def started(self) -> None:
        """The command loop has begun: the power report follows a second later."""
        self._next_power_report = self.arm.now() + POWER_REPORT_S

    # ---- replies ----
    def unknown(self, text: str) -> Execution:
        return Execution(f'echo:Unknown command: "{text}"')

    def receive_line(self, line: str) -> Execution | None:
        # process_next_command takes the code letter as it is: only upper-case G, M and P are
        # commands; code_seen() looks for upper-case parameter letters, so lower-case ones are unseen.
        body = line.split(" ", 1)[1].lstrip() if line.startswith("#") and " " in line else line
        if body[:1] not in ("G", "M", "P"):
            return self.unknown(body)
        return super().receive_line(" ".join(token for token in line.split() if not token[:1].islower()))

    def shape(self, command: Command, status: str, payload: str, send_at: float | None) -> Execution:
        printed_before, _, status = status.rpartition("\r\n")  # a line the command printed first
        prefix = f"${command.id} " if command.id else ""  # `#0` is no id: serialNum > 0 only
        if command.code not in NEEDS_REPLY:
            reply = f"{prefix}ok"  # ok_to_send, whatever the command made of its parameters
        elif status.startswith("ok E"):
            # the forced `ok E22 unreachable`: the reply text ends in CR LF and println adds one more
            reply = f"{prefix}ok {status[3:]} {payload}\r\n{CR}"
        else:
            reply = f"{prefix}{status} {payload}{CR}"
        blocks = send_at is not None
        # While a command holds the loop (a G0 waiting for planner space, G2203, G2004, M17's delay)
        # nothing reads the serial port: bytes wait in the 64-byte ring (idle() does not read).
        reply = f"{printed_before}\r\n{reply}" if printed_before else reply
        return Execution(reply, send_at, blocks, drops_queued=command.code == "M2000")

    # ---- reports ----
    def poll_reports(self) -> list[str]:
        """Lines due now: ``@3`` at the interval, ``@9 V0`` when motion stops, ``@4`` buttons
        (after ``M2213 V0``), ``@5`` power, ``@6`` tip switch."""
        with self.arm.lock:
            lines = []
            if self.motion_stopped() and self.state.motion_report:
                lines.append("@9 V0")
            lines += [line if self.arm.power else NO_POWER for line in self.interval_reports(2)]
            lines = [line + CR for line in lines]
            for button, long in self.arm.take_button_events():
                lines += self._button(button, long)
            if self._next_power_report is not None and self.arm.now() >= self._next_power_report:
                if self._power_reported != self.arm.power:
                    self._power_reported = self.arm.power
                    lines.append(f"@5 V{int(self.arm.power)}{CR}")
            if self.arm.tip_switch != self._tip_reported:
                self._tip_reported = self.arm.tip_switch
                lines.append(f"@6 N0 V{int(self.arm.tip_switch)}{CR}")
            return lines

    def _button(self, button: Button, long: bool) -> list[str]:
        if self.state.buttons_reported:
            return [f"@4 B{int(button)} V{2 if long else 1}{CR}"]
        if button is Button.MENU and not long:
            # handleButtonEvent: a menu click starts learning mode, which lets the motors go.
            self.arm.halt()
            self.arm.motors_on = [False] * 4
        return []

    # ---- motion ----
    def _feed_of(self, c: Command) -> float:
        """F is modal and taken only when positive (gcode_get_destination)."""
        feed = c.number("F", 0.0)
        if feed > 0:
            self._feed = feed
        return self._feed

    def _plan(self, end_angles: np.ndarray, feed: float, straight: tuple | None = None) -> float:
        """Queue the move; the reply time (its last segment queued). ``feed``: degrees/min of the
        joint-space vector, what the planner makes of F."""
        t = self.arm.now()
        start_angles = self.arm.planned_angles()
        if straight is not None:
            a, b = straight
            u = np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b - a) / 2.0) + 2))[:, None]
            points = a + u * (b - a)
            path = np.stack(firmware.ik(points[:, 0], points[:, 1], points[:, 2], self.state.tool), axis=1)
            # line_to_destination skips the segments it cannot reach: the planner sees the rest.
            path = path[np.all(np.isfinite(path), axis=1)]
            if len(path) < 2:
                path = np.stack([start_angles, end_angles])
            length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
        else:
            length = float(np.linalg.norm(end_angles - start_angles))
            path = np.stack([start_angles, end_angles])
        if straight is not None:  # line_to_destination's segments: the speed they reach
            speed = firmware.g0_joint_speed(length, float(np.linalg.norm(straight[1] - straight[0])), feed,
                                            self.state.mode)
        else:
            speed = min(feed / 60.0, MAX_JOINT_SPEED_DEG_S)
        accel = ACCELERATION_DEG_S2[self.state.mode]
        duration = move_duration(length, speed, accel)
        block = Block(length, speed, accel, self._junction_speed(path[1] - path[0], speed))
        self._last_block_direction = path[-1] - path[-2]
        if not self.arm.power or t < self._discard_until:
            # No 12 V: the steppers step but the motors do not turn. Just after M2000: the stepper
            # ISR throws the blocks away. Either way the firmware now believes it is at the target.
            self.arm.forget_position(end_angles)
            return t
        if straight is None:
            motion = self.arm.plan(end_angles, duration, block=block)
        else:
            motion = self.arm.plan(end_angles, duration, a, b, self.state.tool, block=block)
        return max(t, motion.end - PLANNER_LOOKAHEAD_S)

    def _junction_speed(self, direction: np.ndarray, speed: float) -> float:
        """planner.cpp's jerk rule, with the arm's axes: XY jerk on the base and left joints
        together, Z jerk on the right one; from rest (nothing queued): the jerk itself."""
        jerk = JERK_DEG_S[self.state.mode]
        previous = self._last_block_direction
        if previous is None or not self.arm.is_moving():
            return min(jerk, speed)
        return jerk_junction_speed(previous, direction, speed, jerk)

    def _move_to(self, target: np.ndarray, feed: float, straight: bool = True) -> Result:
        """``straight``: G0/G1/G2204 check the path (routine_valid); the polar moves do not. There is
        no power check: without 12 V the move is answered as usual and nothing turns."""
        start = self.planned_xyz()
        x, y, z = (float(v) for v in target)
        if int(firmware.reach(x, y, z, self.state.tool)) != Reach.OK:
            return "ok E22", "unreachable", None
        if straight and firmware.path_crosses_min_radius(start, target, self.state.tool)[0]:
            return "ok E26", "unreachable", None
        end_angles = np.array(firmware.ik(x, y, z, self.state.tool), dtype=float)
        self.state.last_target = (x, y, z)
        self._commanded_xyz = np.asarray(target, dtype=float)  # set_current_to_destination
        return "ok", "", self._plan(end_angles, feed, (start, target))

    def _g0(self, c: Command) -> Result:
        cur = self.planned_xyz()
        target = np.array([c.number("X", cur[0]), c.number("Y", cur[1]), c.number("Z", cur[2])])
        return self._move_to(target, self._feed_of(c))

    def _g2204(self, c: Command) -> Result:
        target = self.planned_xyz() + np.array([c.number("X", 0.0), c.number("Y", 0.0), c.number("Z", 0.0)])
        return self._move_to(target, self._feed_of(c))

    def _g2201(self, c: Command) -> Result:
        s, r, h = firmware.polar_from_cartesian(*self.planned_xyz())
        target = np.array(firmware.cartesian_from_polar(c.number("S", float(s)), c.number("R", float(r)),
                                                        c.number("H", float(h))), dtype=float)
        status, payload, send_at = self._move_to(target, self._feed_of(c), straight=False)
        # G2201's result (gcode_get_destination_polor) is not forced to ok: `$n E22`
        if status.startswith("ok E"):
            return status[3:], "", None
        return status, payload, send_at

    def _g2205(self, c: Command) -> Result:
        s, r, h = firmware.polar_from_cartesian(*self.planned_xyz())
        target = np.array(firmware.cartesian_from_polar(float(s) + c.number("S", 0.0), float(r) + c.number("R", 0.0),
                                                        float(h) + c.number("H", 0.0)), dtype=float)
        return self._move_to(target, self._feed_of(c), straight=False)

    def _g2202(self, c: Command) -> Result:
        joint, value = int(c.number("N")), c.number("V")
        if joint == 3:
            if not 0.0 <= value <= 180.0:
                return "E22", "", None
            self.state.wrist_deg = value
            self.arm.wrist_pot_deg = value
            return "ok", "", None
        if joint not in (0, 1, 2):
            return "E21", "", None
        angles = self.arm.planned_angles()
        angles[joint] = value
        if int(firmware.joint_reach(*angles)) != Reach.OK:
            return "E22", "", None
        self._commanded_xyz = np.array(firmware.fk(angles[0], angles[1], angles[2], self.state.tool), dtype=float)
        return "ok", "", self._plan(angles, self._feed_of(c))

    def _g2203(self, c: Command) -> Result:
        return "ok", "", self.arm.motion_end()

    def _g2004(self, c: Command) -> Result:
        # gcode_G4 first waits for the motion to end, then dwells P ms (or S s).
        dwell = c.number("P", 0.0) / 1000.0 if "P" in c.params else c.number("S", 0.0)
        return "ok", "", self.arm.motion_end() + dwell

    def _m2000(self, c: Command) -> Result:
        # uarm_gcode_M2000: the planner is emptied, the queued commands are dropped, and the
        # position is read back from the encoders (update_current_pos).
        self.arm.halt()
        self._discard_until = self.arm.now() + STOP_DISCARD_S
        self._update_current_pos()
        return self._no_power_note("ok"), "", None

    def _no_power_note(self, status: str) -> str:
        """update_current_pos prints its complaint before the reply when there is no 12 V."""
        return status if self.arm.power else f"{NO_POWER}\r\n{status}"

    def _attach_all(self, c: Command) -> Result:
        self.arm.motors_on = [True] * 4
        self._update_current_pos()
        return self._no_power_note("ok"), "", self.arm.now() + M17_DELAY_S

    def _detach_all(self, c: Command) -> Result:
        # M2019 is disable_all_steppers() alone: the firmware's position is left as it was.
        self.arm.halt()
        self.arm.motors_on = [False] * 4
        return "ok", "", None

    def _attach_one(self, c: Command, on: bool) -> Result:
        joint = int(c.number("N"))
        if joint not in range(4):
            return "E21", "", None
        if not on:
            self.arm.halt()
        self.arm.motors_on[joint] = on
        return "ok", "", None

    def _attached(self, c: Command) -> Result:
        joint = int(c.number("N"))
        if joint not in range(4):
            return "ok", "V0", None  # uarm_gcode_M2203: `attached` stays false
        return "ok", f"V{int(self.arm.motors_on[joint])}", None

    def _m2120(self, c: Command) -> Result:
        interval = c.number("V")
        if interval < 0:
            return "E21", "", None
        self.set_report_interval(interval)
        return "ok", "", None

    def _m2122(self, c: Command) -> Result:
        self.state.motion_report = c.number("V") != 0
        return "ok", "", None

    def _m2213(self, c: Command) -> Result:
        self.state.buttons_reported = c.number("V") == 0
        return "ok", "", None

    def _m2220(self, c: Command) -> Result:
        b, l, r = firmware.ik(c.number("X"), c.number("Y"), c.number("Z"), self.state.tool)
        if int(firmware.joint_reach(b, l, r)) != Reach.OK:
            return "E22", "", None
        return "ok", f"B{float(b):.2f} L{float(l):.2f} R{float(r):.2f}", None

    def _m2221(self, c: Command) -> Result:
        x, y, z = firmware.fk(c.number("B"), c.number("L"), c.number("R"), self.state.tool)
        return "ok", f"X{float(x):.2f} Y{float(y):.2f} Z{float(z):.2f}", None

    def _m2222(self, c: Command) -> Result:
        code = int(firmware.reach(c.number("X"), c.number("Y"), c.number("Z"), self.state.tool))
        return "ok", f"V{1 if code == Reach.OK else 0}", None

    def _m2231(self, c: Command) -> Result:
        self.state.pump = c.number("V") != 0
        return "ok", "", None

    def _m2232(self, c: Command) -> Result:
        self.state.gripper = c.number("V") != 0
        return "ok", "", None

    def _m2400(self, c: Command) -> Result:
        if "S" not in c.params:
            return "ok", "", None
        mode = int(c.number("S")) % 256  # code_value_byte
        if mode in range(4):  # set_user_mode ignores the rest
            self.set_tool(Mode(mode))
            self._store_tool()
        self._update_current_pos()
        return "ok", "", None

    def _m2401(self, c: Command) -> Result:
        if not self.arm.power:
            return "E24", "", None
        # uarm_gcode_M2401: the pose the arm stands in now becomes the reference (set A with the
        # unlock key, set B for "B"): the encoders read there from now on the set's angles.
        if "V" in c.params:
            if c.params["V"] != CALIBRATION_KEY:
                return "E25", "", None
            reference = REFERENCE_A_DEG
        elif "B" in c.params:
            reference = REFERENCE_B_DEG
        else:
            return "E25", "", None
        self._reference_bias = reference - self.arm.encoder_angles()
        self._update_current_pos()
        return "ok", "", None

    def _eeprom_slot(self, c: Command) -> tuple[int, str] | None:
        """(address, struct format) of an M2211/M2212 on the on-chip EEPROM (N0), else None."""
        if not all(k in c.params for k in "NAT"):
            return None
        address, kind = int(c.number("A")), EEPROM_TYPES.get(int(c.number("T")))
        if int(c.number("N")) != 0 or kind is None or not 0 <= address <= EEPROM_BYTES - struct.calcsize(kind):
            return None
        return address, kind

    def _m2211(self, c: Command) -> Result:
        """uarm_gcode_M2211 on getE2PROMData: the value at A as a T (1: byte, 2: int, 4: float)."""
        if not all(k in c.params for k in "NAT"):
            return "E21", "", None
        slot = self._eeprom_slot(c)
        if slot is None:  # the external EEPROMs (N1, N2) are not modelled; an unknown T prints nothing
            return "ok", "", None
        address, kind = slot
        (value,) = struct.unpack_from(kind, self._eeprom, address)
        if kind == "<f":  # msprintf's %f: dtostrf(value, 4, 2)
            text = "nan" if math.isnan(value) else "inf" if math.isinf(value) else f"{value:4.2f}"
            return "ok", f"V{text}", None
        return "ok", f"V{int(value)}", None

    def _m2212(self, c: Command) -> Result:
        """uarm_gcode_M2212 on setE2PROMData: V stored at A as a T; answered ok whatever it made of it."""
        slot = self._eeprom_slot(c)
        if slot is not None and "V" in c.params:
            address, kind = slot
            struct.pack_into(kind, self._eeprom, address, stored(c.number("V"), kind))
        return "ok", "", None

    def _m2245(self, c: Command) -> Result:
        """uarm_gcode_M2245: the Bluetooth module's name (up to 11 characters), set by the module."""
        if "V" not in c.params:
            return "E25", "Format Error!", None
        return "ok", "", None

    def _m2410(self, c: Command) -> Result:
        if "S" in c.params:
            return self._set_offset(c.number("S"), "height")
        if not self.arm.power:
            return "ok", "", None
        # without S: the wrist's own height (getXYZFromAngleOrigin) + 0.3, so the tool is just below Z 0
        b, l, r = self.encoder_reading()
        wrist_z = float(firmware.fk(b, l, r, ToolOffset(0.0, 0.0))[2])
        return self._set_offset(wrist_z + 0.3, "height")

    def _m2411(self, c: Command) -> Result:
        return self._set_offset(c.number("S"), "front") if "S" in c.params else ("ok", "", None)

    def _set_offset(self, value: float, which: Literal["height", "front"]) -> Result:
        """M2410 (height) and M2411 (front): taken as they come and stored in the EEPROM (the boot
        checks them); without 12 V they silently do nothing."""
        if self.arm.power:
            if which == "height":
                self.set_tool(height=value)
            else:
                self.set_tool(front=value)
            self._store_tool()
            self._update_current_pos()
        return "ok", "", None

    def _store_tool(self) -> None:
        """save_user_mode, save_height_offset, save_front_offset: they outlive a reset."""
        self._stored_tool = (self.state.mode, self.state.tool.height_mm, self.state.tool.front_mm)

    def _restore_tool(self) -> None:
        """init_user_mode: the stored mode and offsets; an offset outside 0..150 mm gets the mode's default."""
        mode, height, front = self._stored_tool
        default = firmware.MODE_OFFSETS[mode]
        self.set_tool(mode, height if 0.0 <= height <= 150.0 else default.height_mm,
                      front if 0.0 <= front <= 150.0 else default.front_mm)

    def _query_angles(self, c: Command) -> Result:
        b, l, r = self.encoder_reading()
        return "ok", f"B{b:.2f} L{l:.2f} R{r:.2f}", None

    def _query_joint(self, c: Command) -> Result:
        joint = int(c.number("N"))
        if joint not in range(4):
            return "E22", "", None
        value = self.reported_wrist_deg() if joint == 3 else self.encoder_reading()[joint]
        # uarm_gcode_P2206 writes "V..\r\n" into the reply, which is then printed with println:
        # an empty line follows.
        return "ok", f"V{value:.2f}\r\n", None

    def _query_position(self, c: Command) -> Result:
        # uarm_gcode_P2220 prints current_position: a queued move's target, measured only after
        # boot, M17, M2000 and M2400 (update_current_pos).
        x, y, z = self._commanded_xyz if self._commanded_xyz is not None else self.reported_position()
        return "ok", f"X{x:.2f} Y{y:.2f} Z{z:.2f}", None

    def reported_wrist_deg(self) -> float:
        """get_current_angle_adc(E_AXIS), for P2206 N3 and @3's R: the wrist servo's potentiometer on
        A3 through map(adc, 98, 460, 0, 180), Arduino's integer map (whole degrees, truncated)."""
        counts = adc_counts(wrist_pot_mv(self.arm.wrist_pot_deg))
        return float(int((counts - 98) * 180 / 362))

    def _query_polar(self, c: Command) -> Result:
        s, r, h = firmware.polar_from_cartesian(*self.reported_position())
        return "ok", f"S{float(s):.2f} R{float(r):.2f} H{float(h):.2f}", None

    HANDLERS: dict[str, Callable[[Firmware3, Command], Result]] = {
        "G0": _g0,
        "G1": _g0,
        "G2201": _g2201,
        "G2202": _g2202,
        "G2203": _g2203,
        "G2204": _g2204,
        "G2205": _g2205,
        "G2004": _g2004,
        "M17": _attach_all,
        "M2019": _detach_all,
        "M2000": _m2000,
        "M2210": lambda fw, c: ("ok", "", None),  # the buzzer: nothing to hear here
        "M2120": _m2120,
        "M2122": _m2122,
        "M2200": lambda fw, c: ("ok", f"V{int(fw.arm.is_moving())}", None),
        "M2201": lambda fw, c: fw._attach_one(c, True),
        "M2202": lambda fw, c: fw._attach_one(c, False),
        "M2203": _attached,
        "M2213": _m2213,
        "M2220": _m2220,
        "M2221": _m2221,
        "M2222": _m2222,
        "M2231": _m2231,
        "M2232": _m2232,
        "M2400": _m2400,
        "M2211": _m2211,
        "M2212": _m2212,
        "M2245": _m2245,
        "M2401": _m2401,
        "M2410": _m2410,
        "M2411": _m2411,
        "P2200": _query_angles,
        "P2201": constant(DEVICE_NAME),
        "P2202": constant(HARDWARE_VERSION),
        "P2203": constant(FIRMWARE_VERSION),
        "P2204": constant(API_VERSION),
        "P2205": constant(MAC),
        "P2206": _query_joint,
        "P2220": _query_position,
        "P2221": _query_polar,
        "P2231": lambda fw, c: ("ok", f"V{fw.pump_reading()}", None),
        "P2232": lambda fw, c: ("ok", f"V{int(fw.state.gripper)}", None),
        "P2233": lambda fw, c: ("ok", f"V{int(fw.arm.tip_switch)}", None),
        "P2234": lambda fw, c: ("ok", f"V{int(fw.arm.power)}", None),
        "P2400": lambda fw, c: ("ok", f"V{int(fw.state.mode)}", None),
        "P2245": lambda fw, c: ("ok", "", None),  # uarm_gcode_P2245: an empty reply
    }
