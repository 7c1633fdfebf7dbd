"""A shortened `make demo`: the whole session on the simulated arm, without a hand touching it."""
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from swiftpro_ros import demo
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim import board
from swiftpro_ros.sim.unmodelled import drawn


def report_rms(report: str) -> tuple[float, float]:
    """The RMS errors before and after calibration from the report's table."""
    before = re.search(r"\| before calibration \(firmware model\) \| ([0-9.]+) \|", report)
    after = re.search(r"\| after calibration \(driver uses the calibrated model\) \| ([0-9.]+) \|", report)
    assert before and after, report
    return float(before.group(1)), float(after.group(1))


@pytest.mark.parametrize("firmware", ["3.2.0", "4.10.0"])
def test_shortened_demo_calibrates_and_the_error_drops(tmp_path, firmware):
    out = tmp_path / "demo-output"
    result = subprocess.run([sys.executable, "-m", "swiftpro_ros.demo", "--poses", "40", "--targets", "3",
                             "--time-scale", "8", "--output", str(out), "--firmware", firmware],
                            capture_output=True, text=True, timeout=400)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    for step in range(1, 8):
        assert f"=== {step}." in result.stdout
    assert "the driver now uses it" in result.stdout
    for name in ("report.md", "calibration.yaml", "true_geometry.yaml", "error_before_after.png",
                 "plots/residuals.png", "plots/parameters.png", "recording/poses.csv",
                 "recording/recording/recording.mcap"):
        assert (out / name).is_file(), name
    # Every demo output the README names is one the demo writes (a user copies those commands).
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    named = set(re.findall(r"demo-output/([\w./-]*\w)", readme))
    assert named and {name for name in named if not (out / name).exists()} == set()
    report = (out / "report.md").read_text()
    # report.md links every file the demo wrote (a folder's link covers what is in it)
    linked = set(re.findall(r"\]\(([^)]+)\)", report))
    written = [str(f.relative_to(out)) for f in out.rglob("*") if f.is_file() and f.name != "report.md"]
    unlisted = [f for f in written if not any(f == link or f.startswith(link.rstrip("/") + "/") for link in linked)]
    assert unlisted == [], unlisted
    rms_before, rms_after = report_rms(report)
    assert rms_after < rms_before / 3
    assert "The tool error at the test targets dropped" in report and "did NOT drop" not in report
    truth = Geometry.load(out / "true_geometry.yaml")
    document = yaml.safe_load((out / "calibration.yaml").read_text())["calibration"]
    assert document["poses"] >= 20
    # The calibrated model (geometry and corrections) against where the simulated arm's tool truly
    # was at the recorded angles (its truth has errors no rigid geometry holds, drawn from seed 7):
    # the parameters absorb those, so it is the model's prediction that must be right, not each value.
    angles = np.loadtxt(out / "recording" / "poses.csv", delimiter=",", skiprows=1)[:, :3]
    errors = drawn(7)
    true = errors.tool_points(truth, errors.joint_from_reading(angles))
    calibrated = ArmModel.from_file(Mode.NORMAL, out / "calibration.yaml")
    predicted = np.array([calibrated.tool_point(*a) for a in angles])
    nominal = np.array([ArmModel(Mode.NORMAL).tool_point(*a) for a in angles])
    rms = lambda points: float(np.sqrt(np.mean(np.sum((points - true) ** 2, axis=1))))  # noqa: E731
    assert rms(predicted) < 0.3 and rms(predicted) < rms(nominal) / 5
    assert not (out / "ttySwiftPro").exists()  # every process it started has stopped


@pytest.mark.parametrize("version", ["3.2.0", "4.10.0"])
@pytest.mark.timeout(900)  # real time: four to five minutes of moves, recording and calibration
def test_a_short_demo_through_the_firmware_itself_calibrates_and_the_error_drops(tmp_path, version):
    # The same session with the maker's image on the emulated board moving the simulated arm (real
    # time): recording, calibration and the calibrated driver through the firmware itself.
    missing = board.missing((version,))
    if missing:
        pytest.skip(missing)
    out = tmp_path / "demo-output"
    result = subprocess.run([sys.executable, "-m", "swiftpro_ros.demo", "--emulate", "--firmware", version,
                             "--poses", "40", "--targets", "3", "--output", str(out)],
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert f"moved by the maker's firmware {version} itself on an emulated board" in result.stdout
    rms_before, rms_after = report_rms((out / "report.md").read_text())
    assert rms_after < rms_before / 3
    assert not (out / "ttySwiftPro").exists()


def test_report_says_the_error_dropped_only_when_it_did(tmp_path):
    before = np.array([0.5, 0.6, 0.4])
    for after, dropped in ((before / 2, False), (before / 10, True)):
        text = demo.write_report(tmp_path, 7, before, after, "calibration report", 26).read_text()
        assert ("The tool error at the test targets dropped" in text) is dropped, text
        assert ("did NOT drop 3x" in text) is not dropped, text
        assert demo.error_dropped(before, after) is dropped  # the exit code's criterion
