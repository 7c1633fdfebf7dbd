"""The maker's helper roles, kept for users of the old setup.

`swiftpro_moveit_node`: JointState (e.g. MoveIt's fake controller) -> firmware FK -> Position on
position_write_topic, only when the target changed, at most ``max_rate`` per second.
`swiftpro_rviz_node`: SwiftproState -> firmware IK -> /joint_states of every URDF joint.
"""
from __future__ import annotations

import math
import time

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from swiftpro_msgs.msg import Position, SwiftproState
from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.kinematics.joints import JOINT_NAMES, joint_positions
from swiftpro_ros.nodes.params import declare
from swiftpro_ros.nodes.runner import run_node


def firmware_angles_from_joints(joint1: float, joint2: float, joint3: float) -> tuple[float, float, float]:
    """URDF Joint1..3 (rad) of the nominal arm -> firmware B, L, R (deg)."""
    return math.degrees(joint1) + 90.0, math.degrees(joint2), -math.degrees(joint2 + joint3)


class MoveitNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("swiftpro_moveit_node", **node_options)
        topic = declare(self, "joint_topic", "move_group/fake_controller_joint_states", "JointState input topic")
        self.min_change = declare(self, "min_change", 0.05, "smallest target change that is sent, mm", 0.0, 100.0)
        self.max_rate = declare(self, "max_rate", 10.0, "most targets sent per second, Hz", 0.1, 100.0)
        self.mode = Mode(declare(self, "mode", 0, "end-effector mode: 0 normal, 1 laser, 2 3D print, 3 pen", 0, 3))
        self.publisher = self.create_publisher(Position, "position_write_topic", 10)
        self.create_subscription(JointState, topic, self._on_joints, 10)
        self.last_sent: np.ndarray | None = None
        self.last_time = 0.0
        self.sent = 0

    def _on_joints(self, msg: JointState) -> None:
        positions = dict(zip(msg.name, msg.position))
        if not all(name in positions for name in ("Joint1", "Joint2", "Joint3")):
            return
        b, l, r = firmware_angles_from_joints(positions["Joint1"], positions["Joint2"], positions["Joint3"])
        target = np.array(firmware.fk(b, l, r, self.mode), dtype=float).ravel()
        now = time.monotonic()
        if self.last_sent is not None and (np.max(np.abs(target - self.last_sent)) < self.min_change
                                           or now - self.last_time < 1.0 / self.max_rate):
            return
        self.last_sent, self.last_time = target, now
        self.sent += 1
        self.publisher.publish(Position(x=float(target[0]), y=float(target[1]), z=float(target[2])))


class RvizNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("swiftpro_rviz_node", **node_options)
        self.mode = Mode(declare(self, "mode", 0, "end-effector mode: 0 normal, 1 laser, 2 3D print, 3 pen", 0, 3))
        self.geometry = Geometry.nominal(self.mode)
        self.publisher = self.create_publisher(JointState, "joint_states", 10)
        self.create_subscription(SwiftproState, "SwiftproState_topic", self._on_state, 10)

    def _on_state(self, msg: SwiftproState) -> None:
        b, l, r = (float(a) for a in firmware.ik(msg.x, msg.y, msg.z, self.mode))
        try:
            solution = vector_loop.solve(self.geometry, b, l, r, toggle_slack_mm=vector_loop.TOGGLE_SLACK_MM)
        except LoopClosureError as error:
            self.get_logger().warning(f"cannot show this state: {error}", throttle_duration_sec=5.0)
            return
        joints = JointState(name=list(JOINT_NAMES))
        joints.header.stamp = self.get_clock().now().to_msg()
        joints.position = [float(q) for q in joint_positions(self.geometry, solution, b, l, r)[0]]
        self.publisher.publish(joints)


def moveit_main() -> int:
    return run_node(MoveitNode)


def rviz_main() -> int:
    return run_node(RvizNode)
