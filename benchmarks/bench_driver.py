"""Driver speed against the simulator (and the firmware itself): topic-to-serial latency and
sustained command throughput.

1. Latency: a node publishes angle4th_topic; `swiftpro_bringup` (its own process) turns each message
   into a G2202 line; the simulator notes when the line arrived on the pty. p50/p99 of the delay.
2. Throughput, with the 115200-baud line timing emulated: N commands through the driver's link
   (ids, acks, max_in_flight), as a ratio to the time the line needs for those bytes (full duplex:
   the busier direction); then the same stream sent the maker's way (no ids, no acks) for comparison,
   for immediate commands (wrist) and for moves (G0), with the commands each way lost. The wrist
   stream also through the maker's firmware itself on the emulated board (real time; its UART at
   115200 baud in the board's own time), where simavr and the images are present.
Goals (issue 5): p99 < 2 ms, >= 90 % of the line rate, no command lost.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import serial

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from swiftpro_ros.protocol.dialects import dialect_for  # noqa: E402
from swiftpro_ros.protocol.pending import Outcome  # noqa: E402
from swiftpro_ros.protocol.transport import SerialLink  # noqa: E402
from swiftpro_ros.sim import board  # noqa: E402
from swiftpro_ros.sim.arm import SimulatedArm  # noqa: E402
from swiftpro_ros.sim.emulated import EmulatedPort  # noqa: E402
from swiftpro_ros.sim.port import (
    BYTE_TIME_S,  # noqa: E402
    SimulatedPort,  # noqa: E402
)


def latency(tmp: Path, samples: int = 300, extra_args: tuple[str, ...] = (), label: str = "") -> None:
    import rclpy

    from swiftpro_msgs.msg import Angle4th

    with SimulatedPort(SimulatedArm(), tmp / "tty-latency") as port:
        port.line_log = []
        bringup = subprocess.Popen([sys.executable, "-m", "swiftpro_ros.nodes.bringup", "--ros-args",
                                    "-p", f"port:={port.link_path}", *extra_args], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
        rclpy.init()
        node = rclpy.create_node("latency_publisher")
        publisher = node.create_publisher(Angle4th, "angle4th_topic", 10)
        try:
            deadline = time.monotonic() + 30
            while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            # The port's open reset the board: let it boot and the driver restore its settings.
            port.wait_started(15.0)
            while port.firmware.state.report_interval_s == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.5)
            sent = {}
            for i in range(samples):
                angle = 10.0 + (i % 160) + i * 1e-3
                sent[f"V{angle:.4f}".rstrip("0").rstrip(".")] = time.monotonic()
                publisher.publish(Angle4th(angle4th=angle))
                time.sleep(0.01)
            time.sleep(0.5)
        finally:
            node.destroy_node()
            rclpy.shutdown()
            bringup.terminate()
            bringup.wait(timeout=10)
    delays = []
    for arrived, line in port.line_log:
        if "G2202 N3" in line:
            key = next(t for t in line.split() if t.startswith("V"))
            if key in sent:
                delays.append((arrived - sent[key]) * 1000.0)
    delays = np.array(delays)
    print(f"topic-to-serial latency{label} over {len(delays)}/{samples} messages: "
          f"p50 {np.percentile(delays, 50):.3f} ms, p99 {np.percentile(delays, 99):.3f} ms, max {delays.max():.3f} ms")


def stream(code_params: list[tuple[str, dict]], tmp: Path, name: str, in_flight: int,
           firmware: str = "3.2.0", time_scale: float = 1000.0, emulated: bool = False) -> None:
    link_path = tmp / f"tty-{name}-{firmware}-{in_flight}-{'emulated' if emulated else 'sim'}"
    if emulated:  # the firmware itself, in real time
        serving = EmulatedPort(SimulatedArm(), link_path, firmware=firmware)
    else:  # 1000: moves finish at once, the line is the bottleneck
        serving = SimulatedPort(SimulatedArm(time_scale=time_scale), link_path, line_timing=True, firmware=firmware)
    with serving as port:
        if emulated:
            port.say = lambda line: None
        link = SerialLink(str(port.link_path), max_in_flight=in_flight)
        link.open(wait_s=3.0)
        link.set_dialect(dialect_for(link.wait_for_firmware(10.0)))  # the open reset the board
        link_before = replace(link.stats)
        start = time.monotonic()
        commands = [link.send(code, 10.0, **params) for code, params in code_params]
        for command in commands:
            command.wait(60)
        elapsed = time.monotonic() - start
        tx_bytes = sum(len(c.line) + 1 for c in commands)
        rx_bytes = sum(len(c.reply.line()) + 2 for c in commands)
        link.close()
    allowed = max(tx_bytes, rx_bytes) * BYTE_TIME_S
    lost = sum(c.outcome is not Outcome.ACKNOWLEDGED for c in commands)
    failed = link.stats.failed - link_before.failed
    print(f"firmware {firmware}{' itself' if emulated else ''}, driver link, {name:6s}, max_in_flight={in_flight}: "
          f"{len(commands)} commands in "
          f"{elapsed:.3f} s, {tx_bytes} B out / {rx_bytes} B back; line needs {allowed:.3f} s -> "
          f"{100 * allowed / elapsed:.1f} % of the line rate; lost {lost}, failed {failed}, "
          f"bytes dropped {port.stats.bytes_dropped}")


def makers_way(lines: list[str], tmp: Path, name: str, time_scale: float) -> None:
    arm = SimulatedArm(time_scale=time_scale)
    with SimulatedPort(arm, tmp / f"tty-maker-{name}", line_timing=True) as port:
        client = serial.Serial(str(port.link_path), 115200, timeout=0.05)
        port.wait_started(15.0)  # the maker's node writes at once and loses it all to the boot: wait
        data = "".join(line + "\r\n" for line in lines).encode()
        start = time.monotonic()
        client.write(data)
        client.flush()
        deadline, last_count, quiet_since = start + 120, -1, time.monotonic()
        while time.monotonic() < deadline:  # until the arm is still and no line has arrived for 1 s
            time.sleep(0.05)
            if port.stats.lines_received != last_count or arm.is_moving():
                last_count, quiet_since = port.stats.lines_received, time.monotonic()
            elif time.monotonic() - quiet_since > 1.0:
                break
        elapsed = time.monotonic() - start
        client.close()
    executed = port.stats.lines_received
    print(f"maker's way, {name:6s}: {len(lines)} commands written in one go, {executed} reached the firmware, "
          f"{len(lines) - executed} lost ({port.stats.bytes_dropped} bytes dropped), {elapsed:.3f} s")


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        latency(tmp, label=" (state at 20 Hz, reports at 20 Hz)")
        latency(tmp, extra_args=("-p", "rate:=1.0", "-p", "report_rate:=1.0"), label=" (state and reports at 1 Hz)")
        wrist = [("G2202", {"N": 3, "V": 10 + i % 160, "F": 6000}) for i in range(400)]
        for firmware in ("3.2.0", "4.10.0"):
            for in_flight in (1, 2, 3, 4):
                stream(wrist, tmp, "wrist", in_flight, firmware)
            # Real-time moves with long lines: what the receive buffer's size really allows.
            real_moves = [("G0", {"X": 200.125 + 30 * (i % 2), "Y": -10.5 + i % 5, "Z": 100.25, "F": 2000.5})
                          for i in range(30)]
            for in_flight in (1, 2, 3, 4):
                stream(real_moves, tmp, "moves", in_flight, firmware, time_scale=5.0)
        if not board.missing():
            for firmware in ("3.2.0", "4.10.0"):
                for in_flight in (1, 4):
                    stream(wrist, tmp, "wrist", in_flight, firmware, emulated=True)
        makers_way([f"G2202 N3 V{10 + i % 160} F6000" for i in range(400)], tmp, "wrist", 1000.0)
        makers_way([f"G0 X{200 + 30 * (i % 2)} Y{i % 5} Z100 F10000" for i in range(100)], tmp, "moves", 1.0)


if __name__ == "__main__":
    main()
