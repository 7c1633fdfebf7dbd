"""Run the maker's uArm-Python-SDK example scripts, unchanged, against the firmware itself.

Each script of ``examples/api/single`` in an SDK checkout (github.com/uArm-Developer/uArm-Python-SDK,
BSD; by default the unchanged copy in ``third_party/uArm-Python-SDK``) runs in its own process
against the maker's firmware image on the emulated board (``sim/emulated.py``) moving the
simulated body. The scripts find the arm by its USB id (``filters={'hwid': 'USB VID:PID=2341:0042'}``);
the emulated board's pty has none, so pyserial's port list is made to name the pty with that id.
The SDK's last release also needs ``asyncio.coroutine``, which Python 3.11 removed (the SDK does
not import without it): ``types.coroutine``, what that decorator did for its generator
coroutines, stands in. Nothing else around the scripts is changed.

    .venv/bin/python tools/sdk_examples.py [SDK_DIR] [--firmware 3.2.0 4.10.0] [--scripts test_get ...]

A script passes when it exits 0 within its time with no traceback; its last lines are printed.
Exit code 0 when every script passed on every image, 1 otherwise, 2 for bad arguments.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from swiftpro_ros.sim import board
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.emulated import EmulatedPort

VENDORED_SDK = Path(__file__).resolve().parent.parent / "third_party" / "uArm-Python-SDK"

# The scripts that end by themselves (test_connect loops for ever; test_3d_mode needs a heater and
# test_grove a Grove module, which the arm here does not have), with the time each may take: two
# of them sleep a minute while the arm reports.
SCRIPTS = {"test_get": 60.0, "test_set": 60.0, "test_cmd": 60.0, "test_coor": 60.0, "test_attach_detach": 90.0,
           "test_move": 150.0, "test_report_callback": 150.0}
RUNNER = textwrap.dedent("""
    import asyncio, runpy, sys, types
    from serial.tools import list_ports, list_ports_common

    if not hasattr(asyncio, "coroutine"):
        asyncio.coroutine = types.coroutine  # removed in Python 3.11; the SDK decorates with it

    device, script = sys.argv[1], sys.argv[2]

    def comports(include_links=False):
        port = list_ports_common.ListPortInfo(device, skip_link_detection=True)
        port.vid, port.pid = 0x2341, 0x0042
        port.hwid = "USB VID:PID=2341:0042 (the emulated board's pty)"
        return [port]

    list_ports.comports = comports
    sys.argv = [script]
    runpy.run_path(script, run_name="__main__")
""")


def run_script(script: Path, device: str, timeout_s: float) -> tuple[bool, str]:
    """(passed, what it printed last) for one example script against ``device``."""
    try:
        result = subprocess.run([sys.executable, "-c", RUNNER, device, str(script)], capture_output=True, text=True,
                                timeout=timeout_s, cwd=script.parent)
    except subprocess.TimeoutExpired as expired:
        out = (expired.stdout or b"").decode(errors="replace") if isinstance(expired.stdout, bytes) else expired.stdout
        return False, f"still running after {timeout_s:g} s; last output: {(out or '').strip()[-400:]}"
    text = (result.stdout + result.stderr).strip()
    passed = result.returncode == 0 and "Traceback" not in text
    return passed, "\n".join(text.splitlines()[-4:]) if passed else text[-1500:]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sdk_examples", description=__doc__.splitlines()[0])
    parser.add_argument("sdk", type=Path, nargs="?", default=VENDORED_SDK,
                        help="a checkout of uArm-Python-SDK (default: %(default)s)")
    parser.add_argument("--firmware", nargs="+", default=["3.2.0", "4.10.0"], metavar="VERSION")
    parser.add_argument("--scripts", nargs="+", default=list(SCRIPTS), choices=list(SCRIPTS), metavar="NAME")
    args = parser.parse_args(argv)
    examples = args.sdk / "examples" / "api" / "single"
    if not (examples.is_dir() and (args.sdk / "uarm" / "wrapper").is_dir()):
        print(f"sdk_examples: {args.sdk} is no uArm-Python-SDK checkout (no examples/api/single, uarm/wrapper)",
              file=sys.stderr)
        return 2
    missing = board.missing(tuple(args.firmware))
    if missing:
        print(f"sdk_examples: {missing}", file=sys.stderr)
        return 2
    failures = 0
    for version in args.firmware:
        for name in args.scripts:
            with tempfile.TemporaryDirectory() as folder, \
                    EmulatedPort(SimulatedArm(), Path(folder) / "tty", firmware=version) as port:
                port.say = lambda line: None
                started = time.monotonic()
                passed, said = run_script(examples / f"{name}.py", port.device_path, SCRIPTS[name])
                failures += not passed
                print(f"{version} {name}: {'passed' if passed else 'FAILED'} in {time.monotonic() - started:.0f} s "
                      f"({port.resets} board resets)")
                print(textwrap.indent(said, "    "), flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
