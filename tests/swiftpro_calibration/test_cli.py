"""`swiftpro_calibrate` as a user runs it."""
import subprocess
import sys

import numpy as np
import pytest
import yaml

from helpers.calibration import scaled_calibrability
from swiftpro_calibration.data import PoseData
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.corrections import Corrections
from swiftpro_ros.kinematics.geometry import Geometry

CLI = [sys.executable, "-m", "swiftpro_calibration.cli"]
def run(*args, cwd=None):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=300, cwd=cwd)


@pytest.fixture
def data_csv(tmp_path, realistic_poses):
    path = tmp_path / "poses.csv"
    path.write_text(realistic_poses.subset(np.arange(200)).to_csv())
    return path


def test_fit_prints_the_report_writes_the_calibration_and_plots(tmp_path, data_csv, realistic_poses):
    poses = realistic_poses
    out = tmp_path / "cal.yaml"
    result = run("fit", data_csv, "--out", out, "--plots", tmp_path / "plots")
    assert result.returncode == 0, result.stderr
    assert "iteration 1:" in result.stderr  # progress while it runs
    assert "held-out (10-fold, 5 partitions) position error" in result.stdout  # 200 poses: small data
    assert "calibrability C = cond(J^T J)" in result.stdout and "near-null direction" in result.stdout
    calibration = yaml.safe_load(out.read_text())["calibration"]
    # The effector frame's turn is invisible to any data (the thesis's b12/b13): the prior holds it.
    assert {"effector_forward_mm", "effector_up_mm"} & set(calibration["held_by_prior"])
    assert "held near nominal by the prior" in result.stdout
    calibrated = Geometry.load(out)
    # The poses it did not see (rows 200-399), predicted from the file: at the noise floor
    # (0.02 mm per axis: 0.035 mm RMS), where the firmware model is a millimetre and more off.
    held_out = poses.subset(np.arange(200, 400))
    angles_csv = tmp_path / "angles.csv"
    angles_csv.write_text(PoseData(held_out.angles_deg, None).to_csv())
    predicted = run("predict", angles_csv, "--params", out)
    assert predicted.returncode == 0, predicted.stderr
    points = np.loadtxt(predicted.stdout.splitlines()[1:], delimiter=",")
    assert np.sqrt(np.mean(np.sum((points - held_out.points_mm) ** 2, axis=1))) < 0.05
    free = list(calibration["identified"])
    # The calibrability of the problem solved: the data's rows with the prior's below them.
    assert calibration["calibrability_scaled"] == pytest.approx(
        scaled_calibrability(calibrated, poses.angles_deg[:200], free, Corrections.load(out), prior=True), rel=1e-6)
    # The simulated arm's encoders and tilt are outside the geometry: the fit chose terms for them.
    assert {"encoder_base", "tilt"} <= {t for t, v in calibration["terms"].items() if v["kept"]}
    assert "non-geometric terms chosen by held-out error" in result.stdout
    assert (tmp_path / "plots" / "residuals.png").stat().st_size > 1000
    assert (tmp_path / "plots" / "parameters.png").stat().st_size > 1000
    assert (tmp_path / "plots" / "accuracy.png").stat().st_size > 1000
    assert "predicted tool-position uncertainty" in result.stdout
    accuracy = calibration["predicted_accuracy_mm"]
    assert 0 < accuracy["recorded_poses_rms"] < accuracy["workspace_max"] < 1.0


def test_predict_without_params_equals_the_firmware_fk(tmp_path):
    angles = np.array([[90.0, 45.0, 30.0], [30.0, 80.0, 20.0]])
    path = tmp_path / "angles.csv"
    path.write_text("base_deg,left_deg,right_deg\n" + "\n".join(",".join(map(str, a)) for a in angles) + "\n")
    result = run("predict", path)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert lines[0] == "x_mm,y_mm,z_mm"
    predicted = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert predicted == pytest.approx(np.array(firmware.fk(*angles.T)).T, abs=1e-6)
    assert lines[1].split(",")[1] == "0.000000"  # B = 90: y is zero, not "-0.000000"


def test_plan_writes_a_pose_plan(tmp_path):
    result = run("plan", "--count", "12", "--candidates", "300", "--out", tmp_path / "plan.csv")
    assert result.returncode == 0, result.stderr
    assert len((tmp_path / "plan.csv").read_text().strip().splitlines()) == 13


def test_analyze_reports_identifiability_only(data_csv):
    result = run("analyze", data_csv)
    assert result.returncode == 0, result.stderr
    assert "calibrability C" in result.stdout and "O1 =" in result.stdout


@pytest.mark.parametrize("content, message", [
    ("base_deg,left_deg,right_deg,x_m,y_m,z_m\n90,40,30,200,0,100\n", "look like millimetres"),
    ("base_deg,left_deg,right_deg,x_mm,y_mm,z_mm\n90,40,30,200,0,100\n60,50,20,150,80,90\n", "too few"),
    ("nonsense\n", "no angle columns"),
])
def test_bad_input_gives_one_line_a_nonzero_exit_and_no_file(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    out = tmp_path / "cal.yaml"
    result = run("fit", path, "--out", out)
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_predict_with_a_missing_calibration_file_says_so(tmp_path):
    path = tmp_path / "angles.csv"
    path.write_text("base_deg,left_deg,right_deg\n90,40,30\n")
    result = run("predict", path, "--params", tmp_path / "missing.yaml")
    assert result.returncode == 2 and "cannot read geometry file" in result.stderr


def test_a_pose_the_model_cannot_close_is_named(tmp_path):
    path = tmp_path / "angles.csv"
    path.write_text("base_deg,left_deg,right_deg\n90,40,30\n")
    params = Geometry.nominal().with_values(connecting_rod_mm=60.0).save(tmp_path / "short_rod.yaml")
    result = run("predict", path, "--params", params)
    assert result.returncode == 2
    assert "loop 'crank-rod-lever' cannot close" in result.stderr and "Traceback" not in result.stderr


def test_radians_in_degree_columns_are_refused_with_exit_2_and_nothing_written(tmp_path, poses):
    from swiftpro_calibration.data import PoseData

    path, out = tmp_path / "radians.csv", tmp_path / "cal.yaml"
    wrong = PoseData(np.radians(poses.angles_deg[:200]), poses.points_mm[:200])  # `_deg` columns, radian values
    path.write_text(wrong.to_csv())
    result = run("fit", path, "--out", out, "--quiet")
    assert result.returncode == 2, result.stdout + result.stderr
    assert "cannot be this arm" in result.stderr and "units" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize("args", [("--candidates", "-3"), ("--candidates", "0"), ("--count", "0"), ("--count", "x")])
def test_plan_refuses_counts_below_one_in_one_line(args):
    result = run("plan", *args)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert args[0] in result.stderr


@pytest.mark.parametrize("args", [("--contacts", "-3"), ("--holes", "-1"), ("--holes", "x")])
def test_plan_refuses_negative_contacts_and_holes_in_one_line(args):
    result = run("plan", *args)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert f"argument {args[0]}: " in result.stderr.strip().splitlines()[-1]  # after argparse's usage


@pytest.mark.parametrize("folds", ["1", "-2", "two"])
def test_fit_refuses_a_fold_count_that_validates_nothing_and_writes_nothing(tmp_path, data_csv, folds):
    out = tmp_path / "cal.yaml"
    result = run("fit", str(data_csv), "--out", str(out), "--folds", folds)
    assert result.returncode == 2 and "--folds" in result.stderr and "Traceback" not in result.stderr
    assert not out.exists()


def test_predict_refuses_angles_no_arm_can_take(tmp_path):
    path = tmp_path / "angles.csv"
    path.write_text("base_deg,left_deg,right_deg\n90,40,30\n90,170,170\n")
    result = run("predict", path)
    assert result.returncode == 2 and result.stdout == ""
    assert "row 3" in result.stderr and "no pose the arm can take" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
