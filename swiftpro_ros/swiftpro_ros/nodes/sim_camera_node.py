"""ROS wrapper of the simulated webcam (``swiftpro_sim --camera``): pictures of the holder's marker
where the simulated arm truly holds it, as any ROS camera driver publishes them."""
from __future__ import annotations

from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image

from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.nodes.edge import quietly
from swiftpro_ros.nodes.params import declare
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.camera import SimulatedCamera
from swiftpro_ros.sim.camera_scene import WristServo, true_marker_poses

IMAGE_TOPIC = "image"
INFO_TOPIC = "camera_info"


class SimCameraNode(Node):
    """Publishes ``image`` (sensor_msgs/Image, mono8) and ``camera_info`` (the true lens's
    intrinsics, plumb_bob) at ``rate_hz``, frame ``camera_optical``."""

    def __init__(self, arm: SimulatedArm, camera: SimulatedCamera, servo: WristServo, rate_hz: float = 5.0,
                 **node_options) -> None:
        super().__init__("swiftpro_sim_camera", **node_options)
        self.arm, self.camera, self.servo = arm, camera, servo
        rate = float(declare(self, "rate_hz", rate_hz, "pictures per second", 0.1, 60.0))
        self.frame_id = str(declare(self, "frame_id", "camera_optical", "frame_id of the pictures"))
        self.image_pub = self.create_publisher(Image, IMAGE_TOPIC, qos_profile_sensor_data)
        self.info_pub = self.create_publisher(CameraInfo, INFO_TOPIC, qos_profile_sensor_data)
        self.create_timer(1.0 / rate, self._shoot)

    def _shoot(self) -> None:
        try:
            marker = true_marker_poses(self.arm.geometry, self.arm.joint_angles()[None], self.arm.errors,
                                       [self.arm.wrist_pot_deg], self.servo)[0]
        except LoopClosureError:
            marker = None  # where the true linkage cannot close there is no pose to draw: an empty table
        picture = self.camera.render(marker)
        stamp = self.get_clock().now().to_msg()
        image = Image(height=picture.shape[0], width=picture.shape[1], encoding="mono8", is_bigendian=0,
                      step=picture.shape[1], data=picture.tobytes())
        image.header.stamp, image.header.frame_id = stamp, self.frame_id
        quietly(self.get_logger(), "publishing a picture", lambda: self._publish(image, stamp), self.context.ok)

    def _publish(self, image: Image, stamp: Time) -> None:
        lens = self.camera.intrinsics
        info = CameraInfo(height=lens.height, width=lens.width, distortion_model="plumb_bob", d=list(lens.dist),
                          k=[float(v) for v in lens.matrix.ravel()],
                          r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                          p=[lens.fx, 0.0, lens.cx, 0.0, 0.0, lens.fy, lens.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
        info.header.stamp, info.header.frame_id = stamp, self.frame_id
        self.info_pub.publish(info)
        self.image_pub.publish(image)
