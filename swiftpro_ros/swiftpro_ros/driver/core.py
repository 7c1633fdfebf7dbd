"""The driver's core: one owner of the serial link, the arm's state, and commands with checks."""
from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from types import ModuleType
from typing import Any

import numpy as np

from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.driver.stepping import SteppingRelation
from swiftpro_ros.errors import ProbeError, SpeedError, SwiftproError, UnreachableError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.protocol.dialects import dialect_for
from swiftpro_ros.protocol.messages import Report, ReportKind
from swiftpro_ros.protocol.pending import CommandError, Outcome, PendingCommand
from swiftpro_ros.protocol.transport import SerialLink

log = logging.getLogger("swiftpro_ros.driver")
HOME_XYZ_MM = (200.0, 0.0, 150.0)
DEFAULT_SPEED_MM_MIN = 6000.0
SETTLE_TIMEOUT_S = 60.0
READY_TIMEOUT_S = 20.0  # a command waits this long for the start-up to end before it fails
# A quick stop ends any motion within this long. 3.x reads M2000 only after the moves it holds:
# the one running (until its last segment is queued) and those read ahead (one per further slot in
# flight), so its moves go in pieces of STOP_WITHIN_S / (max_in_flight + 1) at most.
STOP_WITHIN_S = 0.5
PIECE_REFINEMENTS = 6  # at most this many recounts of a leg's pieces (each by the firmware's speed law)
STOP_REPLY_TIMEOUT_S = 5.0  # the stop's own reply (both firmwares answer it at once once read)
# Speeds a move may be given, mm/min (the tool's average along the move). The slowest: 1 mm/s,
# where a 3.x piece of STOP_WITHIN_S / 3 is 0.17 mm, still some steps of every drive; slower
# moves are no use on this arm and would stall behind the firmware's rounding of F.
MIN_SPEED_MM_MIN = 60.0
MAX_SPEED_MM_MIN = 20000.0  # 333 mm/s: beyond what either firmware's planner reaches on its accelerations
# A waited move fails (and is stopped) if it has not ended this long after the time its length
# and speed take: the ramps, the resync's second and line time on top.
MOVE_TIME_FACTOR = 1.5
MOVE_TIME_MARGIN_S = 5.0
WAIT_SLICE_S = 0.05  # waits look this often whether a stop came
# 4.x: the arm is at rest when its encoders read alike (less than a 12-bit count apart) twice, where
# it was sent (within ARRIVED_DEG: two counts), or anywhere for STILL_S (slower than the slowest move
# changes a reading: 60 mm/min turns a joint two counts in that time).
AT_REST_DEG = 0.05
ARRIVED_DEG = 0.2
STILL_S = 0.5
REST_POLL_S = 0.2  # P2200 while waiting for rest: each reads the three sensors, which holds 4.x's loop
# 4.x holds a move's reply until the stepper idles: the reports showing the arm at the move's end
# this long with the reply not come, it is lost (a line the cable dropped), and the move done.
LOST_REPLY_AFTER_REST_S = 0.6
# A move's reply is awaited this long beyond the deadline its wait stops it at: the stop comes
# first, and the link never sends the move again after it (the two at the same time raced).
REPLY_GRACE_S = 2.0
APPROACH_DEG = 0.5  # more than half the largest backlash of hobby-grade drives (0.1-0.5 deg dead band)
# A move beyond the calibration's sampled region is said at most this often (a trajectory would say it per point).
REGION_WARNING_PERIOD_S = 60.0
MOVE_ATTEMPTS = 3  # a move whose command may or may not have run is planned again from where the arm is
PROBE_DEPTH_MM = 40.0  # how far below its start a probe looks for a surface, by default
MAX_PROBE_DEPTH_MM = 150.0
PROBE_SPEED_MM_MIN = 600.0  # the probe's steps: slow, so the cup meets the surface gently
PROBE_COARSE_MM = 0.5  # step while looking for the surface
PROBE_FINE_MM = 0.02  # step while closing in on the switch: below the encoders' 12-bit step at the tool


class MotionStopped(CommandError):
    """A waited motion ended by a quick stop (``SwiftproDriver.stop``)."""

    def __init__(self, command_line: str) -> None:
        super().__init__(command_line, Outcome.FAILED, "stopped: a quick stop came")


@dataclass(frozen=True)
class Probed:
    angles_deg: tuple[float, float, float]  # B, L, R where the tip switch closed, as the firmware reports them
    point_mm: tuple[float, float, float]  # the tool point there by the driver's model
    z_commanded_mm: float  # the firmware-frame height of the step that closed it


def crosses_min_radius(a: np.ndarray, b: np.ndarray, mode: firmware.Mode) -> bool:
    """The firmware refuses the path (E26), or a point on it is inside the target rule's circle
    (the firmware would skip those segments and swing the joints across the gap)."""
    if bool(firmware.path_crosses_min_radius(a, b, mode)[0]):
        return True
    samples = a + np.linspace(0.0, 1.0, 65)[:, None] * (b - a)
    return bool(np.any(firmware.reach(samples[:, 0], samples[:, 1], samples[:, 2], mode) == firmware.Reach.MIN_RADIUS))


def path_around_min_radius(start: np.ndarray, target: np.ndarray, mode: firmware.Mode) -> list[np.ndarray]:
    """Waypoints ending at ``target``: the target alone when the straight path is allowed, else points
    along an arc in polar coordinates (stretch, rotation, height) whose chords all stay outside."""
    if not crosses_min_radius(start, target, mode):
        return [target]
    s0, r0, h0 = (float(v) for v in firmware.polar_from_cartesian(*start))
    s1, r1, h1 = (float(v) for v in firmware.polar_from_cartesian(*target))
    stretch = max(s0, s1, 180.0)  # out to a comfortable radius, then round, then in
    for segments in (4, 8, 16, 32):
        u = np.linspace(0.0, 1.0, segments + 1)[1:]
        rotation = r0 + u * (r1 - r0)
        height = h0 + u * (h1 - h0)
        bulge = stretch - (1 - u) * s0 - u * s1
        radius = (1 - u) * s0 + u * s1 + np.sin(np.pi * u) * bulge
        points = [np.array(firmware.cartesian_from_polar(r, a, h), dtype=float).ravel()
                  for r, a, h in zip(radius, rotation, height)]
        points[-1] = target
        chain = [start] + points
        if all(not crosses_min_radius(a, b, mode) for a, b in zip(chain, chain[1:])) and \
                all(int(firmware.reach(p[0], p[1], p[2], mode)) == firmware.Reach.OK for p in points):
            return points
    return [target]  # no arc found: let the firmware say E26


def check_speed(speed_mm_min: float, what: str = "speed") -> float:
    """The speed as a float, or ``SpeedError`` saying the range it must lie in."""
    if not isinstance(speed_mm_min, (int, float)) or isinstance(speed_mm_min, bool) or \
            not MIN_SPEED_MM_MIN <= speed_mm_min <= MAX_SPEED_MM_MIN:
        raise SpeedError(f"{what} {speed_mm_min!r} mm/min is outside {MIN_SPEED_MM_MIN:g}..{MAX_SPEED_MM_MIN:g} mm/min")
    return float(speed_mm_min)


def move_duration_s(chain: list[np.ndarray], speed_mm_min: float) -> float:
    """How long the tool takes along the chain's straight legs at its average speed."""
    length = sum(float(np.linalg.norm(b - a)) for a, b in zip(chain, chain[1:]))
    return length / (speed_mm_min / 60.0)


def _in_pieces(chain: list[np.ndarray], speed_mm_min: float, piece_s: float, mode: firmware.Mode) -> list[np.ndarray]:
    """The chain's legs cut into pieces that 3.2.0 runs in at most ``piece_s`` at the speed (the end
    points after its start). 3.2.0 reads nothing while a G0 runs until its last segment is queued,
    so a quick stop acts only between moves: short pieces, which its planner joins without a halt,
    let it act within a few pieces. Timed by the speed the firmware reaches (``firmware.g0_choices``),
    not the speed asked: at high speeds a short G0's segments are too short to reach it, so pieces
    cut by the asked speed ran up to 4x their time and a stop at 20000 mm/min came after 0.7 s."""
    longest = speed_mm_min / 60.0 * piece_s
    pieces = []
    for a, b in zip(chain, chain[1:]):
        count = max(1, int(np.ceil(np.linalg.norm(b - a) / longest)))
        for _ in range(PIECE_REFINEMENTS):
            cuts = [a + (b - a) * (k / count) for k in range(count + 1)]
            slowest = max(firmware.g0_choices(p, q, speed_mm_min, mode)[0].duration_s for p, q in
                          _widest_pieces(cuts, mode))
            if slowest <= piece_s:
                break
            # a piece's time goes about as the square root of its length where the law holds it back
            count = int(np.ceil(count * max(1.25, (slowest / piece_s) ** 2)))
        pieces += [a + (b - a) * (k / count) for k in range(1, count + 1)]
    return pieces


def _widest_pieces(cuts: list[np.ndarray], mode: firmware.Mode) -> list[tuple[np.ndarray, np.ndarray]]:
    """The pieces between ``cuts`` that turn the joints furthest (the firmware's slowest to run):
    the one with the largest joint-space chord, and the first and last (the line's ends)."""
    points = np.array(cuts)
    angles = np.stack(firmware.ik(points[:, 0], points[:, 1], points[:, 2], mode), axis=1)
    chords = np.linalg.norm(np.diff(angles, axis=0), axis=1)
    widest = int(np.nanargmax(chords)) if np.any(np.isfinite(chords)) else 0
    return [(points[k], points[k + 1]) for k in sorted({0, widest, len(points) - 2})]


class StandingAtEnd:
    """Watches the position reports for the arm standing at ``end`` (firmware angles, degrees):
    how long fresh reports have all put it within ``ARRIVED_DEG`` of there."""

    def __init__(self, end: np.ndarray) -> None:
        self.end = end
        self._last_stamp = 0.0
        self._since: float | None = None  # the stamp of the first report of this stand

    def standing_for(self, state: ArmState) -> float:
        """Seconds the reports up to ``state`` show the arm standing at the end (0: not)."""
        if state.stamp != self._last_stamp and state.valid:
            self._last_stamp = state.stamp
            angles = np.array([state.base_deg, state.left_deg, state.right_deg])
            at_end = bool(np.max(np.abs(angles - self.end)) < ARRIVED_DEG)
            self._since = (self._since if self._since is not None else state.stamp) if at_end else None
        return 0.0 if self._since is None else self._last_stamp - self._since


@dataclass(frozen=True)
class ArmState:
    """What the arm really reports, with the tool point from the driver's model."""

    base_deg: float = float("nan")
    left_deg: float = float("nan")
    right_deg: float = float("nan")
    wrist_deg: float = float("nan")
    x_mm: float = float("nan")
    y_mm: float = float("nan")
    z_mm: float = float("nan")
    pump: bool = False
    gripper: bool = False
    attached: bool = True
    power: bool = True  # the 12 V supply, as the board reports it (P2234, @5)
    stamp: float = 0.0  # time.time() of the report the angles came from; 0 = none yet

    @property
    def valid(self) -> bool:
        return self.stamp > 0


class SwiftproDriver:
    """Wraps a ``SerialLink``: restores report settings on (re)connect, tracks state from ``@3``."""

    def __init__(self, link: SerialLink, model: ArmModel, report_rate_hz: float = 20.0,
                 move_timeout_s: float = SETTLE_TIMEOUT_S, approach_deg: float = APPROACH_DEG) -> None:
        if report_rate_hz <= 0:
            raise ValueError("report rate must be positive")
        self.link = link
        self._kinematics: ModuleType = firmware  # the firmware generation's, from P2203
        self.model = model
        self.report_rate_hz = report_rate_hz  # asked; reports_hz(): what the firmware gets
        self._said_report_cap = False
        self.move_timeout_s = move_timeout_s
        self._state = ArmState()
        self._resync_before_move = False  # after a detach the arm may have been moved by hand
        self._stops = 0  # stop() calls: a probe ends at the next step after one
        self._lock = threading.Lock()
        # A stop and a chain's pieces are sent one at a time: a piece goes before the stop (and the
        # stop calls it off) or not at all. A move's pieces are submitted one by one; a stop that
        # came between two of them had let the rest go out behind it, and run (a Ctrl-C right after
        # a slow move began: the arm went on for 50 s of its own time).
        self._stop_lock = threading.Lock()
        self._state_callbacks: list[Callable[[ArmState], None]] = []
        self._target_callbacks: list[Callable[[np.ndarray], None]] = []
        self._button_callbacks: list[Callable[[int, int], None]] = []
        self._ready = threading.Event()  # the board has started and has its settings back
        self._last_path: list[PendingCommand] = []  # the moves of the last move_to
        self._last_path_end = np.zeros(3)
        # Where the firmware's planner stands after the last move sent (None: where the encoders
        # read, as after a start or M17), and what its stepping does to their reading.
        self._firmware_angles: np.ndarray | None = None
        self._stepping = SteppingRelation()
        self._last_approached = False  # whether the last move ended with the approach
        # Every joint ends a calibrated move coming up by this much, so the drives' backlash is the
        # same each time and the measured offset holds it (0: straight in).
        self.approach_deg = approach_deg
        self.firmware_version = ""
        link.on_report(self._on_report)
        link.on_connect(self._start_up)
        link.on_connection_change(lambda connected, _: None if connected else self._ready.clear())

    @property
    def model(self) -> ArmModel:
        return self._model

    @model.setter
    def model(self, model: ArmModel) -> None:
        """A new model (a calibration loaded) speaks the connected firmware's kinematics too."""
        model.kinematics = self._kinematics
        self._model = model
        self._firmware_model = ArmModel(model.mode, kinematics=self._kinematics)  # for uncorrected moves
        self._region_warned_at: float | None = None  # a new calibration's region is said anew

    # ---- state ----
    @property
    def state(self) -> ArmState:
        with self._lock:
            return self._state

    def on_state(self, callback: Callable[[ArmState], None]) -> None:
        self._state_callbacks.append(callback)

    def _update(self, **changes: Any) -> ArmState:  # ArmState's fields, each of its own type
        with self._lock:
            self._state = replace(self._state, **changes)
            state = self._state
        return state

    def on_target(self, callback: Callable[[np.ndarray], None]) -> None:
        """Hear every target a move is sent to (mm, the driver's frame), once it passed the checks."""
        self._target_callbacks.append(callback)

    def on_button(self, callback: Callable[[int, int], None]) -> None:
        """``callback(button, action)``: button 0 menu, 1 play; action 1 click, 2 long press."""
        self._button_callbacks.append(callback)

    @property
    def ready(self) -> bool:
        return self._ready.is_set()

    def wait_ready(self, timeout_s: float = READY_TIMEOUT_S) -> None:
        """Block until the board has started and has its settings; ``CommandError`` if it does not."""
        if not self._ready.wait(timeout_s):
            raise CommandError("(start-up)", Outcome.FAILED, f"the arm did not start within {timeout_s:g} s "
                               f"({self.link.stats.last_error or 'no answer'})")

    def _on_report(self, report: Report) -> None:
        if report.kind == ReportKind.BUTTON:
            values = report.values()
            if "B" in values and "V" in values:
                for callback in self._button_callbacks:
                    callback(int(values["B"]), int(values["V"]))
            return
        if report.kind == ReportKind.POWER:
            value = report.values().get("V")
            if value in (0.0, 1.0):  # a garbled report says nothing
                self._on_power(value == 1.0)
            return
        if report.kind != ReportKind.POSITION:
            return
        values = report.values()
        if not all(k in values for k in "XYZ"):
            return
        # @3 is the firmware's FK of its encoder angles: its exact inverse gives those angles back.
        b, l, r = (float(a) for a in self.model.kinematics.ik(values["X"], values["Y"], values["Z"], self.model.mode))
        self._set_angles(b, l, r, wrist_deg=values.get("R", float("nan")))

    def _set_angles(self, b: float, l: float, r: float, **more: float) -> None:
        if not np.isfinite([b, l, r]).all():
            return
        try:
            x, y, z = self.model.tool_point(b, l, r)
        except SwiftproError:  # a calibrated model that cannot close here: no tool point, no update
            return
        state = self._update(base_deg=b, left_deg=l, right_deg=r, x_mm=float(x), y_mm=float(y), z_mm=float(z),
                             stamp=time.time(), **more)
        for callback in self._state_callbacks:
            callback(state)

    def _start_up(self) -> None:
        """After every (re)connection and board reset: wait until the firmware answers (opening the
        port resets the board, and what is sent while it boots is lost), then restore the settings."""
        self._ready.clear()
        pause = 0.1
        while True:
            try:
                self.firmware_version = self.link.wait_for_firmware(timeout_s=None)
                restarts = self.link.stats.board_resets  # the boot is over: a banner from now on is a new one
                dialect = dialect_for(self.firmware_version)
                self.link.set_dialect(dialect)
                self._kinematics = dialect.kinematics
                self._model.kinematics = self._firmware_model.kinematics = self._kinematics
                self._restore_settings()
            except CommandError as error:
                if not self.link.connected:
                    raise
                log.warning("restoring the settings failed (%s): trying again in %.1f s", error.reason, pause)
                if self.link.wait_closed(pause):
                    return
                pause = min(pause * 2, 5.0)
                continue
            if self.link.stats.board_resets == restarts:
                break
            log.warning("the board restarted while its settings were restored: restoring them again")
        self._ready.set()

    def _restore_settings(self) -> None:
        """The mode, position reports at the rate, the buttons reported to us, and the toggles' state."""
        self.link.request("M2400", S=int(self.model.mode))
        self.link.request("M2120", V=round(1.0 / self.reports_hz(), 4))
        # The base's buttons: reported as @4 instead of the firmware's own actions (a menu click
        # would otherwise turn the motors off under a running program).
        if "M2213" not in self.link.dialect.unsupported:  # 4.x has no button reports
            try:
                self.link.request("M2213", V=0)
            except CommandError as error:  # not worth failing the start-up for
                if error.outcome is not Outcome.REJECTED and "does not know" not in error.reason:
                    raise
                log.warning("the base's buttons stay with the firmware: %s", error.reason)
        power = self.link.request("P2234").text_value() != "0"
        pump = self.link.request("P2231").text_value()
        gripper = self.link.request("P2232").text_value()
        attached = self.link.request("M2203", N=0).text_value()
        self._update(pump=pump != "0", gripper=gripper != "0", attached=attached == "1", power=power)
        if not power:
            # A board that booted without 12 V never read its encoders: its position is not the arm's.
            self._resync_before_move = True
            log.warning("the arm reports no 12 V power: moves fail (E24) until it is plugged in")
        self._firmware_angles = None  # the boot took the encoders' reading as the position
        self._stepping.clear()
        log.info("settings restored (firmware %s, mode %d, @3 at %g Hz)", self.firmware_version,
                 self.model.mode, self.reports_hz())

    def reports_hz(self) -> float:
        """The position reports' rate: the one asked, within what the firmware's motion allows
        (``Dialect.max_report_hz``; said once when it is less)."""
        allowed = self.link.dialect.max_report_hz
        if self.report_rate_hz > allowed and not self._said_report_cap:
            self._said_report_cap = True
            log.info("position reports at %g Hz, not the %g Hz asked: on firmware %s faster reports slow "
                     "the motion down (each reads the angle sensors in its main loop)", allowed,
                     self.report_rate_hz, self.link.dialect.name)
        return min(self.report_rate_hz, allowed)

    def _on_power(self, on: bool) -> None:
        with self._lock:
            was = self._state.power
            self._state = replace(self._state, power=on)
        if on and not was:
            log.info("12 V power is back: the position is read again before the next move")
            self._resync_before_move = True
        elif not on and was:
            log.warning("12 V power lost: moves fail (E24) until it is back")

    def read_angles(self) -> tuple[float, float, float]:
        """Drive angles B, L, R (deg) queried now with P2200 (the link has checked all three are there);
        the state follows them."""
        values = self.link.request("P2200").values()
        angles = values["B"], values["L"], values["R"]
        self._set_angles(*angles)
        return angles

    # ---- commands ----
    def move_to(self, x: float, y: float, z: float, speed_mm_min: float = DEFAULT_SPEED_MM_MIN,
                wait: bool = False, timeout_s: float | None = None, uncorrected: bool = False) -> PendingCommand:
        """Send the tool to (x, y, z) mm; raises ``UnreachableError`` before sending a refused target,
        ``SpeedError`` for a speed outside the range or one at which the move could not end within
        its timeout (``timeout_s``; by default its own duration and a margin, within ``move_timeout_s``).

        A straight path through the minimum radius (which the firmware refuses with E26) is replaced
        by an arc around the base (3.x). With ``wait`` it returns once the motion has finished
        (3.x: ``G2203`` answered; 4.x: the move's own ok), not merely acknowledged; a move that has
        not ended by its deadline is stopped and fails, and a stop ends the wait at once
        (``MotionStopped``). ``uncorrected``: (x, y, z) go to the firmware as they are, without the
        calibration (a plan's poses are the firmware's).
        """
        speed_mm_min = check_speed(speed_mm_min)
        if timeout_s is not None and not timeout_s > 0:
            raise ValueError(f"a move's timeout must be positive, not {timeout_s:g} s")
        self.wait_ready()  # the firmware's kinematics are known from then on
        model = self._firmware_model if uncorrected else self.model
        # Refused before anything is sent or asked; the point sent is checked once the stepping
        # relation has said what it is (a tenth of a degree moves it across the minimum radius).
        model.firmware_target(x, y, z, point_rules=False)
        if not uncorrected and self.model.outside_sampled_region(x, y, z):
            self._say_outside_region(x, y, z)
        if not self.state.power:
            # 3.2.0 answers a move without 12 V with ok and nothing turns: refuse it here, once the
            # arm itself says so again (its @5 comes only on a change, and could have been lost).
            if self.link.request("P2234").text_value() == "0":
                raise CommandError("G0", Outcome.REJECTED, "the arm has no 12 V power (P2234 says so): plug it in")
            self._on_power(True)  # power is back: the resync below reads the encoders first
        stops = self._stops
        for attempt in range(1, MOVE_ATTEMPTS + 1):
            sent = model.firmware_target(x, y, z) if uncorrected else self._target(x, y, z, measure=wait)
            chain, approached = self._plan_path(sent, speed_mm_min, not uncorrected)
            limit_s = self._time_limit(chain, speed_mm_min, timeout_s, (x, y, z))
            if attempt == 1:
                for callback in self._target_callbacks:
                    callback(np.array([x, y, z], dtype=float))
                self._resync()
                # from where the resync left it
                chain, approached = self._plan_path(sent, speed_mm_min, not uncorrected)
                limit_s = self._time_limit(chain, speed_mm_min, timeout_s, (x, y, z))
            moves = self._send_chain(chain, sent, speed_mm_min, limit_s + REPLY_GRACE_S, approached, stops)
            if not wait:
                return moves[-1]
            deadline = time.monotonic() + limit_s
            try:
                self.wait_motion(moves, deadline, stops, limit_s)
                return moves[-1]
            except MotionStopped:
                raise
            except CommandError as error:
                # Only a command whose reply was lost is uncertain (it may have run); a refusal, a
                # timeout with the arm busy or a lost link is the answer.
                if attempt == MOVE_ATTEMPTS or not any(c.maybe_ran for c in moves) or "did not end" in error.reason:
                    raise
                log.warning("move to (%.2f, %.2f, %.2f): %s; planning it again from where the arm is",
                            x, y, z, error.reason)
                self.wait_motion([], deadline, stops, limit_s)  # whatever did run ends first
                self.read_angles()
        raise AssertionError("unreachable")  # the loop returns or raises

    def _time_limit(self, chain: list[np.ndarray], speed_mm_min: float, timeout_s: float | None,
                    target: tuple[float, float, float]) -> float:
        """How long the move may take before it is stopped and fails; ``SpeedError`` if it could
        not end in time at this speed (saying the slowest speed that would)."""
        duration = move_duration_s(chain, speed_mm_min)
        own = duration * MOVE_TIME_FACTOR + MOVE_TIME_MARGIN_S
        limit = timeout_s if timeout_s is not None else min(own, self.move_timeout_s)
        fits = duration <= limit if timeout_s is not None else own <= self.move_timeout_s
        if not fits:
            available = limit if timeout_s is not None else \
                (self.move_timeout_s - MOVE_TIME_MARGIN_S) / MOVE_TIME_FACTOR
            length = duration * speed_mm_min / 60.0
            slowest = length / max(available, 1e-3) * 60.0
            which = f"its timeout of {limit:g} s" if timeout_s is not None else \
                f"the driver's move_timeout of {self.move_timeout_s:g} s (with {MOVE_TIME_MARGIN_S:g} s and " \
                f"{MOVE_TIME_FACTOR:g}x for the ramps)"
            raise SpeedError(f"move to ({target[0]:.2f}, {target[1]:.2f}, {target[2]:.2f}) mm at {speed_mm_min:g} "
                             f"mm/min: its {length:.0f} mm take about {duration:.0f} s, beyond {which}; "
                             f"give it {max(slowest, MIN_SPEED_MM_MIN):.0f} mm/min at least, or a longer timeout")
        return limit

    def wait_motion(self, commands: list[PendingCommand], deadline: float, stops: int, limit_s: float) -> None:
        """Wait for the commands' replies and then the motion's end (3.x: ``G2203`` answered; 4.x:
        the encoders read twice alike). A stop since ``stops`` ends the wait at once
        (``MotionStopped``); past ``deadline`` the arm is stopped and ``CommandError`` says the
        motion did not end in time."""
        self._wait_commands(commands, deadline, stops, limit_s)
        query = self.link.dialect.end_of_motion_query
        if query is not None:
            self._wait_commands([self.link.send(query, max(deadline - time.monotonic(), 0.0) + 1.0)], deadline,
                                stops, limit_s)
        else:
            self._wait_at_rest(commands[-1].line if commands else "G0", deadline, stops, limit_s)

    def _wait_at_rest(self, what: str, deadline: float, stops: int, limit_s: float) -> None:
        """Until the encoders read the same twice ``WAIT_SLICE_S`` apart where the firmware was sent
        (within ``ARRIVED_DEG``), or the same for ``STILL_S`` wherever they are (a real arm's
        encoders read off its commanded angles by their own error and the backlash)."""
        still_since, last = time.monotonic(), None
        end = self._firmware_angles
        while True:
            try:
                angles = np.array(self.read_angles())
            except CommandError as error:
                # A poll whose every send the line lost says nothing of the motion: poll again, to
                # the deadline; a lost link or a refusal ends the wait.
                if error.outcome is not Outcome.FAILED or not self.link.connected or time.monotonic() > deadline:
                    raise
                log.info("reading the angles at rest failed (%s): reading them again", error.reason)
                if self._stops != stops:
                    raise MotionStopped(what) from None
                time.sleep(REST_POLL_S)
                continue
            if self._stops != stops:
                raise MotionStopped(what)
            now = time.monotonic()
            if last is None or np.max(np.abs(angles - last)) >= AT_REST_DEG:
                still_since = now
            elif (end is not None and np.max(np.abs(angles - end)) < ARRIVED_DEG) or now - still_since >= STILL_S:
                return
            if now > deadline:
                self.stop()
                raise CommandError(what, Outcome.FAILED, f"the motion did not end within {limit_s:.1f} s: the arm was "
                                   "stopped")
            last = angles
            time.sleep(REST_POLL_S)

    def _wait_commands(self, commands: list[PendingCommand], deadline: float, stops: int, limit_s: float) -> None:
        standing = StandingAtEnd(self._firmware_angles) \
            if self.link.dialect.move_replies_at_idle and self._firmware_angles is not None else None
        for command in commands:
            while True:
                done = command.wait_done(WAIT_SLICE_S)
                if self._stops != stops:  # before its outcome: a stop calls queued moves off
                    raise MotionStopped(command.line)
                if done:
                    break
                stood = standing.standing_for(self.state) if standing is not None else 0.0
                if stood >= LOST_REPLY_AFTER_REST_S:
                    # every move before the last has run too: the arm stands where the last ends
                    for unanswered in [c for c in commands if not c.done()]:
                        self.link.presume_done(unanswered, f"the arm has stood at its end for {stood:.1f} s")
                    continue
                if time.monotonic() > deadline:
                    self.stop()
                    raise CommandError(command.line, Outcome.FAILED,
                                       f"the motion did not end within {limit_s:.1f} s: the arm was stopped")
            command.wait(0)  # its own failure or refusal (CommandError)
        if self._stops != stops:
            raise MotionStopped(commands[-1].line if commands else "G0")

    def _say_outside_region(self, x: float, y: float, z: float) -> None:
        now = time.monotonic()
        if self._region_warned_at is not None and now - self._region_warned_at < REGION_WARNING_PERIOD_S:
            return
        self._region_warned_at = now
        region = self.model.region
        log.warning("move to (%.2f, %.2f, %.2f) mm: beyond the region the calibration's poses sampled (%s, and near "
                    "one of them): its held-out figure does not hold there; record poses there to trust it (said at "
                    "most every %.0f s)", x, y, z, region.span() if region else "", REGION_WARNING_PERIOD_S)

    def _target(self, x: float, y: float, z: float, measure: bool) -> np.ndarray:
        """The point to send for (x, y, z). With a corrected calibration and the arm at rest after
        an approached move (``measure``), the encoders are read first: with the angles the
        firmware was sent, a pair for the stepping relation (``driver/stepping.py``), which then
        says what to command for the readings the calibration wants."""
        model = self.model
        # Only with corrections: without them the model knows no encoder error to take out, and a
        # reading's 12-bit step (0.088 deg, ~0.2 mm at the tool) would only add its own.
        if not model.calibrated or not model.corrections.any:
            return model.firmware_target(x, y, z)
        if (measure and self._firmware_angles is not None and self._last_approached
                and not any(not m.done() for m in self._last_path)):
            self._stepping.add(self._firmware_angles, np.array(self.read_angles()))
        return model.firmware_target(x, y, z, self._stepping.command_for)

    def _plan_path(self, sent: np.ndarray, speed_mm_min: float, approach: bool = True) -> tuple[list[np.ndarray], bool]:
        """The firmware-frame points a move to ``sent`` goes through, its start first, and whether
        it ends with the approach (``approach`` False: straight in, as an uncorrected move goes)."""
        state, kin, mode = self.state, self.model.kinematics, self.model.mode
        if any(not m.done() for m in self._last_path):
            start = self._last_path_end  # queued behind moves still on their way: starts where they end
        elif self._firmware_angles is not None and self._last_path and \
                all(m.outcome is Outcome.ACKNOWLEDGED for m in self._last_path):
            # Where the firmware's planner stands, as it checks the next path from there: a report
            # can be a moment old, from the end of the last move's motion.
            start = self._last_path_end
        elif state.valid:
            start = np.array(kin.fk(state.base_deg, state.left_deg, state.right_deg, mode)).ravel()
        else:
            # No report yet (a first move straight after the start, or reports off): where the arm
            # is decides the path round the minimum radius, its pieces and its time limit. Taking
            # the target for the start had timed a 130 mm first move at 0 s (stopped at 5 s).
            start = np.array(kin.fk(*self.read_angles(), mode)).ravel()
        dialect = self.link.dialect
        before = self._approach_point(sent) if approach else None
        end = sent if before is None else before
        # 3.x goes straight and refuses straight paths through its minimum radius: an arc goes
        # round; 4.x's G0 is one joint-space move and has no minimum radius.
        points = [end] if not dialect.straight_moves else path_around_min_radius(start, end, mode)
        if dialect.straight_moves:
            pieces = _in_pieces([start] + points, speed_mm_min, STOP_WITHIN_S / (self.link.max_in_flight + 1), mode)
            # A point the firmware would refuse (E22) is left out: between its neighbours the
            # firmware goes straight anyway, skipping what it cannot reach, as it did before.
            points = [p for p in pieces[:-1] if int(kin.reach(*p, mode)) == firmware.Reach.OK] + pieces[-1:]
        if before is not None:
            points.append(sent)
        return [start] + points, before is not None

    def _send_chain(self, chain: list[np.ndarray], sent: np.ndarray, speed_mm_min: float, timeout: float,
                    approached: bool, stops: int) -> list[PendingCommand]:
        """The chain's pieces, none once a stop has come since ``stops`` (``MotionStopped`` if that
        left nothing sent)."""
        moves = []
        for a, p in zip(chain, chain[1:]):
            with self._stop_lock:
                if self._stops != stops:
                    break
                moves.append(self.link.send("G0", timeout, X=p[0], Y=p[1], Z=p[2], F=self._feed(a, p, speed_mm_min)))
        if not moves:
            raise MotionStopped("G0")
        self.sent_path(moves, sent, approached=approached)
        return self._last_path

    def sent_path(self, moves: list[PendingCommand], end: np.ndarray, approached: bool = False) -> None:
        """Note the moves just sent (the next path starts behind them) and where they leave the
        firmware's planner, whichever model sent them (a stop or a restart makes it read the
        encoders again: None). Not the encoders' reading: those differ by their error where it last
        read them and the backlash."""
        self._last_path, self._last_path_end = moves, end
        self._firmware_angles = np.ravel(self.model.kinematics.ik(*end, self.model.mode))
        self._last_approached = approached

    def _approach_point(self, sent: np.ndarray) -> np.ndarray | None:
        """Where a move with a corrected model goes first so that every joint ends it coming up by
        ``approach_deg`` (None: no approach, or its point is out of the firmware's reach)."""
        if not self.model.calibrated or not self.model.corrections.any or self.approach_deg <= 0.0:
            return None
        kin, mode = self.model.kinematics, self.model.mode
        angles = np.ravel(kin.ik(*sent, mode)) - self.approach_deg
        if int(kin.joint_reach(*angles)) != firmware.Reach.OK:
            return None
        point = np.ravel(kin.fk(*angles, mode))
        return point if int(kin.reach(*point, mode)) == firmware.Reach.OK else None

    def _feed(self, start: np.ndarray, target: np.ndarray, speed_mm_min: float) -> float:
        """The F that makes the tool's average speed ``speed_mm_min``: F is a joint-space rate on both
        generations (3.x: degrees/min along its straight line's joint path; 4.x: units of 80 degrees
        per minute along the joint-space chord)."""
        dialect = self.link.dialect
        if not dialect.straight_moves:  # one joint-space move
            kin, mode = self.model.kinematics, self.model.mode
            distance = float(np.linalg.norm(np.subtract(target, start)))
            chord = float(np.linalg.norm(np.subtract(np.ravel(kin.ik(*target, mode)), np.ravel(kin.ik(*start, mode)))))
            degrees_per_min = speed_mm_min * chord / distance if distance > 1e-6 and np.isfinite(chord) else \
                speed_mm_min
        else:
            degrees_per_min = firmware.joint_feed(start, target, speed_mm_min, self.model.mode)
        return round(max(degrees_per_min / dialect.degrees_per_feed_unit, 0.01), 2)

    def _feed_choices(self, start: np.ndarray, target: np.ndarray, speed_mm_min: float) -> list[firmware.G0Choice]:
        """The Fs a stream may pick from to keep its time (``firmware.g0_choices``); 4.x: one."""
        if not self.link.dialect.straight_moves:
            distance = float(np.linalg.norm(np.subtract(target, start)))
            return [firmware.G0Choice(self._feed(start, target, speed_mm_min), distance / (speed_mm_min / 60.0))]
        return [firmware.G0Choice(round(max(c.feed, 0.01), 2), c.duration_s)
                for c in firmware.g0_choices(start, target, speed_mm_min, self.model.mode)]

    def tip_switch(self) -> bool:
        """The suction cup's tip switch now (``P2233``; both generations answer at once)."""
        return self.link.request("P2233").text_value() == "1"

    def probe(self, x: float, y: float, z_start: float, max_depth_mm: float = PROBE_DEPTH_MM,
              speed_mm_min: float = PROBE_SPEED_MM_MIN) -> Probed:
        """Touch the surface below (x, y) (firmware frame, mm) with the tip switch and return the
        drive angles where it closed; back at ``z_start`` afterwards, whatever happened.

        Neither firmware stops a move when the switch closes (it only reports it), and a stop
        command acts late on 3.2.0 (after the move's last segment is planned) and leaves queued
        moves running on 4.x. So the descent is a staircase of short moves, each finished before
        the switch is asked: ``PROBE_COARSE_MM`` steps until it closes, up until it opens again,
        then ``PROBE_FINE_MM`` steps. The arm overshoots the switch by one fine step at most.
        """
        if not 0.0 < max_depth_mm <= MAX_PROBE_DEPTH_MM:
            raise ProbeError(f"probe depth {max_depth_mm:g} mm is outside 0..{MAX_PROBE_DEPTH_MM:g}")
        kin, mode = self.model.kinematics, self.model.mode
        code = int(kin.reach(x, y, z_start, mode))
        if code != firmware.Reach.OK:
            raise UnreachableError(f"probe over ({x:.2f}, {y:.2f}) from z {z_start:.2f} mm: the start is unreachable: "
                                   f"{kin.describe(code)}")
        # As deep as asked, or as the firmware lets the arm go below this point, whichever is less.
        depths = np.arange(0.0, max_depth_mm + PROBE_COARSE_MM, PROBE_COARSE_MM).clip(max=max_depth_mm)
        reachable = kin.reach(np.full(len(depths), x), np.full(len(depths), y), z_start - depths, mode) == \
            firmware.Reach.OK
        first_out = int(np.argmin(reachable)) if not reachable.all() else len(depths)
        bottom = z_start - depths[max(first_out - 1, 0)]
        if bottom >= z_start:
            raise UnreachableError(f"probe over ({x:.2f}, {y:.2f}): the arm cannot go below z {z_start:.2f} mm there")
        speed_mm_min = check_speed(speed_mm_min, "probe speed")
        self.wait_ready()
        stops = self._stops
        self._resync()
        # To the start as any move goes (3.x: round the minimum radius, in pieces), in the firmware frame.
        start = np.array([x, y, z_start])
        chain, approached = self._plan_path(start, DEFAULT_SPEED_MM_MIN)
        limit_s = self._time_limit(chain, DEFAULT_SPEED_MM_MIN, None, (x, y, z_start))
        try:
            moves = self._send_chain(chain, start, DEFAULT_SPEED_MM_MIN, limit_s, approached, stops)
            self.wait_motion(moves, time.monotonic() + limit_s, stops, limit_s)
        except MotionStopped:
            raise ProbeError("the probe was stopped on its way to the start") from None
        if self.tip_switch():
            raise ProbeError(f"the tip switch is closed already at ({x:.2f}, {y:.2f}, {z_start:.2f}) mm: start higher")
        try:
            z = self._descend(x, y, z_start, bottom, PROBE_COARSE_MM, speed_mm_min)
            if z is None:
                raise ProbeError(f"nothing touched within {z_start - bottom:g} mm below ({x:.2f}, {y:.2f}, "
                                 f"{z_start:.2f}) mm" + ("" if bottom <= z_start - max_depth_mm + 1e-9 else
                                                         " (as deep as the arm reaches there)"))
            while self.tip_switch() and z < z_start:  # back up until it opens, then close in finely
                z = min(z + PROBE_FINE_MM * 5, z_start)
                self._firmware_step(np.array([x, y, z]), speed_mm_min, stops)
            z = self._descend(x, y, z, bottom, PROBE_FINE_MM, speed_mm_min)
            if z is None:
                raise ProbeError(f"the tip switch opened and did not close again within {max_depth_mm:g} mm")
            angles = self.read_angles()
        finally:
            if self._stops == stops:  # after a stop the arm stays where it stopped
                self._firmware_step(np.array([x, y, z_start]), speed_mm_min, stops)
        point = self.model.tool_point(*angles)
        px, py, pz = (float(v) for v in np.ravel(point))
        return Probed(angles, (px, py, pz), z)

    def _descend(self, x: float, y: float, z: float, bottom: float, step: float, speed_mm_min: float) -> float | None:
        """Down from z in ``step`` mm moves until the switch closes (the z there) or ``bottom`` (None)."""
        stops = self._stops
        while z > bottom + 1e-9:
            z = max(z - step, bottom)
            self._firmware_step(np.array([x, y, z]), speed_mm_min, stops)
            if self.tip_switch():
                return z
        return None

    def _firmware_step(self, target: np.ndarray, speed_mm_min: float, stops: int) -> None:
        """One straight move to a firmware-frame point, waited for until the motion has ended (no
        model, no pieces, no approach: a probe's steps are short and vertical); ``ProbeError`` once
        a stop came."""
        if self._stops != stops:
            raise ProbeError("the probe was stopped: the arm stays where it stopped")
        state, kin, mode = self.state, self.model.kinematics, self.model.mode
        start = np.array(kin.fk(state.base_deg, state.left_deg, state.right_deg, mode)).ravel() if state.valid \
            else target
        limit_s = self._time_limit([start, target], speed_mm_min, None, tuple(target))
        self.sent_path([self.link.send("G0", limit_s + REPLY_GRACE_S, X=target[0], Y=target[1], Z=target[2],
                                       F=self._feed(start, target, speed_mm_min))], target)
        try:
            self.wait_motion(self._last_path, time.monotonic() + limit_s, stops, limit_s)
        except MotionStopped:
            raise ProbeError("the probe was stopped: the arm stays where it stopped") from None

    def reached_point(self) -> np.ndarray:
        """The tool point (mm) by the driver's model of the angles the encoders read now."""
        return self.model.tool_point(*self.read_angles())

    def set_attached(self, attached: bool) -> PendingCommand:
        self.wait_ready()
        command = self.link.send("M17" if attached else "M2019")
        self._resync_before_move = not attached  # M17 re-reads the encoders; after M2019 nothing does
        self._track(command, attached=attached)
        return command

    def _resync(self) -> None:
        """Before the first move after a detach, a quick stop or power coming back: M17, the one
        command that re-reads the encoders without other effects (3.2.0 plans a G0 from the position
        it believes in, which a hand move, a stop's thrown-away moves or a boot without 12 V made
        wrong); its one-second delay also outlasts the stop's half second of thrown-away moves."""
        with self._lock:
            needed, self._resync_before_move = self._resync_before_move, False
        if needed:
            try:
                # 4.x: a stop mid-stream (or another program's stream) may have left its reply slots
                # out of step, and then no M17 would ever be answered (reply_slots.py).
                self.link.bring_reply_slots_in_step()
                self.link.request("M17", 5.0)
            except CommandError:
                self._resync_before_move = True  # still needed next time
                raise
            self._firmware_angles = None  # M17 took the encoders' reading as the position
            self._stepping.clear()
            if self._resync_before_move:  # a stop came meanwhile: this move is called off
                raise CommandError("G0", Outcome.FAILED, "a stop came while the position was read again")

    def set_pump(self, on: bool) -> PendingCommand:
        self.wait_ready()
        command = self.link.send("M2231", V=int(on))
        self._track(command, pump=on)
        return command

    def set_gripper(self, closed: bool) -> PendingCommand:
        self.wait_ready()
        command = self.link.send("M2232", V=int(closed))
        self._track(command, gripper=closed)
        return command

    def set_wrist(self, angle_deg: float) -> PendingCommand:
        if not 0.0 <= angle_deg <= 180.0:
            raise ValueError(f"wrist angle {angle_deg} deg is outside 0..180")
        self.wait_ready()
        return self.link.send("G2202", N=3, V=angle_deg, F=DEFAULT_SPEED_MM_MIN)

    def stop(self) -> PendingCommand:
        """Quick stop. The firmware drops what was queued behind it, and throws new moves away for
        half a second while believing they ran: the next move re-reads the encoders first. Every
        waited motion (a move, a probe, a trajectory) ends at once with ``MotionStopped``."""
        with self._stop_lock:
            self._resync_before_move = True
            self._stops += 1
            stop_byte = self.link.dialect.realtime_stop
            if stop_byte is not None:
                # 4.x: the reset byte stops at once and re-reads the encoders; a query answered at
                # once says the board took it (the moves in flight are answered as it turns idle).
                self.link.send_realtime(stop_byte, undoes=("motion",))
                return self.link.send("P2203")
            return self.link.send("M2000", urgent=True)

    def home(self, wait: bool = True) -> PendingCommand:
        return self.move_to(*HOME_XYZ_MM, wait=wait)

    def _track(self, command: PendingCommand, **changes: object) -> None:
        """Update the state once the firmware acknowledges (from the reply thread; never blocks)."""
        def apply() -> None:
            try:
                command.wait()
            except CommandError:
                return
            self._update(**changes)

        if command.done():
            if command.outcome is Outcome.ACKNOWLEDGED:
                self._update(**changes)
        else:
            threading.Thread(target=apply, daemon=True).start()
