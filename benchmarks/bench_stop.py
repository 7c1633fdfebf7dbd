"""How fast a quick stop ends the motion, on both firmwares: moves at the slowest to the fastest
speed, a probe's descent and a followed trajectory, on the simulated arm in real time with every
byte taking its line time. Measured from the driver's stop() (what the stop service calls) to the
simulated joints standing still, and to the waiting caller's answer; then through ROS, with the
driver in `swiftpro_bringup`: from the `swiftpro_driver/stop` service call over DDS to the joints
standing, from Ctrl-C on a running `swiftpro move` to the joints standing, and from `swiftpro
stop`'s start (a new process: Python, rclpy and discovery included) to the joints standing and to
its exit. Printed, not asserted."""
from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from swiftpro_ros.command import circle_path
from swiftpro_ros.driver import trajectory
from swiftpro_ros.driver.core import MIN_SPEED_MM_MIN, STOP_WITHIN_S, SwiftproDriver
from swiftpro_ros.driver.following import Follower
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.processes import ChildProcesses
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort

RUNS = 3
START = (200.0, -100.0, 120.0)


def timed_stop(arm: SimulatedArm, driver: SwiftproDriver, start_motion,
               answered: threading.Event) -> tuple[float, float]:
    """(s to the joints standing, s to the caller's answer) for a stop 0.5-1 s into the motion."""
    start_motion()
    deadline = time.monotonic() + 10.0
    while not arm.is_moving() and time.monotonic() < deadline:
        time.sleep(0.002)
    time.sleep(0.5 + 0.5 * np.random.default_rng().random())
    t0 = time.monotonic()
    driver.stop()
    while arm.is_moving() and time.monotonic() - t0 < 10.0:
        time.sleep(0.001)
    stood = time.monotonic() - t0
    answered.wait(10.0)
    return stood, answered_at[0] - t0


answered_at = [0.0]


def in_thread(work) -> tuple[callable, threading.Event]:
    done = threading.Event()

    def run() -> None:
        try:
            work()
        except Exception:  # noqa: BLE001 - the stop's own answer is expected
            pass
        answered_at[0] = time.monotonic()
        done.set()
    return (lambda: threading.Thread(target=run, daemon=True).start()), done


def main() -> None:
    print(f"quick stop: from stop() to the joints standing / to the waiting caller's answer, worst of {RUNS} "
          f"(promise {STOP_WITHIN_S:g} s)")
    for version in ("3.2.0", "4.10.0"):
        folder = Path(tempfile.mkdtemp())
        arm = SimulatedArm(time_scale=1.0)
        port = SimulatedPort(arm, folder / "tty", line_timing=True, firmware=version)
        port.start()
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=50.0)
        follower = Follower(driver)
        link.open(wait_s=3.0)
        driver.wait_ready(15.0)
        try:
            cases = [(f"move at {s:g} mm/min", lambda s=s: driver.move_to(
                200.0, START[1] + min(s / 60.0 * 10.0, 200.0), 120.0, speed_mm_min=s, wait=True))
                for s in (MIN_SPEED_MM_MIN, 600.0, 6000.0, 20000.0)]
            cases.append(("probe descent at 200 mm/min", lambda: driver.probe(215.0, 40.0, 60.0, 40.0, 200.0)))

            def circle() -> None:
                times, points = circle_path((200.0, -40.0, 120.0), 60.0, 50.0, 2.0)
                job = follower.follow(trajectory.cartesian_path(driver.model, points, times, points[0]))
                job.wait(30.0)
            cases.append(("circle at 50 mm/s", circle))
            for name, work in cases:
                results = []
                for _ in range(RUNS):
                    first = (260.0, -40.0, 120.0) if name.startswith("circle") else \
                        (215.0, 40.0, 60.0) if name.startswith("probe") else START
                    driver.move_to(*first, wait=True, speed_mm_min=20000.0)
                    start_motion, done = in_thread(work)
                    results.append(timed_stop(arm, driver, start_motion, done))
                stood, answer = np.max(results, axis=0)
                print(f"  {version} {name}: stands after {stood * 1000:.0f} ms, answered after {answer * 1000:.0f} ms")
        finally:
            link.close()
            port.stop()


def stood_after(arm: SimulatedArm, t0: float) -> float:
    while arm.is_moving() and time.monotonic() - t0 < 10.0:
        time.sleep(0.001)
    return time.monotonic() - t0


def through_ros() -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    from swiftpro_msgs.srv import MoveTo

    print(f"quick stop through ROS (swiftpro_bringup), a move at 6000 mm/min stopped 0.5-1 s in, worst of {RUNS}")
    binaries = Path(sys.executable).parent
    for version in ("3.2.0", "4.10.0"):
        folder = Path(tempfile.mkdtemp())
        arm = SimulatedArm(time_scale=1.0)
        context = rclpy.Context()
        rclpy.init(context=context)
        node = rclpy.create_node("bench_stop", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        move = node.create_client(MoveTo, "swiftpro_driver/move_to")
        stop = node.create_client(Trigger, "swiftpro_driver/stop")

        def spin_until(future, timeout_s: float) -> None:
            end = time.monotonic() + timeout_s
            while not future.done() and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)

        try:
            with SimulatedPort(arm, folder / "tty", line_timing=True, firmware=version) as port, \
                    ChildProcesses() as children:
                children.start([str(binaries / "swiftpro_bringup"), "--ros-args", "-p", f"port:={port.link_path}"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                end = time.monotonic() + 30.0
                while not (move.service_is_ready() and stop.service_is_ready()) and time.monotonic() < end:
                    executor.spin_once(timeout_sec=0.05)
                spin_until(move.call_async(MoveTo.Request(x=START[0], y=START[1], z=START[2])), 30.0)
                service, command, command_exit, interrupted = [], [], [], []
                for run in range(3 * RUNS):
                    if run % 3 == 2:  # Ctrl-C on a `swiftpro move` under way
                        moving = subprocess.Popen([str(binaries / "swiftpro"), "move", "200",
                                                   str(START[1] + 200.0), "120", "--speed", "6000"],
                                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                    else:
                        moving = move.call_async(MoveTo.Request(x=200.0, y=START[1] + 200.0, z=120.0,
                                                                speed_mm_per_min=6000.0))
                    end = time.monotonic() + 10.0
                    while not arm.is_moving() and time.monotonic() < end:
                        executor.spin_once(timeout_sec=0.002)
                    pause_end = time.monotonic() + 0.5 + 0.5 * np.random.default_rng(run).random()
                    while time.monotonic() < pause_end:
                        executor.spin_once(timeout_sec=0.01)
                    t0 = time.monotonic()
                    if run % 3 == 0:
                        stop.call_async(Trigger.Request())
                        while arm.is_moving() and time.monotonic() - t0 < 10.0:
                            executor.spin_once(timeout_sec=0.001)
                        service.append(time.monotonic() - t0)
                    elif run % 3 == 1:
                        process = subprocess.Popen([str(binaries / "swiftpro"), "stop"], stdout=subprocess.DEVNULL,
                                                   stderr=subprocess.DEVNULL)
                        command.append(stood_after(arm, t0))
                        process.wait(30.0)
                        command_exit.append(time.monotonic() - t0)
                    else:
                        moving.send_signal(signal.SIGINT)
                        interrupted.append(stood_after(arm, t0))
                    if isinstance(moving, subprocess.Popen):
                        moving.wait(15.0)
                    else:
                        spin_until(moving, 15.0)  # answered: stopped
                    spin_until(move.call_async(MoveTo.Request(x=START[0], y=START[1], z=START[2])), 30.0)
                print(f"  {version}: stop service call to standing {1000 * max(service):.0f} ms; "
                      f"Ctrl-C on `swiftpro move` to standing {1000 * max(interrupted):.0f} ms; "
                      f"`swiftpro stop` from its start to standing {1000 * max(command):.0f} ms, "
                      f"to its exit {1000 * max(command_exit):.0f} ms")
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=context)


if __name__ == "__main__":
    main()
    through_ros()
