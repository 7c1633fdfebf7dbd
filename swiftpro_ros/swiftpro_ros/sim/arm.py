"""The simulated Swift Pro's body: motors, encoders, power, buttons and the true mechanism.

What a firmware believes and what the body does are kept apart: the firmware (``firmware_v3.py``,
``firmware_v4.py``) plans moves in its own nominal kinematics and reads the encoders; the body puts
the tool where the *true* geometry (``sim/truth.py``) puts it, which is what the simulated laser
tracker sees. Time is simulated time: ``time_scale`` > 1 runs motion faster than real time (for
demos); 1 is real time.
"""
from __future__ import annotations

import enum
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.firmware import ENCODER_STEP_DEG, Reach, ToolOffset
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim.planner import Block, Profile, entry_speeds
from swiftpro_ros.sim.unmodelled import NONE, UnmodelledErrors

if TYPE_CHECKING:
    from swiftpro_ros.sim.scene import Scene

STEP_DEG = 1.0 / 320.0
HOME_ANGLES = (90.0, 90.0, 40.0)  # where the arm stands after power-up (B, L, R), degrees
# The pump's current sense (A9) while its motor runs, mV: running free, or with the cup sealed on
# something (taken as the cup pressed: the tip switch closed). Both firmwares tell bands apart in
# ADC counts: below 10 not working, up to 70 grabbing, above that working. A real pump's figures
# are not known here; these sit well inside their bands.
PUMP_SENSE_FREE_MV, PUMP_SENSE_SEALED_MV = 2500.0, 196.0


def wrist_pot_mv(angle_deg: float) -> int:
    """The wrist servo's potentiometer on A3 (3.2.0 maps 98..460 counts to 0..180 degrees)."""
    counts = 98.0 + angle_deg * (460.0 - 98.0) / 180.0
    return int(round(counts * 5000.0 / 1023.0))


def adc_counts(millivolts: float) -> int:
    """What the ATmega2560's 10-bit ADC reads of a voltage against its 5 V AVcc (Vin * 1024 / Vref)."""
    return int(min(1023, max(0, int(millivolts * 1024 // 5000))))


class Button(enum.IntEnum):
    """The two buttons on the base (as the 3.2.0 firmware numbers them in ``@4``)."""

    MENU = 0
    PLAY = 1


@dataclass(frozen=True)
class Motion:
    """One planned move, in simulated time, in firmware angles."""

    start: float
    duration: float
    start_angles: np.ndarray
    end_angles: np.ndarray
    start_xyz: np.ndarray | None = None  # set for straight Cartesian moves
    end_xyz: np.ndarray | None = None
    tool: ToolOffset | None = None
    block: Block | None = None  # a planner block, joined to its neighbours by the look-ahead
    profile: Profile | None = None  # its speed profile, when it has a block

    @property
    def end(self) -> float:
        return self.start + self.duration

    def fraction_at(self, t: float) -> float:
        if self.duration <= 0 or t >= self.end:
            return 1.0
        if self.profile is not None and self.profile.length > 0:
            return self.profile.distance_at(t - self.start) / self.profile.length
        return _trapezoid_fraction(max(t - self.start, 0.0) / self.duration)

    def angles_at(self, t: float) -> np.ndarray:
        if self.duration <= 0 or t >= self.end:
            return self.end_angles
        u = self.fraction_at(t)
        if self.start_xyz is None:
            return self.start_angles + u * (self.end_angles - self.start_angles)
        point = self.start_xyz + u * (self.end_xyz - self.start_xyz)
        assert self.tool is not None  # a straight move is planned with its tool
        return np.array(firmware.ik(point[0], point[1], point[2], self.tool), dtype=float)

    def rest_from(self, t: float) -> tuple[Motion, float]:
        """What is left of a blended motion from ``t`` on (as a motion starting there) and its speed then."""
        assert self.profile is not None and self.block is not None
        into = min(max(t - self.start, 0.0), self.duration)
        u = self.fraction_at(t)
        left = max(self.profile.length - self.profile.distance_at(into), 0.0)
        start_xyz = None if self.start_xyz is None else self.start_xyz + u * (self.end_xyz - self.start_xyz)
        rest = replace(self, start=t, start_angles=self.angles_at(t), start_xyz=start_xyz,
                       block=replace(self.block, length=left))
        return rest, self.profile.speed_at(into)


def _trapezoid_fraction(s: float) -> float:
    """Path fraction at time fraction s of a symmetric accelerate-cruise-decelerate profile (1/4 ramps)."""
    ramp = 0.25
    peak = 1.0 / (1.0 - ramp)
    if s < ramp:
        return 0.5 * peak * s * s / ramp
    if s > 1.0 - ramp:
        r = 1.0 - s
        return 1.0 - 0.5 * peak * r * r / ramp
    return 0.5 * peak * ramp + peak * (s - ramp)


def move_duration(distance: float, speed: float, acceleration: float) -> float:
    """Seconds for a point-to-point move with a trapezoidal speed profile."""
    if distance <= 0:
        return 0.0
    if distance >= speed * speed / acceleration:
        return distance / speed + speed / acceleration
    return 2.0 * math.sqrt(distance / acceleration)


class SimulatedArm:
    """A Swift Pro's body whose true mechanism is ``geometry``; thread-safe (``lock``)."""

    def __init__(self, geometry: Geometry | None = None, time_scale: float = 1.0,
                 encoder_phase_deg: tuple[float, float, float] = (0.031, 0.017, 0.052),
                 clock: Callable[[], float] = time.monotonic, errors: UnmodelledErrors = NONE,
                 scene: Scene | None = None, seed: int = 0) -> None:
        if time_scale <= 0:
            raise ValueError("time_scale must be positive")
        self.geometry = geometry or Geometry.nominal()
        self.errors = errors  # what the rigid model does not hold (sim/unmodelled.py)
        self._last_direction = np.ones(3)  # sign of each joint's last move (backlash)
        self.time_scale = time_scale
        self._clock = clock
        self._epoch = clock()
        self.lock = threading.RLock()
        self._encoder_phase = np.asarray(encoder_phase_deg, dtype=float)
        self._rest = np.array(HOME_ANGLES, dtype=float)  # firmware angles when nothing moves
        self._physical_offset = np.zeros(3)  # physical minus firmware angles (after hand moves)
        self._queue: list[Motion] = []
        self._last_end: float | None = None  # the end of the last motion, until it counts as a stop
        self._stop_count = 0  # times the planner ran dry (the firmware's @9 moments)
        self.motors_on = [True, True, True, True]  # B, L, R, wrist servo
        self.power = True  # the 12 V supply
        self._tip_pressed = False  # the suction cup's limit switch pressed by hand (tests: arm.tip_switch = True)
        # The table and what stands on it (sim/scene.py): the switch closes where the tool meets them.
        self.scene = scene
        self._rng = np.random.default_rng(seed)
        self._trigger_depth = self._next_trigger_depth()
        self._switch_closed = False
        self.wrist_pot_deg = 90.0  # where the wrist servo's potentiometer says it is
        self._button_events: list[tuple[Button, bool]] = []  # (button, long press), oldest first

    # ---- time ----
    def now(self) -> float:
        """Simulated seconds since the arm was made."""
        return (self._clock() - self._epoch) * self.time_scale

    def real_delay(self, sim_time: float) -> float:
        """Real seconds from now until a simulated time."""
        return max(0.0, (sim_time - self.now()) / self.time_scale)

    # ---- motion, as the firmware commands it ----
    def _firmware_angles(self, t: float) -> np.ndarray:
        for motion in self._queue:
            if motion.start <= t < motion.end:
                return motion.angles_at(t)
        finished = [m for m in self._queue if m.end <= t]
        return finished[-1].end_angles if finished else self._rest

    def settle(self) -> None:
        """Forget the motions that have ended."""
        t = self.now()
        done = [m for m in self._queue if m.end <= t]
        if done:
            self._rest = done[-1].end_angles
            self._queue = [m for m in self._queue if m.end > t]

    def commanded_angles(self) -> np.ndarray:
        """Firmware angles now (mid-move: where the motion has got to)."""
        with self.lock:
            return self._firmware_angles(self.now()).copy()

    def planned_angles(self) -> np.ndarray:
        """Firmware angles once every planned motion has ended."""
        with self.lock:
            return (self._queue[-1].end_angles if self._queue else self._firmware_angles(self.now())).copy()

    def motion_end(self) -> float:
        """Simulated time when the last planned motion ends (now, when nothing moves)."""
        with self.lock:
            return max([self.now()] + [m.end for m in self._queue])

    def plan(self, end_angles: np.ndarray, duration: float, start_xyz: np.ndarray | None = None,
             end_xyz: np.ndarray | None = None, tool: ToolOffset | None = None,
             block: Block | None = None) -> Motion:
        """Queue a motion after the planned ones; a straight one gives its end points and tool.
        With a planner ``block`` it is joined to the blocks queued before it (``sim/planner.py``)
        and ``duration`` is what its profile takes. It enables the motors, but nothing re-reads the
        encoders: after a hand move the motion starts from the old position and keeps the hand's
        displacement."""
        with self.lock:
            self.settle()
            t = self.now()
            self._count_stop(t)
            start = max([t] + [m.end for m in self._queue])
            motion = Motion(start, duration, self.planned_angles(), np.asarray(end_angles, dtype=float),
                            start_xyz, end_xyz, tool, block)
            moved = np.sign(motion.end_angles - motion.start_angles)
            self._last_direction = np.where(moved != 0, moved, self._last_direction)
            self.motors_on[:3] = [True, True, True]
            if block is None:
                self._queue.append(motion)
            else:
                motion = self._join(motion, t)
            self._last_end = self._queue[-1].end
            return motion

    def _join(self, motion: Motion, t: float) -> Motion:
        """Append a blended motion and plan the speeds of the blended tail of the queue again."""
        k = len(self._queue)
        while k > 0 and self._queue[k - 1].block is not None:
            k -= 1
        tail = self._queue[k:]
        first_entry = 0.0
        if tail and tail[0].start < t:  # running now: what is left of it, at the speed it has
            rest, first_entry = tail[0].rest_from(t)
            tail[0] = rest
        elif tail:
            assert tail[0].profile is not None  # blended motions enter the queue planned (below)
            first_entry = tail[0].profile.entry
        chain = tail + [motion]
        blocks = [m.block for m in chain if m.block is not None]
        assert len(blocks) == len(chain)  # the blended tail and a blended motion: every one has a block
        entries = entry_speeds(blocks, first_entry)
        start, entry = chain[0].start, first_entry
        planned: list[Motion] = []
        for m, b, exit in zip(chain, blocks, entries[1:]):
            profile = Profile.plan(b.length, entry, b.nominal, exit, b.accel)
            entry = profile.exit
            if planned:
                m = replace(m, start_angles=planned[-1].end_angles)
            planned.append(replace(m, start=start, duration=profile.duration, profile=profile))
            start += profile.duration
        self._queue[k:] = planned
        return planned[-1]

    def queued_motions(self) -> list[Motion]:
        """The motions planned and not yet ended, oldest first."""
        with self.lock:
            t = self.now()
            return [m for m in self._queue if m.end > t]

    def halt(self) -> None:
        """Stop where the motion has got to and forget what was planned."""
        with self.lock:
            self._rest = self._firmware_angles(self.now())
            self._queue.clear()
            if self._last_end is not None:
                self._stop_count += 1
                self._last_end = None

    def _count_stop(self, t: float) -> None:
        if self._last_end is not None and self._last_end <= t:
            self._stop_count += 1
            self._last_end = None

    def stops(self) -> int:
        """How many times the motion has come to an end so far (a new move queued at once after
        one ended still counts it)."""
        with self.lock:
            self._count_stop(self.now())
            return self._stop_count

    def follow_motors(self, motor_deg: np.ndarray, enabled: tuple[bool, bool, bool]) -> None:
        """The motors stand at ``motor_deg`` (B, L, R), driven by someone else's steps (an emulated
        board's firmware), not this arm's own planner; a hand's displacement since stays on top."""
        with self.lock:
            motor_deg = np.asarray(motor_deg, dtype=float)
            moved = np.sign(motor_deg - self._firmware_angles(self.now()))
            self._last_direction = np.where(moved != 0, moved, self._last_direction)
            self._queue.clear()
            self._rest = motor_deg
            self.motors_on[:3] = list(enabled)

    def is_moving(self) -> bool:
        with self.lock:
            t = self.now()
            return any(m.end > t for m in self._queue)

    def take_encoders_as_position(self, reference_bias_deg: np.ndarray | None = None) -> None:
        """What the firmware's ``update_current_pos`` does: its angles become the encoders', read
        through the firmware's stored reference (``reference_bias_deg``: its reading less the body's
        encoders, zero until the reference is stored anew)."""
        with self.lock:
            # The planned motions keep running from the real angles: shift them all by the offset
            # (with unmodelled errors: to the encoders' reading, which backlash and their own error
            # make differ from the motors' angles).
            shift = self._physical_offset
            if self.errors.any:
                joint = self.joint_angles()
                shift = joint + self.errors.encoder_error_deg(joint) - self._firmware_angles(self.now())
            if reference_bias_deg is not None:
                shift = shift + np.asarray(reference_bias_deg, dtype=float)
            self._rest = self._rest + shift
            self._queue = [replace(m, start_angles=m.start_angles + shift, end_angles=m.end_angles + shift)
                           for m in self._queue]
            self._physical_offset = self._physical_offset - shift

    def forget_position(self, believed: np.ndarray) -> None:
        """The firmware believes it stands at ``believed`` whatever the motors' real angles (a boot
        without 12 V never reads the encoders)."""
        with self.lock:
            physical = self._firmware_angles(self.now()) + self._physical_offset
            self._queue.clear()
            self._rest = np.asarray(believed, dtype=float)
            self._physical_offset = physical - self._rest

    # ---- the body ----
    def physical_angles(self) -> np.ndarray:
        """The motors' true angles (B, L, R), degrees (stepper resolution)."""
        with self.lock:
            angles = self._firmware_angles(self.now()) + self._physical_offset
        return np.round(angles / STEP_DEG) * STEP_DEG

    def joint_angles(self) -> np.ndarray:
        """The joints' true angles: the motors' less what the drives' backlash takes."""
        if not self.errors.any:
            return self.physical_angles()
        with self.lock:
            return self.physical_angles() + self.errors.backlash_lag_deg(self._last_direction)

    def encoder_angles(self) -> np.ndarray:
        """What the firmware reads: 12-bit encoder counts (with a sub-count phase) of the joints, and
        the encoders' own error, in degrees."""
        joint = self.joint_angles()
        reading = joint + self.errors.encoder_error_deg(joint) if self.errors.any else joint
        counts = np.round((reading - self._encoder_phase) / ENCODER_STEP_DEG)
        return counts * ENCODER_STEP_DEG + self._encoder_phase

    def _next_trigger_depth(self) -> float:
        """How far the cup gives before its switch closes, this time (the switch's scatter)."""
        if self.scene is None:
            return 0.0
        return self.scene.spring_travel_mm + float(self._rng.normal(0.0, self.scene.trigger_noise_mm))

    @property
    def tip_switch(self) -> bool:
        """The suction cup's limit switch: pressed by hand, or the tool pushed onto the scene's surface
        by more than the cup's spring travel (it opens again once the spring is back by the switch's
        hysteresis)."""
        if self.scene is None or self._tip_pressed:
            return self._tip_pressed
        with self.lock:
            try:
                height = self.scene.height_above_surface(self.true_tool_point())
            except LoopClosureError:
                return self._switch_closed
            if not self._switch_closed and height <= -self._trigger_depth:
                self._switch_closed = True
            elif self._switch_closed and height > -self._trigger_depth + self.scene.switch_hysteresis_mm:
                self._switch_closed = False
                self._trigger_depth = self._next_trigger_depth()
            return self._switch_closed

    @tip_switch.setter
    def tip_switch(self, pressed: bool) -> None:
        self._tip_pressed = pressed

    def pump_sense_mv(self, running: bool) -> float:
        """The pump's current sense as the board's A9 reads it: nothing while the motor is off."""
        if not running:
            return 0.0
        return PUMP_SENSE_SEALED_MV if self.tip_switch else PUMP_SENSE_FREE_MV

    def true_tool_point(self) -> np.ndarray:
        """Where the tool really is (mm, robot frame), by the true geometry and the unmodelled errors."""
        joints = self.joint_angles()
        if self.errors.any:
            return self.errors.tool_points(self.geometry, joints)[0]
        return vector_loop.tool_point(self.geometry, *joints)[0]

    def move_by_hand(self, base_deg: float, left_deg: float, right_deg: float) -> None:
        """Put the detached arm in a pose by hand (the motors must be off)."""
        with self.lock:
            if any(self.motors_on[:3]):
                raise RuntimeError("the motors are attached: detach them (M2019) before moving the arm by hand")
            codes = firmware.joint_reach(base_deg, left_deg, right_deg)
            if int(codes) != Reach.OK:
                raise ValueError(f"the arm cannot be put there by hand: {firmware.describe(int(codes))}")
            self._physical_offset = np.array([base_deg, left_deg, right_deg]) - self._firmware_angles(self.now())

    def seat_by_hand(self, joints_deg: np.ndarray) -> None:
        """Put the detached arm's joints (not its motors: the drives' backlash is taken up by the hand)
        where a tip seated by hand holds them."""
        with self.lock:
            lag = self.errors.backlash_lag_deg(self._last_direction) if self.errors.any else np.zeros(3)
            self.move_by_hand(*(np.asarray(joints_deg, dtype=float) - lag))

    def press(self, button: Button, long: bool = False) -> None:
        """Press a button on the base (a click, or held for a long press); the firmware reacts."""
        with self.lock:
            self._button_events.append((Button(button), long))

    def take_button_events(self) -> list[tuple[Button, bool]]:
        with self.lock:
            events, self._button_events = self._button_events, []
        return events
