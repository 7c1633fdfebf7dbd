"""`swiftpro_view` over DDS: the drawn arm follows the simulated arm's moves, in the scene and in
pixels of a real browser (Debian's headless Chromium), and several arms are told apart."""
import math
import os
import shutil
import signal
import socket
import subprocess
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, JointState
from std_msgs.msg import String

from helpers.bringup import bringup
from helpers.ros import hosted, ros_node, spin_until
from swiftpro_msgs.srv import MoveTo
from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.kinematics.joints import JOINT_NAMES, joint_positions
from swiftpro_ros.kinematics.urdf import expand_urdf
from swiftpro_ros.nodes.view_node import ViewNode
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort
from swiftpro_ros.sim.truth import perturbed_geometry

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


SCREENSHOT_TRIES, SCREENSHOT_TIMEOUT_S = 3, 60


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def view(executor, **parameters) -> ViewNode:
    overrides = [Parameter(name, value=value) for name, value in parameters.items()]
    return ViewNode(context=executor.context, parameter_overrides=overrides)


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("view")
    arm = SimulatedArm(perturbed_geometry(7), time_scale=10.0)
    with SimulatedPort(arm, tmp / "ttySwiftPro") as port, \
            bringup(port.link_path, tmp / "bringup.log", "report_rate:=50.0"), \
            ros_node("view_tester") as (node, executor):
        web = free_port()
        with hosted(executor, view(executor, port=web)) as viewer:
            scene = viewer.arms[""]
            spin_until(executor, lambda: scene.tool_m is not None, 30.0, "the arm drawn from its topics")
            yield arm, node, executor, scene, web, tmp


def move(node, executor, x, y, z):
    client = node.create_client(MoveTo, "swiftpro_driver/move_to")
    spin_until(executor, client.service_is_ready, 30.0, "the move_to service")
    future = client.call_async(MoveTo.Request(x=x, y=y, z=z))
    spin_until(executor, future.done, 60.0, "the move's reply")
    assert future.result().success, future.result().message
    return np.array([future.result().x, future.result().y, future.result().z])


def screenshot(port: int, path) -> np.ndarray:
    """The page as headless Chromium draws it (software WebGL), as an RGB array."""
    import matplotlib.image

    command = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
               "--use-angle=swiftshader", "--disable-background-networking", "--disable-component-update",
               "--disable-sync", "--no-first-run", f"--user-data-dir={path.parent / 'chromium-profile'}",
               "--window-size=1000,700", "--virtual-time-budget=12000", f"--screenshot={path}",
               f"http://127.0.0.1:{port}/"]
    # Headless Chromium now and then hangs on its way out (CI saw 100 s go by): the browser's
    # failing, not the page's; its whole process group is killed and the picture taken again.
    for _ in range(SCREENSHOT_TRIES):
        browser = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
        try:
            _, err = browser.communicate(timeout=SCREENSHOT_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            os.killpg(browser.pid, signal.SIGKILL)
            browser.communicate()
            continue
        assert browser.returncode == 0, err.decode(errors="replace")[-2000:]
        return matplotlib.image.imread(path)[:, :, :3]
    raise AssertionError(f"headless Chromium hung {SCREENSHOT_TRIES} times over, {SCREENSHOT_TIMEOUT_S} s each")


def changed_pixels(a: np.ndarray, b: np.ndarray) -> float:
    """The share of pixels that differ visibly between two pictures."""
    return float(np.mean(np.any(np.abs(a - b) > 0.1, axis=2)))


def settled_screenshot(port: int, path, tries: int = 6) -> np.ndarray:
    """A screenshot the page draws again alike: a page load under load may catch the scene before
    its data came; a picture drawn twice the same is the page's own."""
    shot = screenshot(port, path)
    for attempt in range(1, tries):
        again = screenshot(port, path.with_name(f"{path.stem}-{attempt}.png"))
        if changed_pixels(shot, again) < 0.001:
            return again
        shot = again
    raise AssertionError(f"the page drew a different picture each of {tries} times")


def test_the_drawn_tool_point_follows_a_move_and_the_target_is_shown(rig):
    arm, node, executor, scene, _, _ = rig
    reached = move(node, executor, 240.0, -60.0, 120.0)
    # The drawn model is the published URDF posed by the published joints: the driver's model.
    spin_until(executor, lambda: np.linalg.norm(scene.tool_m * 1000.0 - reached) < 1.0, 20.0,
               "the drawn tool point at the reached point")
    assert np.asarray(scene._targets)[-1] * 1000.0 == pytest.approx([240.0, -60.0, 120.0], abs=1e-6)
    reached = move(node, executor, 180.0, 90.0, 60.0)
    spin_until(executor, lambda: np.linalg.norm(scene.tool_m * 1000.0 - reached) < 1.0, 20.0,
               "the drawn tool point after the second move")


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed here (apt-get install chromium; .ci/run does)")
def test_a_browser_draws_the_arm_and_the_picture_changes_when_it_moves(rig):
    arm, node, executor, scene, web, tmp = rig
    move(node, executor, 250.0, 0.0, 150.0)
    spin_until(executor, lambda: np.linalg.norm(scene.tool_m * 1000.0 - [250.0, 0.0, 150.0]) < 2.0, 20.0, "drawn")
    first = settled_screenshot(web, tmp / "before.png")
    # The arm is drawn: well away from the page's white, grey and grid, dark parts of the base.
    assert np.mean(np.all(first < 0.3, axis=2)) > 0.005
    move(node, executor, 150.0, 170.0, 20.0)
    spin_until(executor, lambda: np.linalg.norm(scene.tool_m * 1000.0 - [150.0, 170.0, 20.0]) < 2.0, 20.0, "drawn")
    second = settled_screenshot(web, tmp / "after.png")
    # The arm's pixels moved (each picture settled: drawn twice alike, so not a chance of rendering).
    assert changed_pixels(first, second) > 0.005


def test_several_arms_are_drawn_each_from_its_namespace(rig):
    _, node, executor, _, _, _ = rig
    g = Geometry.nominal()
    publishers = {}
    for ns, prefix in (("arm1", "arm1_"), ("arm2", "arm2_")):
        publishers[ns] = (node.create_publisher(String, f"/{ns}/robot_description", LATCHED),
                          node.create_publisher(JointState, f"/{ns}/joint_states", 10), prefix)
    with hosted(executor, view(executor, port=free_port(), arms=["arm1", "arm2"],
                               frame_prefixes=["arm1_", "arm2_"])) as viewer:
        angles = {"arm1": (70.0, 80.0, 30.0), "arm2": (110.0, 95.0, 50.0)}
        for _ns, (description, _joints, prefix) in publishers.items():
            description.publish(String(data=expand_urdf(g, prefix=prefix)))
        deadline = time.monotonic() + 20.0

        def drawn() -> bool:
            for ns, (_, joints, prefix) in publishers.items():
                a = np.array([angles[ns]])
                values = joint_positions(g, vector_loop.solve(g, *a.T), *a.T)[0]
                joints.publish(JointState(name=[prefix + n for n in JOINT_NAMES], position=list(values)))
            return all(viewer.arms[ns].tool_m is not None for ns in publishers) or time.monotonic() > deadline

        spin_until(executor, drawn, 30.0, "both arms drawn")
        for ns in publishers:
            expected = vector_loop.tool_point(g, *angles[ns])[0]
            assert viewer.arms[ns].tool_m * 1000.0 == pytest.approx(expected, abs=1e-6)


def test_a_calibration_shows_its_model_point_beside_the_firmwares_and_its_residuals_as_arrows(rig, tmp_path):
    from swiftpro_calibration.data import PoseData
    from swiftpro_calibration.planning import candidate_poses
    from swiftpro_ros.kinematics import firmware

    _, node, executor, _, _, _ = rig
    geometry = perturbed_geometry(5)
    calibration = geometry.save(tmp_path / "calibration.yaml")
    angles = candidate_poses(12, seed=3)
    predicted = vector_loop.tool_point(geometry, *angles.T)
    measured = predicted + np.random.default_rng(1).normal(0.0, 0.05, predicted.shape)
    (tmp_path / "poses.csv").write_text(PoseData(angles, measured).to_csv())
    with hosted(executor, view(executor, port=free_port(), calibration_files=[str(calibration)],
                               calibration_data=str(tmp_path / "poses.csv"), residual_scale=20.0)) as viewer:
        scene = viewer.arms[""]
        segments = scene.residual_segments_m
        assert segments.shape == (12, 2, 3)
        assert segments[:, 0] * 1000.0 == pytest.approx(predicted, abs=1e-4)  # the file keeps 6 decimals
        assert (segments[:, 1] - segments[:, 0]) * 1000.0 == pytest.approx(20.0 * (measured - predicted), abs=1e-3)
        spin_until(executor, lambda: scene.model_points_m is not None, 20.0, "the model points from the state")
        calibrated, firmware_point = (p * 1000.0 for p in scene.model_points_m)
        # Both for the same reported angles: the firmware's FK, and the calibrated geometry's.
        assert np.linalg.norm(calibrated - firmware_point) > 0.3
        angles_now = np.ravel(firmware.ik(*firmware_point))
        assert calibrated == pytest.approx(vector_loop.tool_point(geometry, *angles_now)[0], abs=0.01)


def _pose_message(matrix_mm: np.ndarray, frame: str) -> PoseWithCovarianceStamped:
    from swiftpro_ros.nodes.camera_node import fill_pose

    msg = PoseWithCovarianceStamped()
    msg.header.frame_id = frame
    fill_pose(msg, matrix_mm)  # metres on the wire
    return msg


def test_the_webcam_s_frustum_is_drawn_where_its_pose_says_and_the_marker_where_it_sees_it(rig):
    from swiftpro_ros.sim import camera_scene
    from swiftpro_ros.view.scene import CAMERA_COLOUR, SEEN_COLOUR

    _, node, executor, _, _, tmp = rig
    camera_to_base_mm = camera_scene.camera_pose(5)
    marker_in_camera_mm = np.eye(4)
    marker_in_camera_mm[:3, 3] = [10.0, -20.0, 450.0]
    camera_to_base, marker_in_camera = camera_to_base_mm.copy(), marker_in_camera_mm.copy()
    camera_to_base[:3, 3] /= 1000.0  # metres, as the view keeps them
    marker_in_camera[:3, 3] /= 1000.0
    pose_pub = node.create_publisher(PoseWithCovarianceStamped, "/cam/camera/pose", LATCHED)
    info_pub = node.create_publisher(CameraInfo, "/cam/camera_info", qos_profile_sensor_data)
    marker_pub = node.create_publisher(PoseWithCovarianceStamped, "/cam/marker/pose", 10)
    web = free_port()
    pose_pub.publish(_pose_message(camera_to_base_mm, "Base"))
    with hosted(executor, view(executor, port=web, arms=["cam"], marker_side_mm=40.0)) as viewer:
        scene = viewer.arms["cam"]
        info = CameraInfo(width=1280, height=720)
        info.k = [1000.0, 0.0, 640.0, 0.0, 1000.0, 360.0, 0.0, 0.0, 1.0]

        def shown() -> bool:
            info_pub.publish(info)
            marker_pub.publish(_pose_message(marker_in_camera_mm, "camera_optical"))
            return scene.marker_corners_m is not None and scene.camera_view[1] == pytest.approx(1280 / 720)

        spin_until(executor, shown, 20.0, "the camera and the marker it sees drawn")
        assert scene.camera_to_base_m == pytest.approx(camera_to_base, abs=1e-9)
        assert scene.camera_view[0] == pytest.approx(2.0 * math.atan(360.0 / 1000.0))
        centre = camera_to_base @ marker_in_camera[:, 3]
        assert scene.marker_corners_m.mean(axis=0) == pytest.approx(centre[:3], abs=1e-9)
        sides = np.linalg.norm(scene.marker_corners_m - np.roll(scene.marker_corners_m, -1, axis=0), axis=1)
        assert sides == pytest.approx([0.04] * 4, abs=1e-9)
        if CHROMIUM is not None:
            # Drawn in the browser: pixels of each line's hue (the page's lighting shifts its shade;
            # nothing else in the scene has these hues).
            picture = settled_screenshot(web, tmp / "camera.png")
            r, g, b = picture[..., 0], picture[..., 1], picture[..., 2]
            teal = (r < 0.3) & (g > 0.55) & (np.abs(g - b) < 0.1)
            amber = (r > 0.8) & (g > 0.6) & (g < 0.85) & (b < 0.3)
            assert CAMERA_COLOUR[0] < 80 < CAMERA_COLOUR[1] and SEEN_COLOUR[2] < 80 < SEEN_COLOUR[1]
            assert np.mean(teal) > 1e-4, "no frustum drawn"
            assert np.mean(amber) > 2e-5, "no marker or line of sight drawn"
