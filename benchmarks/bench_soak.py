"""Soak: random reachable moves through `swiftpro_bringup` over a line that garbles, drops and unplugs.

The simulated arm (both firmware generations) runs with 115200-baud line timing at time scale 10;
every move is a `move_to` service call; the tool's true point decides whether it reached the target (within 0.3 mm).
Goals (issue 17): at 2 %/2 % garbled/dropped lines every move reaches its target, none is lost,
the driver never dies, and it takes under 20 % longer than on a clean line; at 5 %/5 % at least
99 % reach and the rest fail with a reason; with a disconnect every 50 commands the moves caught
by it fail at once with the reason and the next ones work.

Then the same at 2 %/2 % and 5 %/5 % on both generations of the maker's firmware itself (the
emulated board, real time; where simavr and the images are present): 30 moves each.
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from helpers.soak import random_targets, run_soak  # noqa: E402
from swiftpro_ros.sim import board  # noqa: E402
from swiftpro_ros.sim.port import Faults  # noqa: E402

MOVES = 100
EMULATED_MOVES = 30


def main() -> None:
    targets = random_targets(MOVES, seed=1)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for version in ("3.2.0", "4.10.0"):
            clean = run_soak(tmp, f"{version}, clean line", targets, Faults(), firmware_version=version)
            print(clean.line(), flush=True)
            for label, faults in (("2 % garbled, 2 % dropped", Faults(0.02, 0.02, seed=5)),
                                  ("5 % garbled, 5 % dropped", Faults(0.05, 0.05, seed=5)),
                                  ("a disconnect every 50 commands",
                                   Faults(disconnect_every=50, reconnect_after_s=0.5))):
                result = run_soak(tmp, f"{version}, {label}", targets, faults, firmware_version=version)
                print(result.line(clean.seconds), flush=True)
                for reason in sorted(set(result.failed))[:3]:
                    print(f"    failed: {reason}")
        if board.missing():
            print(f"the firmware itself: not run ({board.missing()})")
            return
        for version in ("3.2.0", "4.10.0"):
            emulated_clean = run_soak(tmp, f"{version} itself, clean line", targets[:EMULATED_MOVES], Faults(),
                                      firmware_version=version, emulated=True)
            print(emulated_clean.line(), flush=True)
            for label, faults in (("2 %/2 %", Faults(0.02, 0.02, seed=5)), ("5 %/5 %", Faults(0.05, 0.05, seed=5))):
                result = run_soak(tmp, f"{version} itself, {label}", targets[:EMULATED_MOVES], faults,
                                  firmware_version=version, emulated=True)
                print(result.line(emulated_clean.seconds), flush=True)
                for reason in sorted(set(result.failed))[:3]:
                    print(f"    failed: {reason}")


if __name__ == "__main__":
    main()
