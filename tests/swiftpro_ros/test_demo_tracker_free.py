"""A shortened `make demo-tracker-free`: contacts probed unattended, holes seated by the simulator's
hand, calibrated through the service, and the error at the test targets drops."""
import re
import subprocess
import sys

import numpy as np
import pytest

from swiftpro_ros.demo_tracker_free import aligned_errors


def test_shortened_tracker_free_demo_calibrates_and_the_error_drops(tmp_path):
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "swiftpro_ros.demo_tracker_free", "--contacts", "40", "--holes",
                             "30", "--targets", "4", "--time-scale", "10", "--output", str(out)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    for step in range(1, 8):
        assert f"=== {step}." in result.stdout
    assert "recorded 70 poses" in result.stdout and "the driver now uses it" in result.stdout
    before, after = (float(v) for v in re.search(r"RMS ([0-9.]+) mm -> ([0-9.]+) mm", result.stdout).groups())
    assert after < before / 2
    rows = (out / "data" / "poses.csv").read_text().splitlines()[1:]
    assert sum(",block," in r or ",table," in r for r in rows) == 70 and any("on_block" in r for r in rows)


def test_the_score_is_blind_to_a_rigid_motion_of_the_frame_and_sees_everything_else():
    rng = np.random.default_rng(0)
    targets = rng.uniform(-100, 100, (8, 3))
    turn = np.array([[np.cos(0.1), -np.sin(0.1), 0], [np.sin(0.1), np.cos(0.1), 0], [0, 0, 1]])
    assert aligned_errors(targets, targets @ turn.T + [5, -3, 2]) == pytest.approx(np.zeros(8), abs=1e-9)
    assert aligned_errors(targets, targets * 1.01).max() > 0.3  # a scale error is an error
