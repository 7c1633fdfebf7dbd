"""3.2.0's G0 timing on the maker's firmware itself (the emulated board) beside the simulator and
the speed law both use (``kinematics/firmware.py`` ``g0_joint_speed``), then the driver's moves
through the emulated board: durations, landing error, lost lines. Printed, not asserted; the
emulated board needs simavr and the images (``sim/board.py`` says what is missing)."""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers.firmware_wire import KINDS, served  # noqa: E402
from swiftpro_ros.driver.core import SwiftproDriver  # noqa: E402
from swiftpro_ros.driver.model import ArmModel  # noqa: E402
from swiftpro_ros.kinematics import firmware  # noqa: E402
from swiftpro_ros.kinematics.firmware import Mode  # noqa: E402
from swiftpro_ros.protocol.transport import SerialLink  # noqa: E402
from swiftpro_ros.sim import board  # noqa: E402
from swiftpro_ros.sim.arm import SimulatedArm  # noqa: E402
from swiftpro_ros.sim.emulated import EmulatedPort  # noqa: E402
from swiftpro_ros.sim.port import SimulatedPort  # noqa: E402

MOVES = [((200, 0, 100), (200, 100, 100), 1000), ((200, 0, 100), (200, 100, 100), 3000),
         ((200, 0, 100), (200, 100, 100), 10000), ((200, 0, 100), (250, 0, 150), 2000),
         ((200, 0, 100), (250, 0, 150), 6000), ((150, -100, 60), (250, 100, 150), 3000),
         ((150, -100, 60), (250, 100, 150), 20000), ((200, 0, 100), (205, 0, 100), 3000)]
TARGETS = [(200, 60, 90), (220, -60, 120), (180, 0, 60), (250, 80, 100), (200, -100, 140), (230, 20, 80)]


def g0_durations(kind: str) -> list[float]:
    """Seconds from each G0's sending to G2203's answer (the motion's end)."""
    out = []
    with served(kind, "3.2.0", Path(tempfile.mkdtemp()), SimulatedArm()) as (_, _, wire):
        n = 0
        for a, b, feed in MOVES:
            for point, timed in ((a, False), (b, True)):
                start = time.monotonic()
                wire.ask(n := n + 1, f"G0 X{point[0]} Y{point[1]} Z{point[2]} F{feed}")
                wire.ask(n := n + 1, "G2203")
                if timed:
                    out.append(time.monotonic() - start)
    return out


def law_duration(a, b, feed: float) -> float:
    joints = np.linalg.norm(np.ravel(firmware.ik(*b)) - np.ravel(firmware.ik(*a)))
    speed = firmware.g0_joint_speed(joints, float(np.linalg.norm(np.subtract(b, a))), feed)
    return joints / speed + speed / firmware.ACCELERATION_DEG_S2[Mode.NORMAL]


def driven(kind: str, speed_mm_min: float, report_hz: float = 20.0) -> str:
    arm = SimulatedArm()
    folder = Path(tempfile.mkdtemp())
    port = (EmulatedPort(arm, folder / "tty", firmware="3.2.0") if kind == "emulated"
            else SimulatedPort(arm, folder / "tty", line_timing=True, firmware="3.2.0"))
    with port:
        port.say = lambda line: None
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=report_hz)
        try:
            link.open(wait_s=5.0)
            driver.wait_ready(60.0)
            durations, errors, failed = [], [], 0
            for target in TARGETS:
                start = time.monotonic()
                try:
                    driver.move_to(*target, speed_mm_min=speed_mm_min, wait=True)
                except Exception:  # noqa: BLE001 - counted and printed, a benchmark goes on
                    failed += 1
                durations.append(time.monotonic() - start)
                errors.append(float(np.abs(np.asarray(arm.true_tool_point()) - target).max()))
            s = link.stats
            return (f"{kind:9s} {speed_mm_min:6.0f} mm/min: moves {np.round(durations, 2).tolist()} s, "
                    f"worst landing {max(errors):.2f} mm, failed {failed}; lines sent {s.sent}, "
                    f"resent {s.resent} (the boot's first P2203 among them), timeouts {s.timeouts}, probes {s.probes}")
        finally:
            link.close()


def main() -> None:
    missing = board.missing()
    if missing:
        print(f"skipped: {missing}")
        return
    print("3.2.0 G0 from start to G2203's answer, s:")
    measured = {kind: g0_durations(kind) for kind in KINDS}
    for (a, b, feed), sim, emu in zip(MOVES, measured["simulator"], measured["emulated"]):
        length = np.linalg.norm(np.subtract(b, a))
        print(f"  {length:5.1f} mm at F{feed:<6d} firmware {emu:5.2f}  simulator {sim:5.2f} "
              f"({(sim / emu - 1) * 100:+4.0f} %)  law {law_duration(a, b, feed):5.2f}"
              f"  F/60 {np.linalg.norm(np.ravel(firmware.ik(*b)) - np.ravel(firmware.ik(*a))) / (feed / 60):5.2f}")
    print("the driver's moves (3.2.0, @3 reports at 20 Hz):")
    for speed in (1000.0, 3000.0, 15000.0):
        for kind in KINDS:
            print(" ", driven(kind, speed))


if __name__ == "__main__":
    main()
