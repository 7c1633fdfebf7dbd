"""How fast the emulated board runs the maker's firmware against real time: unpaced (a time scale
far above what this machine can keep), its own seconds per wall-clock second, at rest and while it
moves with position reports at 20 Hz, the client on the pty at 115200-baud line timing. Paced at
time scale 1 (what tests and the demos use) the board must run at least 1×. Printed, not asserted;
needs simavr and the images (``sim/board.py`` says what is missing)."""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import serial

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers.firmware_wire import START_TEXT  # noqa: E402
from swiftpro_ros.sim import board  # noqa: E402
from swiftpro_ros.sim.arm import SimulatedArm  # noqa: E402
from swiftpro_ros.sim.emulated import EmulatedPort  # noqa: E402

UNPACED = 100.0  # a time scale no machine here keeps: the board runs as fast as it can
WINDOW_S = 6.0
# per image: what makes it report (20 Hz) and then move back and forth
REPORTS = {"3.2.0": "#1 M2120 V0.05", "4.10.0": "#1 M2120 V0.05"}
MOVES = ("G0 X200 Y100 Z100 F3000", "G0 X200 Y-100 Z100 F3000")


def speed(port: EmulatedPort, client: serial.Serial, moving: bool) -> float:
    """The board's own seconds per wall-clock second over WINDOW_S."""
    assert port.board is not None
    wall0, board0 = time.monotonic(), port.board.seconds
    k = 0
    while time.monotonic() - wall0 < WINDOW_S:
        if moving and k % 40 == 0:
            client.write(f"#{100 + k} {MOVES[(k // 40) % 2]}\n".encode())
        client.read(4096)
        k += 1
        time.sleep(0.01)
    return (port.board.seconds - board0) / (time.monotonic() - wall0)


def main() -> int:
    missing = board.missing()
    if missing:
        print(f"bench_emulator: {missing}", file=sys.stderr)
        return 2
    print("| firmware | at rest, no reports | moving, @3 at 20 Hz |")
    print("|---|---|---|")
    for version in ("3.2.0", "4.10.0"):
        with tempfile.TemporaryDirectory() as folder, \
                EmulatedPort(SimulatedArm(), Path(folder) / "tty", firmware=version, time_scale=UNPACED) as port:
            port.say = lambda line: None
            client = serial.Serial(port.device_path, 115200, timeout=0.05)
            said, deadline = b"", time.monotonic() + 60.0
            # until the start-up text's last line: the command loop runs
            while START_TEXT[version][1].encode() not in said and time.monotonic() < deadline:
                said += client.read(4096)
            time.sleep(1.0)
            client.read(65536)
            rest = speed(port, client, moving=False)
            client.write(f"{REPORTS[version]}\n".encode())
            moving = speed(port, client, moving=True)
            client.close()
            print(f"| {version} | {rest:.2f}× real time | {moving:.2f}× real time |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
