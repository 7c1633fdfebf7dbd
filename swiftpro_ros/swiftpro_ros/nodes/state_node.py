"""`swiftpro_state_node`: SwiftproState_topic, /joint_states and /robot_description from what the arm reports."""
from __future__ import annotations

import math
import re

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from swiftpro_msgs.msg import SwiftproState
from swiftpro_ros.driver.core import ArmState, SwiftproDriver
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.joints import JOINT_NAMES, joint_positions
from swiftpro_ros.kinematics.urdf import expand_urdf
from swiftpro_ros.nodes.params import declare

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
FRAME_PREFIX = re.compile(r"[A-Za-z0-9_/]*")


def state_message(state: ArmState) -> SwiftproState:
    """The maker's message: degrees and millimetres."""
    return SwiftproState(motor_angle1=state.base_deg, motor_angle2=state.left_deg, motor_angle3=state.right_deg,
                         motor_angle4=state.wrist_deg, x=state.x_mm, y=state.y_mm, z=state.z_mm,
                         pump=int(state.pump), swiftpro_status=int(state.attached), gripper=int(state.gripper))


class StateNode(Node):
    """Publishes at ``rate`` Hz once the arm has reported its position."""

    def __init__(self, driver: SwiftproDriver) -> None:
        super().__init__("swiftpro_state_node")
        self.driver = driver
        rate = declare(self, "rate", 20.0, "publishing rate of SwiftproState_topic and /joint_states, Hz", 0.5, 200.0)
        self.prefix = declare(self, "frame_prefix", "", "put before every link and joint name of robot_description "
                              "and joint_states, so several arms' models coexist (e.g. arm1_); empty = none")
        if not FRAME_PREFIX.fullmatch(self.prefix):
            raise SystemExit(f"swiftpro_state_node: parameter frame_prefix: {self.prefix!r} may hold only letters, "
                             "digits, _ and /")
        self.joint_names = [self.prefix + name for name in JOINT_NAMES]
        self.state_pub = self.create_publisher(SwiftproState, "SwiftproState_topic", 10)
        self.joint_pub = self.create_publisher(JointState, "joint_states", 10)
        self.description_pub = self.create_publisher(String, "robot_description", LATCHED)
        self.publish_description(driver.model)
        self.create_timer(1.0 / rate, self._publish)

    def publish_description(self, model: ArmModel) -> None:
        self.description_pub.publish(String(data=expand_urdf(model.geometry, prefix=self.prefix)))

    def _publish(self) -> None:
        state = self.driver.state
        if not state.valid:
            return
        self.state_pub.publish(state_message(state))
        model = self.driver.model
        geometry = model.geometry
        b, l, r = model.joint_angles(state.base_deg, state.left_deg, state.right_deg)
        try:
            solution = vector_loop.solve(geometry, b, l, r, toggle_slack_mm=vector_loop.TOGGLE_SLACK_MM)
        except LoopClosureError as error:
            self.get_logger().warning(f"no joint states for this pose: {error}", throttle_duration_sec=5.0)
            return
        joints = JointState(name=self.joint_names)
        joints.header.stamp = self.get_clock().now().to_msg()
        joints.position = [float(q) for q in joint_positions(geometry, solution, b, l, r)[0]]
        if all(math.isfinite(q) for q in joints.position):
            self.joint_pub.publish(joints)
