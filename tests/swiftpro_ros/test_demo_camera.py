"""A shortened `make demo-camera`: the intrinsics from rendered board pictures, views collected
through swiftpro_camera and swiftpro collect, calibrated through the service, and picks at pixels
of the table landing where the pixels show (scored by the simulator's tracker)."""
import re
import subprocess
import sys

import pytest


@pytest.mark.timeout(900)  # real time: two to three minutes of views, contacts and picks
def test_shortened_camera_demo_calibrates_places_the_camera_and_picks_at_pixels(tmp_path):
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "swiftpro_ros.demo_camera", "--views", "80", "--contacts", "12",
                             "--picks", "2", "--time-scale", "10", "--goal-mm", "3.0", "--output", str(out)],
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    for step in range(1, 10):
        assert f"=== {step}." in result.stdout
    assert "recorded 92 poses" in result.stdout and "the camera (model frame): at x" in result.stdout
    # 80 views are half the demo's: whether an encoder term is kept can go either way on so few (the
    # fresh run saw 1.6 mm without it, 0.2-0.9 mm with), so the whole path is checked here, the
    # millimetre by the full demo and benchmarks/bench_camera_calibration.py.
    across = float(re.search(r"picks at pixels: RMS ([0-9.]+) mm across", result.stdout).group(1))
    assert across < 3.0
    rows = (out / "data" / "poses.csv").read_text().splitlines()
    assert "marker_x_mm" in rows[0] and sum(",table," in r or ",block," in r for r in rows[1:]) == 12
    assert (out / "camera_info.yaml").exists() and "camera:" in (out / "calibration.yaml").read_text()
