"""Makes docs/images/view.png: the simulated arm (imperfect, with its tracker) following a circle,
seen in `swiftpro_view` by Debian's headless Chromium. Run from the repository: .venv/bin/python docs/view_screenshot.py"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PORT = 8097


def main() -> int:
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    with tempfile.TemporaryDirectory() as tmp:
        link = Path(tmp) / "ttySwiftPro"
        started = [subprocess.Popen([BIN / "swiftpro_sim", "--perturb", "7", "--tracker", "--link", str(link)])]
        try:
            while not link.exists():
                time.sleep(0.1)
            started.append(subprocess.Popen([BIN / "swiftpro_bringup", "--ros-args", "-p", f"port:={link}"]))
            started.append(subprocess.Popen([BIN / "swiftpro_view", "--ros-args", "-p", f"port:={PORT}"]))
            swiftpro = [str(BIN / "swiftpro")]
            subprocess.run([*swiftpro, "move", "150", "-120", "60", "--timeout", "60"], check=True)
            subprocess.run([*swiftpro, "move", "260", "0", "100", "--timeout", "60"], check=True)
            subprocess.run([*swiftpro, "circle", "200", "0", "100", "--radius", "60", "--speed", "50"], check=True)
            subprocess.run([*swiftpro, "move", "230", "60", "130"], check=True)
            out = REPO / "docs" / "images" / "view.png"
            subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                            "--use-angle=swiftshader", "--disable-background-networking", "--disable-component-update",
                            "--disable-sync", "--no-first-run", f"--user-data-dir={tmp}/chromium", "--window-size=1000,700",
                            "--virtual-time-budget=12000", f"--screenshot={out}", f"http://127.0.0.1:{PORT}/"],
                           check=True, capture_output=True)
            print(f"wrote {out}")
        finally:
            for process in reversed(started):
                process.terminate()
                process.wait(10)
    return 0


if __name__ == "__main__":
    sys.exit(main())
