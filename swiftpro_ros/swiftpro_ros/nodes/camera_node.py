"""`swiftpro_camera`: the printed marker in any ROS camera's pictures, the camera's pose in the arm's
frame from the calibration file, and where a pixel lies on the table (``camera/``,
``swiftpro_calibration/camera_placement.py``: the work; here the ROS plumbing)."""
from __future__ import annotations

from collections import deque
from pathlib import Path

import cv2
import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image

from swiftpro_calibration.camera_placement import CameraPlacement
from swiftpro_calibration.errors import CalibrationError
from swiftpro_msgs.msg import MarkerCorners
from swiftpro_msgs.srv import PixelToPoint
from swiftpro_ros.camera.detection import Detection, blurred, detect, detector, pooled_noise_px
from swiftpro_ros.camera.intrinsics import IntrinsicsError, intrinsics_of, read_camera_info
from swiftpro_ros.camera.marker import MarkerSpec
from swiftpro_ros.camera.pinhole import Intrinsics
from swiftpro_ros.nodes.edge import answered
from swiftpro_ros.nodes.params import declare
from swiftpro_ros.nodes.runner import run_node

MM = 1e-3
MARKER_TOPIC = "marker/pose"
CORNERS_TOPIC = "marker/corners"
CAMERA_POSE_TOPIC = "camera/pose"
# The corners' noise is pooled over this camera's recent sharp detections once there are enough
# (``detection.pooled_noise_px``); before, one view's own floor.
POOLED_DETECTIONS = 200
POOLED_AT_LEAST = 30
# Bytes per pixel and how to make grey of them (ITU-R BT.601 luma), per sensor_msgs encoding.
ENCODINGS = {"mono8": (1, None), "rgb8": (3, (0.299, 0.587, 0.114)), "bgr8": (3, (0.114, 0.587, 0.299)),
             "rgba8": (4, (0.299, 0.587, 0.114)), "bgra8": (4, (0.114, 0.587, 0.299))}


def grey_of(msg: Image) -> np.ndarray:
    """A ``sensor_msgs/Image`` as grey levels (rows by columns, uint8); ``ValueError`` for an
    encoding this node does not read or a buffer that does not hold the picture."""
    if msg.encoding not in ENCODINGS:
        raise ValueError(f"image encoding {msg.encoding!r}: this node reads {', '.join(ENCODINGS)}")
    channels, weights = ENCODINGS[msg.encoding]
    rows = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    if msg.step < msg.width * channels or len(rows) < msg.step * msg.height:
        raise ValueError(f"image of {msg.width}x{msg.height} {msg.encoding} with step {msg.step} in "
                         f"{len(rows)} bytes: the buffer does not hold it")
    pixels = rows[:msg.step * msg.height].reshape(msg.height, msg.step)[:, :msg.width * channels]
    if weights is None:
        return pixels.copy()
    colour = pixels.reshape(msg.height, msg.width, channels)[:, :, :3].astype(np.float64)
    return np.clip(np.round(colour @ np.array(weights)), 0, 255).astype(np.uint8)


def open_device(device: str) -> cv2.VideoCapture:
    """OpenCV's capture of a V4L2 camera (a path, or an index such as "0") or a video file;
    ``SystemExit`` with one line when it cannot be opened."""
    capture = cv2.VideoCapture(int(device) if device.isdigit() else device)
    if not capture.isOpened():
        raise SystemExit(f"swiftpro_camera: cannot open {device} (no such camera or video, or it is busy)")
    return capture


def pose_covariance_m(covariance_mm_rad: np.ndarray) -> list[float]:
    """A 6x6 over (x, y, z mm; rotations rad) as geometry_msgs' 36 floats (metres, radians)."""
    scale = np.array([MM, MM, MM, 1.0, 1.0, 1.0])
    return [float(v) for v in (covariance_mm_rad * np.outer(scale, scale)).ravel()]


def fill_pose(msg: PoseWithCovarianceStamped, pose_mm: np.ndarray) -> None:
    """``pose_mm`` (4x4, mm) into the message's pose (metres, a unit quaternion)."""
    from scipy.spatial.transform import Rotation

    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = (float(v) * MM
                                                                                   for v in pose_mm[:3, 3])
    x, y, z, w = Rotation.from_matrix(pose_mm[:3, :3]).as_quat()
    msg.pose.pose.orientation.x, msg.pose.pose.orientation.y = float(x), float(y)
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = float(z), float(w)


class CameraNode(Node):
    """In: ``image`` (sensor_msgs/Image) and ``camera_info`` (sensor_msgs/CameraInfo, or a file), or
    pictures it takes itself from a V4L2 camera or a video file (``device``, with a file's intrinsics).
    Out: ``marker/pose`` (the marker in the camera's optical frame, metres, with its covariance:
    depth far less sure than across), ``marker/corners`` (its corners in pixels, for every picture
    it is found in), ``camera/pose`` (the camera's optical frame in the arm's base
    frame, latched), and ``~/pixel_to_point``."""

    def __init__(self, **node_options) -> None:
        super().__init__("swiftpro_camera", **node_options)
        calibration = str(declare(self, "calibration_file", "",
                                  "calibration file with the camera's pose (swiftpro_calibrate fit of camera views); "
                                  "'' = none: the marker's pose only"))
        surfaces = str(declare(self, "surfaces_file", "", "the surfaces file the calibration was fitted with "
                                                          "(a surface above another); '' = none"))
        info_file = str(declare(self, "camera_info_file", "",
                                "camera_info YAML of the camera's intrinsics; '' = from the camera_info topic"))
        side = float(declare(self, "marker_side_mm", 35.0, "the printed marker's black square's side, mm", 5.0, 500.0))
        marker_id = int(declare(self, "marker_id", 7, "the marker's id in DICT_4X4_50", 0, 49))
        self.tip_travel_mm = float(declare(self, "tip_travel_mm", 0.0,
                                           "how far the cup gives before its tip switch closes, mm: a surface's "
                                           "fitted plane is that far below what the camera sees", 0.0, 10.0))
        self.camera_frame = str(declare(self, "camera_frame", "camera_optical",
                                        "frame_id of the marker's pose: the camera's optical frame"))
        self.base_frame = str(declare(self, "base_frame", "Base", "frame_id of the camera's pose: the arm's base "
                                                                  "(the URDF's root; the firmware frame, metres)"))
        device = str(declare(self, "device", "", "a V4L2 camera this node opens itself through OpenCV "
                                                  "(/dev/video0, or its index: 0), or a video file; '' = the image "
                                                  "topic of a camera driver"))
        device_rate = float(declare(self, "device_rate", 15.0, "pictures per second taken from device, Hz", 0.5, 120.0))
        self.spec = MarkerSpec(side_mm=side, marker_id=marker_id)
        self._detector = detector(self.spec)
        self.intrinsics: Intrinsics | None = None
        if info_file:
            try:
                self.intrinsics = read_camera_info(info_file)
            except IntrinsicsError as error:
                raise SystemExit(f"swiftpro_camera: {error}") from None
        self.placement: CameraPlacement | None = None
        if calibration:
            try:
                self.placement = CameraPlacement.load(calibration, surfaces or None)
            except CalibrationError as error:
                raise SystemExit(f"swiftpro_camera: {error}") from None
        self.marker_pub = self.create_publisher(PoseWithCovarianceStamped, MARKER_TOPIC, 10)
        self.corners_pub = self.create_publisher(MarkerCorners, CORNERS_TOPIC, 10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.camera_pub = self.create_publisher(PoseWithCovarianceStamped, CAMERA_POSE_TOPIC, latched)
        self.capture = None
        if device:
            if self.intrinsics is None:
                raise SystemExit("swiftpro_camera: device needs camera_info_file (its intrinsics: "
                                 "swiftpro_calibrate intrinsics writes one)")
            self.capture = open_device(device)
            self._device, self._device_ended = device, False
            self.create_timer(1.0 / device_rate, self._take_picture)
        self.create_subscription(Image, "image", self._on_image, qos_profile_sensor_data)
        self.create_subscription(CameraInfo, "camera_info", self._on_info, qos_profile_sensor_data)
        self.create_service(PixelToPoint, "~/pixel_to_point", answered(self.get_logger(), "pixel_to_point",
                                                                        self._pixel_to_point))
        self.last_detection: Detection | None = None
        self._recent: deque[Detection] = deque(maxlen=POOLED_DETECTIONS)
        if self.placement is not None:
            self._publish_camera_pose()

    def _publish_camera_pose(self) -> None:
        assert self.placement is not None  # called with a calibration
        msg = PoseWithCovarianceStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.base_frame
        fill_pose(msg, self.placement.camera_to_base)
        spread = np.concatenate([self.placement.sigma_position_mm, np.radians(self.placement.sigma_rotation_deg)])
        msg.pose.covariance = pose_covariance_m(np.diag(spread ** 2))
        self.camera_pub.publish(msg)

    def _on_info(self, msg: CameraInfo) -> None:
        if self.intrinsics is not None:
            return  # a file's, or the first message's: a camera's intrinsics do not change while it runs
        try:
            self.intrinsics = intrinsics_of(msg.width, msg.height, list(msg.k), list(msg.d), msg.distortion_model,
                                            "camera_info")
        except IntrinsicsError as error:
            self.get_logger().warning(str(error), throttle_duration_sec=10.0)

    def _take_picture(self) -> None:
        assert self.capture is not None  # the timer runs with a device only
        if self._device_ended:
            return
        ok, frame = self.capture.read()
        if not ok:
            if Path(self._device).is_file():  # a video's end; a camera's missed frame is retried
                self._device_ended = True
                self.get_logger().info(f"no more pictures in {self._device}")
            else:
                self.get_logger().warning(f"{self._device} gave no picture", throttle_duration_sec=5.0)
            return
        grey = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        self._measure(grey, self.get_clock().now().to_msg())

    def _on_image(self, msg: Image) -> None:
        if self.intrinsics is None:
            self.get_logger().warning("a picture but no intrinsics yet: waiting for camera_info (or set "
                                      "camera_info_file)", throttle_duration_sec=10.0)
            return
        try:
            grey = grey_of(msg)
        except ValueError as error:
            self.get_logger().warning(str(error), throttle_duration_sec=10.0)
            return
        self._measure(grey, msg.header.stamp)

    def _measure(self, grey: np.ndarray, stamp) -> None:
        """The marker in one picture: its corners always, its pose when the picture is sharp."""
        assert self.intrinsics is not None  # both callers check
        found = detect(grey, self.intrinsics, self.spec, self._detector)
        if found is None:
            return
        why = blurred(found)
        if not why:
            self._recent.append(found)
            if len(self._recent) >= POOLED_AT_LEAST:
                found = found.with_noise(pooled_noise_px(list(self._recent)))
        self.corners_pub.publish(self._corners_message(stamp, found, measured=not why))
        if why:
            self.get_logger().warning(f"marker seen but not measured: {why}", throttle_duration_sec=5.0)
            return
        self.last_detection = found
        out = PoseWithCovarianceStamped()
        out.header.stamp = stamp
        out.header.frame_id = self.camera_frame
        fill_pose(out, found.marker_in_camera)
        out.pose.covariance = pose_covariance_m(found.covariance)
        self.marker_pub.publish(out)

    def _corners_message(self, stamp, found: Detection, measured: bool) -> MarkerCorners:
        out = MarkerCorners()
        out.header.stamp = stamp
        out.header.frame_id = self.camera_frame
        out.marker_id = int(found.marker_id)
        out.corners_px = [float(v) for v in np.asarray(found.corners_px, dtype=float).ravel()]
        out.noise_px, out.residual_px = float(found.noise_px), float(found.residual_px)
        out.edge_width_px, out.measured = float(found.edge_width_px), measured
        return out

    def _pixel_to_point(self, request: PixelToPoint.Request, response: PixelToPoint.Response) -> PixelToPoint.Response:
        if self.placement is None:
            response.success, response.message = False, ("no camera calibration: start swiftpro_camera with "
                                                         "calibration_file (a calibration from camera views)")
            return response
        if self.intrinsics is None:
            response.success, response.message = False, "no intrinsics yet: no camera_info received (nor a file)"
            return response
        if not (np.isfinite(request.u) and np.isfinite(request.v)):
            response.success, response.message = False, "u and v must be finite pixel coordinates"
            return response
        try:
            seen, pressed, sigma = self.placement.point_on(self.intrinsics, (request.u, request.v),
                                                           request.surface or "table", self.tip_travel_mm)
        except CalibrationError as error:
            response.success, response.message = False, str(error)
            return response
        response.success = True
        response.point.x, response.point.y, response.point.z = (float(v) * MM for v in seen)
        response.x_mm, response.y_mm, response.z_mm = (float(v) for v in pressed)
        response.sigma_mm = sigma
        response.message = (f"pixel ({request.u:g}, {request.v:g}) is on {request.surface or 'table'} at "
                            f"({seen[0]:.2f}, {seen[1]:.2f}, {seen[2]:.2f}) mm, +-{sigma:.2f} mm")
        return response

    def destroy_node(self) -> None:
        if self.capture is not None:
            self.capture.release()
        super().destroy_node()


def main() -> int:
    return run_node(CameraNode)
