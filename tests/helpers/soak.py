"""A soak run: random reachable moves through a real `swiftpro_bringup` over a faulty line.

The simulated arm (nominal geometry, so the firmware's target is where the tool truly goes) runs
in this process with 115200-baud line timing and the given faults; the driver runs in its own
process; every move is a `swiftpro_driver/move_to` service call over DDS. After each answer the
tool's true point (what a tracker would measure) is compared with the target. Shared by
`benchmarks/bench_soak.py` and the shortened soak in `make test`.
"""
from __future__ import annotations

import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.processes import ChildProcesses, python_module
from swiftpro_ros.protocol.dialects import dialect_for
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.emulated import EmulatedPort
from swiftpro_ros.sim.port import Faults, SimulatedPort

REACHED_MM = 0.3


@dataclass
class SoakResult:
    label: str
    sent: int = 0
    reached: int = 0
    failed: list[str] = field(default_factory=list)  # the driver's reasons
    lost: int = 0  # no answer at all
    missed: list[float] = field(default_factory=list)  # answered success, but the tool is elsewhere (mm)
    restarts: int = 0
    seconds: float = 0.0
    garbled: int = 0
    dropped: int = 0
    disconnects: int = 0

    def line(self, clean_seconds: float | None = None) -> str:
        slower = f", {100 * (self.seconds / clean_seconds - 1):+.0f} % time against a clean line" \
            if clean_seconds else ""
        return (f"{self.label}: {self.sent} moves sent, {self.reached} reached (within {REACHED_MM} mm), "
                f"{len(self.failed)} failed with a reason, {self.lost} lost with no answer, {len(self.missed)} "
                f"answered but elsewhere, {self.restarts} driver restarts; {self.seconds:.1f} s{slower} "
                f"[{self.garbled} lines garbled, {self.dropped} dropped, {self.disconnects} disconnects]")


def random_targets(count: int, seed: int) -> list[tuple[float, float, float]]:
    """Reachable targets spread over the front of the workspace (mm)."""
    rng = np.random.default_rng(seed)
    targets: list[tuple[float, float, float]] = []
    while len(targets) < count:
        radius, angle, z = rng.uniform(160, 280), np.radians(rng.uniform(-60, 60)), rng.uniform(20, 150)
        x, y = radius * np.cos(angle), radius * np.sin(angle)
        if int(firmware.reach(x, y, z)) == firmware.Reach.OK:
            targets.append((round(float(x), 2), round(float(y), 2), round(float(z), 2)))
    return targets


def run_soak(tmp: Path, label: str, targets: list[tuple[float, float, float]], faults: Faults,
             time_scale: float = 10.0, call_timeout_s: float = 30.0, firmware_version: str = "3.2.0",
             emulated: bool = False) -> SoakResult:
    """``emulated``: the maker's firmware itself on the emulated board (in real time) moves the arm
    instead of the simulator. A move has reached its target when the tool is where the firmware's
    own IK of it puts the nominal body's tool (3.x: the target itself; 4.x's constants differ)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from swiftpro_msgs.srv import MoveTo

    result = SoakResult(label)
    arm = SimulatedArm(time_scale=1.0 if emulated else time_scale)
    kinematics = dialect_for(firmware_version).kinematics
    link_path = tmp / f"tty-soak-{abs(hash(label)) % 10**6}"
    argv = python_module("swiftpro_ros.nodes.bringup", "--ros-args", "-p", f"port:={link_path}",
                         "-p", "reconnect_period:=0.2", "-p", "move_timeout:=20.0")
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("soak_client", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = node.create_client(MoveTo, "swiftpro_driver/move_to")
    try:
        port_serving = EmulatedPort(arm, link_path, firmware=firmware_version, faults=faults) if emulated else \
            SimulatedPort(arm, link_path, line_timing=True, faults=faults, firmware=firmware_version)
        with port_serving as port, ChildProcesses() as children:
            driver = children.start(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            _wait_for_service(executor, client, 30.0)
            start = time.monotonic()
            for target in targets:
                if driver.poll() is not None:  # it died: count it, start it again
                    result.restarts += 1
                    driver = children.start(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                    _wait_for_service(executor, client, 30.0)
                result.sent += 1
                future = client.call_async(MoveTo.Request(x=target[0], y=target[1], z=target[2]))
                deadline = time.monotonic() + call_timeout_s
                while not future.done() and time.monotonic() < deadline:
                    executor.spin_once(timeout_sec=0.02)
                if not future.done():
                    client.remove_pending_request(future)
                    result.lost += 1
                    continue
                response = future.result()
                if not response.success:
                    result.failed.append(response.message)
                    time.sleep(0.5)  # as a user would: give a lost link a moment to come back
                    continue
                aimed = vector_loop.tool_point(arm.geometry, *np.ravel(kinematics.ik(*target)))[0]
                error = float(np.linalg.norm(arm.true_tool_point() - aimed))
                if error <= REACHED_MM:
                    result.reached += 1
                else:
                    result.missed.append(error)
            result.seconds = time.monotonic() - start
            if driver.poll() is not None:
                result.restarts += 1
            result.garbled, result.dropped = port.stats.lines_garbled, port.stats.lines_not_sent
            result.disconnects = port.stats.disconnects
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    return result


def _wait_for_service(executor, client, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not client.service_is_ready():
        if time.monotonic() > deadline:
            raise AssertionError(f"the driver's move_to service did not appear within {timeout_s} s")
        executor.spin_once(timeout_sec=0.05)
    # Fast DDS may not yet match the reply reader right after discovery (see helpers.ros).
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
