"""The recorder pairs angles with tracker points over DDS; the calibration node serves ~/calibrate."""
import time

import numpy as np
import pytest
import yaml
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter

from helpers.calibration import scaled_calibrability
from helpers.ros import hosted, ros_node, spin_until, wait_future
from swiftpro_calibration.data import PoseData, read_csv
from swiftpro_calibration.planning import candidate_poses
from swiftpro_ros.kinematics.corrections import CORRECTION_NAMES, Corrections
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.nodes.calibration_node import CalibrationNode
from swiftpro_ros.nodes.recorder_node import RecorderNode
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import drawn


def test_recorder_keeps_only_still_poses_and_writes_csv_and_mcap(tmp_path):
    from geometry_msgs.msg import PointStamped
    from std_srvs.srv import Trigger

    from swiftpro_msgs.msg import SwiftproState

    overrides = [Parameter("output_dir", value=str(tmp_path))]
    with ros_node("recorder_tester") as (node, executor), \
            hosted(executor, RecorderNode(context=node.context, parameter_overrides=overrides)):
        states = node.create_publisher(SwiftproState, "SwiftproState_topic", 50)
        points = node.create_publisher(PointStamped, "tracker/point", 200)
        spin_until(executor, lambda: states.get_subscription_count() and points.get_subscription_count(), 10.0,
                   "the recorder")
        poses = [(90.0, 40.0, 30.0), (60.0, 55.0, 25.0)]
        for k, pose in enumerate(poses):
            for phase in ("hold", "move"):
                end = time.monotonic() + (0.8 if phase == "hold" else 0.3)
                i = 0
                while time.monotonic() < end:
                    angles = pose if phase == "hold" else tuple(a + 0.5 * i for a in pose)
                    states.publish(SwiftproState(motor_angle1=angles[0], motor_angle2=angles[1],
                                                 motor_angle3=angles[2]))
                    msg = PointStamped()
                    msg.header.stamp = node.get_clock().now().to_msg()
                    msg.point.x, msg.point.y, msg.point.z = (0.2 + 0.1 * k, 0.01, 0.1) if phase == "hold" else (9, 9, 9)
                    points.publish(msg)
                    executor.spin_once(timeout_sec=0.02)
                    i += 1
        client = node.create_client(Trigger, "swiftpro_recorder/finish")
        spin_until(executor, client.service_is_ready, 10.0, "~/finish")
        response = wait_future(executor, client.call_async(Trigger.Request()), 10.0, "the finish reply")
    assert response.success, response.message
    data = read_csv(tmp_path / "poses.csv")
    assert np.allclose(data.angles_deg, poses, atol=1e-9)
    assert data.points_mm[:, 0] == pytest.approx([200.0, 300.0], abs=1e-6)
    assert (tmp_path / "recording" / "recording.mcap").stat().st_size > 1000


def call_calibrate(tmp_path, data: PoseData, terms: str):
    """The node's ~/calibrate on ``data``, then on a file that is not there: both replies."""
    from swiftpro_msgs.srv import Calibrate

    (tmp_path / "poses.csv").write_text(data.to_csv())
    with ros_node("calibrate_tester") as (node, _):
        executor = MultiThreadedExecutor(num_threads=3, context=node.context)
        executor.add_node(node)
        calibration = CalibrationNode(context=node.context, parameter_overrides=[Parameter("terms", value=terms)])
        with hosted(executor, calibration):
            client = node.create_client(Calibrate, "swiftpro_calibration_node/calibrate")
            spin_until(executor, client.service_is_ready, 10.0, "~/calibrate")
            request = Calibrate.Request(dataset=str(tmp_path / "poses.csv"), output=str(tmp_path / "cal.yaml"))
            response = wait_future(executor, client.call_async(request), 120.0, "the calibrate reply")
            bad = wait_future(executor, client.call_async(Calibrate.Request(dataset=str(tmp_path / "absent.csv"),
                                                                              output=str(tmp_path / "no.yaml"))),
                              30.0, "the reply to a bad request")
        executor.shutdown()
    return response, bad


def test_the_calibration_node_refuses_one_fold_at_start_up():
    with ros_node("folds_tester") as (node, _):
        with pytest.raises(SystemExit, match="parameter folds: 1 fold validates nothing"):
            CalibrationNode(context=node.context, parameter_overrides=[Parameter("folds", value=1)])


def test_calibrate_service_fits_writes_the_file_and_reports(tmp_path):
    truth = perturbed_geometry(3)
    angles = candidate_poses(120, seed=8)
    response, bad = call_calibrate(tmp_path, PoseData(angles, measured_points(truth, angles, 0.02, seed=1)), "none")
    assert response.success, response.message
    assert "the driver /swiftpro_driver is not running" in response.message
    assert (tmp_path / "cal.yaml").is_file()
    assert response.rms_after_mm < 0.05 < 1.0 < response.rms_before_mm
    assert len(response.parameter_names) == len(response.values) == len(response.standard_deviations) > 10
    values = dict(zip(response.parameter_names, response.values))
    stds = dict(zip(response.parameter_names, response.standard_deviations))
    nominal = Geometry.nominal()
    for name in ("lower_arm_mm", "left_offset_deg", "connecting_rod_mm", "base_offset_deg"):  # no null direction
        assert abs(values[name] - truth[name]) < 3 * stds[name], name
        assert abs(nominal[name] - truth[name]) > 3 * stds[name], name  # the fit had to move it
    calibrated = Geometry.load(tmp_path / "cal.yaml")
    assert [calibrated[name] for name in response.parameter_names] == pytest.approx(list(response.values), abs=1e-12)
    assert response.calibrability == pytest.approx(
        scaled_calibrability(calibrated, angles, list(response.parameter_names), prior=True), rel=1e-6)
    assert not bad.success and "cannot read" in bad.message
    assert not (tmp_path / "no.yaml").exists()


def test_calibrate_service_chooses_terms_for_a_realistic_arm_by_default(tmp_path):
    truth = perturbed_geometry(3)
    angles = candidate_poses(200, seed=8)
    data = PoseData(angles, measured_points(truth, angles, 0.02, seed=1, errors=drawn(3)))
    response, _ = call_calibrate(tmp_path, data, "auto")
    assert response.success, response.message
    assert "non-geometric terms chosen by held-out error" in response.message
    assert response.rms_after_mm < 0.05 < 1.0 < response.rms_before_mm  # the held-out figure
    corrections = Corrections.load(tmp_path / "cal.yaml")
    assert corrections.any and {n for n in response.parameter_names if n in CORRECTION_NAMES} == set(corrections.values)
    assert response.calibrability == pytest.approx(scaled_calibrability(
        Geometry.load(tmp_path / "cal.yaml"), angles, list(response.parameter_names), corrections, prior=True),
        rel=1e-6)


def test_a_request_without_a_dataset_calibrates_the_recorders_last_recording(tmp_path, monkeypatch):
    from swiftpro_msgs.srv import Calibrate

    monkeypatch.chdir(tmp_path)  # the recorder's relative output_dir is resolved against its own folder
    truth = perturbed_geometry(3)
    angles = candidate_poses(60, seed=8)
    with ros_node("last_recording_tester") as (node, _):
        executor = MultiThreadedExecutor(num_threads=3, context=node.context)
        executor.add_node(node)
        recorder = RecorderNode(context=node.context, parameter_overrides=[Parameter("output_dir", value="rec")])
        # What the recorder's ~/finish writes, without the motion: the calibration only reads it.
        (tmp_path / "rec" / "poses.csv").write_text(PoseData(angles, measured_points(truth, angles, 0.02)).to_csv())
        calibration = CalibrationNode(context=node.context, parameter_overrides=[Parameter("terms", value="none")])
        with hosted(executor, recorder), hosted(executor, calibration):
            client = node.create_client(Calibrate, "swiftpro_calibration_node/calibrate")
            spin_until(executor, client.service_is_ready, 10.0, "~/calibrate")
            request = Calibrate.Request(dataset="", output=str(tmp_path / "cal.yaml"))
            response = wait_future(executor, client.call_async(request), 120.0, "the calibrate reply")
        executor.shutdown()
    assert response.success, response.message
    source = yaml.safe_load((tmp_path / "cal.yaml").read_text())["calibration"]["source"]
    assert source == str(tmp_path / "rec" / "poses.csv")
