"""`swiftpro_write_node`: the maker's command topics, turned into checked G-code."""
from __future__ import annotations

from rclpy.node import Node

from swiftpro_msgs.msg import Angle4th, Position, Status
from swiftpro_ros.driver.core import DEFAULT_SPEED_MM_MIN, MAX_SPEED_MM_MIN, MIN_SPEED_MM_MIN, SwiftproDriver
from swiftpro_ros.errors import SwiftproError
from swiftpro_ros.nodes.params import declare


class WriteNode(Node):
    """Subscribes position_write_topic (mm), angle4th_topic (deg), swiftpro_status_topic,
    gripper_topic and pump_topic; refuses unreachable targets before sending, naming the rule."""

    def __init__(self, driver: SwiftproDriver) -> None:
        super().__init__("swiftpro_write_node")
        self.driver = driver
        self.speed = declare(self, "speed", DEFAULT_SPEED_MM_MIN,
                             "average tool speed of position_write_topic moves, mm/min",
                             MIN_SPEED_MM_MIN, MAX_SPEED_MM_MIN)
        self.create_subscription(Position, "position_write_topic", self._position, 10)
        self.create_subscription(Angle4th, "angle4th_topic", self._angle4th, 10)
        self.create_subscription(Status, "swiftpro_status_topic", self._status, 10)
        self.create_subscription(Status, "gripper_topic", self._gripper, 10)
        self.create_subscription(Status, "pump_topic", self._pump, 10)
        self.rejected = 0

    def _guard(self, what: str, action) -> None:
        try:
            action()
        except (SwiftproError, ValueError) as error:
            self.rejected += 1
            self.get_logger().error(f"{what} refused: {error}")

    def _position(self, msg: Position) -> None:
        self._guard("position", lambda: self.driver.move_to(msg.x, msg.y, msg.z, self.speed))

    def _angle4th(self, msg: Angle4th) -> None:
        self._guard("angle4th", lambda: self.driver.set_wrist(msg.angle4th))

    def _status(self, msg: Status) -> None:
        self._guard("status", lambda: self.driver.set_attached(msg.status == 1))

    def _gripper(self, msg: Status) -> None:
        self._guard("gripper", lambda: self.driver.set_gripper(msg.status == 1))

    def _pump(self, msg: Status) -> None:
        self._guard("pump", lambda: self.driver.set_pump(msg.status == 1))
