"""`swiftpro_camera` over real DDS, fed by the simulator's webcam node (rendered pictures of the
simulated arm's marker): the marker's pose with its covariance, the camera's pose from a
calibration fitted on rendered views, a pixel of the table taken to the table, and its refusals."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile

from helpers.calibration import CAMERA_SETUPS, camera_session
from helpers.ros import hosted, ros_node, spin_until, wait_future
from swiftpro_calibration.report import write_calibration
from swiftpro_calibration.solver import FitOptions, fit
from swiftpro_msgs.msg import MarkerCorners
from swiftpro_msgs.srv import PixelToPoint
from swiftpro_ros.camera.pinhole import inverse, project
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.nodes.camera_node import CAMERA_POSE_TOPIC, CORNERS_TOPIC, MARKER_TOPIC, CameraNode, grey_of
from swiftpro_ros.nodes.sim_camera_node import SimCameraNode
from swiftpro_ros.sim import camera_scene as cs
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.camera import Imaging, SimulatedCamera
from swiftpro_ros.sim.scene import Scene

SEED = 5
TRAVEL_MM = Scene().spring_travel_mm  # said to the node as an owner would measure it


@pytest.fixture(scope="module")
def calibration_file(tmp_path_factory):
    data = camera_session(Geometry.nominal(), seed=SEED, views=90, contacts=20)
    path = tmp_path_factory.mktemp("camera") / "calibration.yaml"
    return write_calibration(path, fit(data, FitOptions(setups=CAMERA_SETUPS)))


def camera_node(context, **parameters) -> CameraNode:
    return CameraNode(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()])


def test_the_marker_is_published_where_it_truly_is_with_depth_the_least_sure(calibration_file):
    arm = SimulatedArm(Geometry.nominal())
    truth = cs.camera_pose(SEED)
    camera = SimulatedCamera(cs.WEBCAM, truth, imaging=Imaging(seed=SEED))
    with ros_node("camera_test") as (node, executor):
        poses: list[PoseWithCovarianceStamped] = []
        node.create_subscription(PoseWithCovarianceStamped, MARKER_TOPIC, poses.append, 10)
        with hosted(executor, SimCameraNode(arm, camera, cs.WristServo(), rate_hz=10.0, context=node.context)), \
                hosted(executor, camera_node(node.context, marker_side_mm=camera.spec.side_mm)):
            spin_until(executor, lambda: len(poses) >= 2, 30.0, "the marker's pose")
    msg = poses[-1]
    assert msg.header.frame_id == "camera_optical"
    marker = cs.true_marker_poses(arm.geometry, arm.joint_angles()[None], arm.errors, [90.0])[0]
    expected_m = (inverse(truth) @ marker)[:3, 3] / 1000.0
    seen_m = np.array([msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z])
    assert np.linalg.norm(seen_m - expected_m) < 1e-3
    covariance = np.array(msg.pose.covariance).reshape(6, 6)
    assert covariance[2, 2] > 20 * covariance[0, 0] > 0  # metres^2: depth far less sure than across


@pytest.mark.parametrize("defocus_px, measured", [(0.6, True), (2.0, False)])
def test_the_marker_s_corners_are_published_where_the_picture_shows_them_and_said_when_too_blurred(defocus_px,
                                                                                                   measured):
    arm = SimulatedArm(Geometry.nominal())
    truth = cs.camera_pose(SEED)
    camera = SimulatedCamera(cs.WEBCAM, truth, imaging=Imaging(defocus_px=defocus_px, seed=SEED))
    with ros_node("camera_test") as (node, executor):
        corners: list[MarkerCorners] = []
        poses: list[PoseWithCovarianceStamped] = []
        node.create_subscription(MarkerCorners, CORNERS_TOPIC, corners.append, 10)
        node.create_subscription(PoseWithCovarianceStamped, MARKER_TOPIC, poses.append, 10)
        with hosted(executor, SimCameraNode(arm, camera, cs.WristServo(), rate_hz=10.0, context=node.context)), \
                hosted(executor, camera_node(node.context, marker_side_mm=camera.spec.side_mm)):
            spin_until(executor, lambda: len(corners) >= 3, 30.0, "the marker's corners")
    msg = corners[-1]
    assert msg.header.frame_id == "camera_optical" and msg.marker_id == camera.spec.marker_id
    assert msg.measured is measured and (msg.edge_width_px > 4.0) is not measured
    assert bool(poses) is measured  # a blurred picture's corners, but no pose from it
    marker = cs.true_marker_poses(arm.geometry, arm.joint_angles()[None], arm.errors, [90.0])[0]
    in_camera = inverse(truth) @ marker
    corners_mm = (in_camera[:3, :3] @ camera.spec.corners_mm().T).T + in_camera[:3, 3]
    expected_px = project(cs.WEBCAM, np.eye(4), corners_mm)
    assert np.max(np.abs(np.reshape(msg.corners_px, (4, 2)) - expected_px)) < (0.5 if measured else 3.0)
    assert msg.noise_px > 0 and msg.residual_px >= 0


def test_the_node_takes_its_own_pictures_from_a_device_and_finds_the_marker_there(tmp_path):
    # A video file stands in for a V4L2 camera: OpenCV opens both the same way.
    import cv2

    from swiftpro_ros.camera.intrinsics import write_camera_info

    arm = SimulatedArm(Geometry.nominal())
    truth = cs.camera_pose(SEED)
    camera = SimulatedCamera(cs.WEBCAM, truth, imaging=Imaging(seed=SEED))
    marker = cs.true_marker_poses(arm.geometry, arm.joint_angles()[None], arm.errors, [90.0])[0]
    video = tmp_path / "webcam.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10,
                             (cs.WEBCAM.width, cs.WEBCAM.height), False)
    for _ in range(5):
        writer.write(camera.render(marker))
    writer.release()
    info = write_camera_info(tmp_path / "camera_info.yaml", cs.WEBCAM)
    with ros_node("camera_test") as (node, executor):
        poses: list[PoseWithCovarianceStamped] = []
        node.create_subscription(PoseWithCovarianceStamped, MARKER_TOPIC, poses.append, 10)
        with hosted(executor, camera_node(node.context, device=str(video), camera_info_file=str(info),
                                          marker_side_mm=camera.spec.side_mm, device_rate=20.0)):
            spin_until(executor, lambda: len(poses) >= 5, 30.0, "the marker's pose from every picture")
    expected_m = (inverse(truth) @ marker)[:3, 3] / 1000.0
    for msg in poses:
        seen_m = np.array([msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z])
        assert np.linalg.norm(seen_m - expected_m) < 1.5e-3  # JPEG-compressed pictures


def test_a_device_that_cannot_be_opened_or_has_no_intrinsics_stops_the_node_with_one_line(tmp_path):
    from swiftpro_ros.camera.intrinsics import write_camera_info

    info = write_camera_info(tmp_path / "camera_info.yaml", cs.WEBCAM)
    with ros_node("camera_test") as (node, _):
        with pytest.raises(SystemExit, match="cannot open .*nowhere.avi"):
            camera_node(node.context, device=str(tmp_path / "nowhere.avi"), camera_info_file=str(info))
        with pytest.raises(SystemExit, match="device needs camera_info_file"):
            camera_node(node.context, device="0")


def test_the_camera_pose_is_latched_and_a_table_pixel_is_taken_to_the_table(calibration_file):
    truth = cs.camera_pose(SEED)
    table = Scene().table
    target = np.array([230.0, 40.0, float(table.z(np.array(230.0), np.array(40.0)))])
    u, v = project(cs.WEBCAM, inverse(truth), target[None])[0]
    with ros_node("camera_test") as (node, executor):
        with hosted(executor, camera_node(node.context, calibration_file=str(calibration_file),
                                          tip_travel_mm=TRAVEL_MM)) as camera:
            camera.intrinsics = cs.WEBCAM  # as a camera_info would give
            latched: list[PoseWithCovarianceStamped] = []
            node.create_subscription(PoseWithCovarianceStamped, CAMERA_POSE_TOPIC, latched.append,
                                     QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
            spin_until(executor, lambda: bool(latched), 20.0, "the latched camera pose")
            client = node.create_client(PixelToPoint, "swiftpro_camera/pixel_to_point")
            assert client.wait_for_service(timeout_sec=20.0)

            def ask(**fields) -> PixelToPoint.Response:
                return wait_future(executor, client.call_async(PixelToPoint.Request(**fields)), 20.0, "pixel_to_point")
            answer = ask(u=float(u), v=float(v), surface="")
            unknown = ask(u=float(u), v=float(v), surface="shelf")
            nowhere = ask(u=math.nan, v=float(v), surface="")
    where = latched[0].pose.pose.position
    assert latched[0].header.frame_id == "Base"
    assert np.linalg.norm(np.array([where.x, where.y, where.z]) * 1000.0 - truth[:3, 3]) < 1.0
    assert answer.success, answer.message
    seen = np.array([answer.point.x, answer.point.y, answer.point.z]) * 1000.0
    # Within the millimetre: the model fitted from 90 views above the table and 20 contacts on
    # it is a few tenths off down there (the benchmark's picks, where the true tip lands, are the figure).
    assert np.linalg.norm(seen - target) < 1.0
    assert answer.z_mm == pytest.approx(seen[2] - TRAVEL_MM, abs=0.01)  # pressed as a contact was
    assert 0.0 < answer.sigma_mm < 1.0
    assert not unknown.success and "no surface 'shelf'" in unknown.message and "table" in unknown.message
    assert not nowhere.success and "finite" in nowhere.message


def test_without_a_calibration_a_pixel_is_refused_with_what_to_give():
    with ros_node("camera_test") as (node, executor):
        with hosted(executor, camera_node(node.context)) as camera:
            camera.intrinsics = cs.WEBCAM
            client = node.create_client(PixelToPoint, "swiftpro_camera/pixel_to_point")
            assert client.wait_for_service(timeout_sec=20.0)
            answer = wait_future(executor, client.call_async(PixelToPoint.Request(u=600.0, v=400.0)), 20.0,
                                 "pixel_to_point")
    assert not answer.success and "calibration_file" in answer.message


def test_a_calibration_without_a_camera_stops_the_node_with_one_line(tmp_path):
    plain = tmp_path / "plain.yaml"
    plain.write_text("geometry: {}\n")
    with ros_node("camera_test") as (node, _):
        with pytest.raises(SystemExit, match="has no camera"):
            camera_node(node.context, calibration_file=str(plain))


@pytest.mark.parametrize("encoding, pixel, grey", [("mono8", [77], 77), ("rgb8", [255, 0, 0], 76),
                                                   ("bgr8", [255, 0, 0], 29)])
def test_pictures_are_read_as_grey_in_the_encodings_drivers_send(encoding, pixel, grey):
    from sensor_msgs.msg import Image

    msg = Image(height=2, width=3, encoding=encoding, step=3 * len(pixel) + 2,
                data=bytes((pixel * 3 + [0, 0]) * 2))
    out = grey_of(msg)
    assert out.shape == (2, 3) and np.all(out == grey)
    with pytest.raises(ValueError, match="encoding"):
        grey_of(Image(height=1, width=1, encoding="yuv422", step=2, data=bytes(2)))
