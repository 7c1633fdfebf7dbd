"""A shortened `make demo`: the whole session on the simulated arm, without a hand touching it."""
import subprocess
import sys

import yaml

from swiftpro_ros.kinematics.geometry import Geometry


def test_shortened_demo_calibrates_and_the_error_drops(tmp_path):
    out = tmp_path / "demo-output"
    result = subprocess.run([sys.executable, "-m", "swiftpro_ros.demo", "--poses", "26", "--targets", "3",
                             "--time-scale", "8", "--output", str(out)],
                            capture_output=True, text=True, timeout=400)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    for step in range(1, 8):
        assert f"=== {step}." in result.stdout
    assert "the driver now uses it" in result.stdout
    for name in ("report.md", "calibration.yaml", "true_geometry.yaml", "error_before_after.png",
                 "plots/residuals.png", "plots/parameters.png", "recording/poses.csv",
                 "recording/recording/recording.mcap"):
        assert (out / name).is_file(), name
    report = (out / "report.md").read_text()
    assert "The tool error at the test targets dropped" in report
    calibrated = Geometry.load(out / "calibration.yaml")
    truth = Geometry.load(out / "true_geometry.yaml")
    document = yaml.safe_load((out / "calibration.yaml").read_text())["calibration"]
    assert document["poses"] >= 20
    # A parameter outside every null direction: within 4 of its standard deviations of the truth.
    std = document["identified"]["lower_arm_mm"]["std"]
    assert abs(calibrated["lower_arm_mm"] - truth["lower_arm_mm"]) < 4 * std
    assert not (out / "ttySwiftPro").exists()  # every process it started has stopped
