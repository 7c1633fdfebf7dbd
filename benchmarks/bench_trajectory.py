"""Timed trajectories on the simulated arm (real time, 115200-baud line timing), both firmwares.

1. A circle of 60 mm radius at 50 mm/s (0.3 s ramps in and out) as a Cartesian path.
2. A joint-space plan: a JointTrajectory of 12 points with velocities (a cubic time parametrisation
   between three poses, 3 s a leg, as a planner gives one; the tool peaks near 90 mm/s).
Each followed by the driver (``driver/following.py``) and the maker's way (the MoveIt node's: every
50 ms a ``G0 ... F10000`` of the point due then, no timing, no replies waited for). The tool is
sampled at 200 Hz from the simulator's own motion (the firmware-model tool point of the motors'
angles, no encoder quantisation): RMS and largest distance to the commanded path, and the lateness
along it (time behind the commanded time, mean and largest in magnitude, where the path moves faster
than 5 mm/s; the ramps left out).
Goals (issue 16): path deviation <= 0.5 mm RMS, lateness within 20 ms, at 50 mm/s.
Then the same on the maker's firmware itself (the emulated board, where simavr and the images are).
"""
from __future__ import annotations

import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from swiftpro_ros.driver.core import SwiftproDriver
from swiftpro_ros.driver.following import Follower, Outcome
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.driver.trajectory import DRIVEN_JOINTS, TimedPath, cartesian_path, joint_path
from swiftpro_ros.kinematics import firmware, firmware_v4, vector_loop
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.joints import JOINT_NAMES, joint_positions
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim import board
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.emulated import EmulatedPort
from swiftpro_ros.sim.port import SimulatedPort

CENTRE = np.array([200.0, 0.0, 100.0])
RADIUS, SPEED, RAMP = 60.0, 50.0, 0.3
MAKER_PERIOD_S = 0.05
LEG_S = 3.0  # each leg of the joint-space plan: the tool peaks near 90 mm/s


def circle() -> tuple[np.ndarray, np.ndarray]:
    length = 2 * np.pi * RADIUS
    total = length / SPEED + RAMP
    t = np.linspace(0.0, total, 600)
    s = np.clip(np.where(t < RAMP, SPEED * t ** 2 / (2 * RAMP),
                         np.where(t > total - RAMP, length - SPEED * (total - t) ** 2 / (2 * RAMP),
                                  SPEED * (t - RAMP / 2))), 0.0, length)
    a = s / RADIUS
    return np.stack([CENTRE[0] + RADIUS * np.cos(a), CENTRE[1] + RADIUS * np.sin(a), np.full_like(a, CENTRE[2])], 1), t


def joint_plan(kin) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """URDF values and velocities of a cubic-timed plan through three poses (start, middle, end)."""
    poses = np.array([np.ravel(kin.ik(*p)) for p in ([260.0, 0.0, 100.0], [220.0, 100.0, 80.0], [180.0, -60.0, 130.0])])
    times = np.linspace(0.0, 2 * LEG_S, 12)
    knots = np.array([0.0, LEG_S, 2 * LEG_S])
    u = np.interp(times, knots, [0.0, 1.0, 2.0])
    k = np.minimum(u.astype(int), 1)
    s = u - k
    smooth = 3 * s ** 2 - 2 * s ** 3  # at rest at every pose
    angles = poses[k] + smooth[:, None] * (poses[k + 1] - poses[k])
    rates = (6 * s - 6 * s ** 2)[:, None] * (poses[k + 1] - poses[k]) / LEG_S
    g = ArmModel().geometry
    values = joint_positions(g, vector_loop.solve(g, *angles.T), *angles.T)
    columns = [JOINT_NAMES.index(n) for n in DRIVEN_JOINTS]
    q = values[:, columns]
    qd = np.radians(rates) * np.array([1.0, 1.0, -1.0])
    return q, qd, times, angles[0]


class Sampler:
    """The tool point of the simulator's motion at 200 Hz, with the time of each sample: the wall
    clock's, and the emulated board's own (its clock where it runs: it may fall behind the wall's)."""

    def __init__(self, port: SimulatedPort | EmulatedPort, kin) -> None:
        # The firmware's own frame: 4.x reads the body's angles through its stored reference.
        self.arm, self.kin, self.rows = port.arm, kin, []
        board = getattr(port, "board", None)
        self.board_clock = (lambda: board.seconds) if board is not None else time.monotonic
        self.bias = getattr(getattr(port.firmware, "eeprom", None), "bias_deg", np.zeros(3))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> Sampler:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(2.0)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.rows.append((time.monotonic(), np.ravel(self.kin.fk(*(self.arm.commanded_angles() + self.bias))),
                              self.board_clock()))
            time.sleep(0.005)


def score(path: TimedPath, rows, start: float) -> dict[str, float]:
    """Distance to the commanded path and lateness along it, of the tool samples between the ramps."""
    t = np.array([r[0] - start for r in rows])
    p = np.array([r[1] for r in rows])
    inside = (t > RAMP) & (t < path.duration - RAMP)
    deviation = np.array([path.deviation(q) for q in p[inside]])
    # Lateness only where the path moves (> 5 mm/s): at a standstill no time along it is nearer.
    speed = np.linalg.norm(np.gradient(path.points, path.times, axis=0), axis=1)
    moving = inside & (np.interp(t, path.times, speed) > 5.0)
    # A window wide enough that no lateness measured here is cut off at its edge.
    lateness = np.array([path.lateness(s, q, window_s=2.0) for s, q in zip(t[moving], p[moving])])
    return {"rms": float(np.sqrt(np.mean(deviation ** 2))), "max": float(deviation.max()),
            "late": float(lateness.mean()), "late_max": float(np.abs(lateness).max())}


def maker_way(driver: SwiftproDriver, path: TimedPath) -> float:
    """Every 50 ms the point due then, G0 at F10000, replies not waited for (the maker's MoveIt node
    writes them without ids; here 4.x's go so, 3.x's with ids, which it needs not to lose them);
    the start time."""
    start = time.monotonic()
    for t in np.arange(0.0, path.duration + 1e-9, MAKER_PERIOD_S):
        while time.monotonic() < start + t:
            time.sleep(0.001)
        x, y, z = path.sent[np.searchsorted(path.times, t)]
        if driver.link.dialect.reads_ahead:
            driver.link.send_untracked("G0", X=x, Y=y, Z=z, F=10000)
        else:  # 3.x would lose lines without flow control: the same timing, with ids, not waited for
            driver.link.send("G0", 30.0, X=x, Y=y, Z=z, F=10000)
    return start


def run(version: str, tmp: Path, emulated: bool = False) -> None:
    """``emulated``: the maker's firmware itself on the emulated board moves the body (its motors'
    angles are the motion sampled), instead of the simulator."""
    arm = SimulatedArm(time_scale=1.0)
    kin = firmware_v4 if version.startswith("4") else firmware
    served = EmulatedPort(arm, tmp / f"tty-itself-{version}", firmware=version) if emulated else \
        SimulatedPort(arm, tmp / f"tty-{version}", line_timing=True, firmware=version)
    label = f"{version} itself" if emulated else version
    with served as port:
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=50.0)
        link.open(wait_s=3.0)
        driver.wait_ready(15.0)
        follower = Follower(driver)
        points, times = circle()
        q, qd, joint_times, first = joint_plan(kin)
        for name in ("circle 60 mm at 50 mm/s", "joint-space plan (12 points)"):
            for way in ("driver", "maker's G0 stream"):
                # The path as commanded, finely (2 ms: chords within 1 um of a 60 mm circle), to score by.
                if name.startswith("circle"):
                    driver.move_to(*points[0], wait=True)
                    path = cartesian_path(driver.model, points, times, points[0])
                    reference = cartesian_path(driver.model, points, times, points[0], period=0.002)
                else:
                    driver.move_to(*np.ravel(kin.fk(*first)), wait=True)
                    time.sleep(0.3)
                    path = joint_path(driver.model, list(DRIVEN_JOINTS), q, qd, joint_times, first)
                    reference = joint_path(driver.model, list(DRIVEN_JOINTS), q, qd, joint_times, first, period=0.002)
                with Sampler(port, kin) as sampler:
                    if way == "driver":
                        job = follower.follow(path)
                        outcome = job.wait(path.duration + 30.0)
                        start = job.start
                        if outcome is not Outcome.SUCCEEDED:
                            print(f"  ({label} {name}: {outcome.value}: {job.message})")
                    else:
                        start = maker_way(driver, path)
                        outcome = "sent"
                    deadline = time.monotonic() + path.duration + 30.0
                    while arm.is_moving() and time.monotonic() < deadline:
                        time.sleep(0.05)
                    time.sleep(0.1)
                s = score(reference, sampler.rows, start)
                # How far the emulated board's own clock strayed from the wall's meanwhile: the part
                # of the lateness that may be the emulator's, not the firmware's.
                lag = np.array([r[0] - r[2] for r in sampler.rows])
                stray = float(lag.max() - lag.min())
                peak = float(np.max(np.linalg.norm(np.gradient(reference.points, reference.times, axis=0), axis=1)))
                print(f"  {label:14s} {name:30s} {way:18s}: deviation RMS {s['rms']:.3f} mm (max {s['max']:.3f}), "
                      f"lateness mean {1000 * s['late']:+.0f} ms (largest {1000 * s['late_max']:.0f} ms) "
                      f"[{getattr(outcome, 'value', outcome)}; peak {peak:.0f} mm/s]"
                      + (f"; the board's clock strayed {1000 * stray:.0f} ms from the wall's" if emulated else ""))
                driver.stop().wait(5.0)
                time.sleep(0.6)
        link.close()


def main() -> int:
    print("trajectories on the simulated arm (real time, line timing); the tool from the simulator's motion")
    with tempfile.TemporaryDirectory() as tmp:
        for version in ("3.2.0", "4.10.0"):
            run(version, Path(tmp))
        if board.missing():
            print(f"the firmware itself: not run ({board.missing()})")
        else:
            for version in ("3.2.0", "4.10.0"):
                run(version, Path(tmp), emulated=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
