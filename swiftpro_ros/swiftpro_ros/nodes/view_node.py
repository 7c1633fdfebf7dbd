"""`swiftpro_view`: a live 3D view of one or more arms in the browser (viser), from their topics.

Per arm (namespace): the model from ``robot_description`` posed by ``joint_states``, the tool
point, the last targets (``swiftpro_driver/target``), the tracker's points (``tracker/point``);
with a calibration file, the calibrated model's tool point beside the firmware's for the reported
angles (``SwiftproState_topic``), and with a data set, that calibration's residuals as arrows; with
``swiftpro_camera`` running, the webcam's frustum where the calibration puts it (``camera/pose``,
``camera_info``) and the marker where it detects it (``marker/pose``).
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PointStamped, Pose, PoseWithCovarianceStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, JointState
from std_msgs.msg import String

from swiftpro_msgs.msg import SwiftproState
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.errors import SwiftproError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.nodes.params import declare
from swiftpro_ros.nodes.runner import run_node
from swiftpro_ros.view.scene import ArmScene, serve

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
SPACING_M = 0.5  # arms stand this far apart along y in the view


def _topic(namespace: str, name: str) -> str:
    return f"/{namespace.strip('/')}/{name}" if namespace.strip("/") else f"/{name}"


def pose_matrix(pose: Pose) -> np.ndarray:
    """A geometry_msgs/Pose as a 4x4 (its units: metres)."""
    from scipy.spatial.transform import Rotation

    q = pose.orientation
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    matrix[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    return matrix


def camera_view(info: CameraInfo) -> tuple[float, float] | None:
    """(vertical field of view in radians, width over height) of a camera_info, None if it has none."""
    fy = info.k[4]
    if info.width <= 0 or info.height <= 0 or not fy > 0:
        return None
    return 2.0 * float(np.arctan(info.height / (2.0 * fy))), info.width / info.height


class ViewNode(Node):
    def __init__(self, **options) -> None:
        super().__init__("swiftpro_view", **options)
        arms = declare(self, "arms", [""], "namespaces of the arms to show (\"\" = the root namespace)")
        prefixes = declare(self, "frame_prefixes", [""], "per arm, its state node's frame_prefix (missing: \"\")")
        calibrations = declare(self, "calibration_files", [""],
                               "per arm, a calibration YAML: its model's tool point is shown beside the firmware's")
        data = declare(self, "calibration_data", "", "a data set (CSV or folder) whose residuals under the first "
                       "arm's calibration are drawn as arrows")
        scale = declare(self, "residual_scale", 20.0, "how many times longer the residual arrows are drawn",
                        1.0, 1000.0)
        self.marker_side_m = declare(self, "marker_side_mm", 35.0, "the webcam's printed marker's side, mm "
                                     "(as swiftpro_camera's marker_side_mm)", 5.0, 500.0) / 1000.0
        host = declare(self, "host", "127.0.0.1", "address the web page is served on (0.0.0.0: every interface)")
        port = declare(self, "port", 8080, "TCP port of the web page", 1, 65535)
        try:
            self.server = serve(host, port)
        except OSError as error:
            raise SystemExit(f"swiftpro_view: cannot serve on {host}:{port}: {error}") from None
        self.arms: dict[str, ArmScene] = {}
        self.models: dict[str, ArmModel] = {}
        for k, namespace in enumerate(arms):
            prefix = prefixes[k] if k < len(prefixes) else ""
            scene = ArmScene(self.server, namespace or "arm", (0.0, SPACING_M * k, 0.0), prefix)
            self.arms[namespace] = scene
            calibration = calibrations[k] if k < len(calibrations) else ""
            if calibration:
                try:
                    self.models[namespace] = ArmModel.from_file(Mode.NORMAL, calibration)
                except SwiftproError as error:
                    raise SystemExit(f"swiftpro_view: {error}") from None
            self._subscribe(namespace, scene)
        if data:
            self._show_residuals(data, arms[0], scale)
        self.get_logger().info(f"view of {len(self.arms)} arm(s) at http://{host}:{port}/")

    def _subscribe(self, namespace: str, scene: ArmScene) -> None:
        self.create_subscription(String, _topic(namespace, "robot_description"),
                                 lambda msg: scene.set_description(msg.data), LATCHED)
        self.create_subscription(JointState, _topic(namespace, "joint_states"),
                                 lambda msg: scene.set_joint_state(list(msg.name), msg.position), 10)
        self.create_subscription(PointStamped, _topic(namespace, "swiftpro_driver/target"),
                                 lambda msg: scene.add_target((msg.point.x, msg.point.y, msg.point.z)), 10)
        self.create_subscription(PointStamped, _topic(namespace, "tracker/point"),
                                 lambda msg: scene.add_tracker_point((msg.point.x, msg.point.y, msg.point.z)), 50)
        self.create_subscription(PoseWithCovarianceStamped, _topic(namespace, "camera/pose"),
                                 lambda msg: scene.set_camera(pose_matrix(msg.pose.pose)), LATCHED)
        self.create_subscription(CameraInfo, _topic(namespace, "camera_info"),
                                 lambda msg: self._camera_info(scene, msg), qos_profile_sensor_data)
        self.create_subscription(PoseWithCovarianceStamped, _topic(namespace, "marker/pose"),
                                 lambda msg: scene.set_marker_seen(pose_matrix(msg.pose.pose), self.marker_side_m), 10)
        if namespace in self.models:
            model = self.models[namespace]
            self.create_subscription(SwiftproState, _topic(namespace, "SwiftproState_topic"),
                                     lambda msg: self._model_points(scene, model, msg), 10)

    @staticmethod
    def _camera_info(scene: ArmScene, msg: CameraInfo) -> None:
        view = camera_view(msg)
        if view is not None and view != scene.camera_view:
            scene.set_camera_view(*view)

    @staticmethod
    def _model_points(scene: ArmScene, model: ArmModel, msg: SwiftproState) -> None:
        angles = (msg.motor_angle1, msg.motor_angle2, msg.motor_angle3)
        scene.set_model_points(model.tool_point(*angles) / 1000.0, np.ravel(firmware.fk(*angles)) / 1000.0)

    def _show_residuals(self, data: str, namespace: str, scale: float) -> None:
        from swiftpro_calibration.recording import load_poses

        model = self.models.get(namespace)
        if model is None:
            raise SystemExit("swiftpro_view: calibration_data needs the first arm's calibration_files entry")
        try:
            poses = load_poses(data)
        except (OSError, ValueError) as error:  # CalibrationError is a ValueError
            raise SystemExit(f"swiftpro_view: {error}") from None
        measured, angles = poses.points_mm[poses.is_point], poses.angles_deg[poses.is_point]
        predicted = np.array([model.tool_point(*a) for a in angles])
        self.arms[namespace].set_residuals(predicted / 1000.0, measured / 1000.0, scale)

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main() -> int:
    return run_node(ViewNode)
