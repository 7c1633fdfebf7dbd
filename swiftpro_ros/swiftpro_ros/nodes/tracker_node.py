"""ROS wrapper of the simulated laser tracker: publishes the measured tool point as PointStamped."""
from __future__ import annotations

from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from swiftpro_ros.nodes.edge import quietly
from swiftpro_ros.sim.tracker import LaserTracker

TOPIC = "tracker/point"


class TrackerNode(Node):
    """Publishes ``tracker/point`` (geometry_msgs/PointStamped, metres, REP 103) at ``rate_hz``."""

    def __init__(self, tracker: LaserTracker, rate_hz: float = 50.0, frame_id: str = "tracker") -> None:
        super().__init__("swiftpro_tracker")
        self.tracker = tracker
        rate = self.declare_parameter(
            "rate_hz", rate_hz, ParameterDescriptor(description="measurement rate, Hz")).value
        self.frame_id = self.declare_parameter(
            "frame_id", frame_id, ParameterDescriptor(description="frame of the measured points")).value
        if rate <= 0:
            raise ValueError("tracker rate_hz must be positive")
        self.publisher = self.create_publisher(PointStamped, TOPIC, 50)
        self.create_timer(1.0 / rate, self._measure)

    def _measure(self) -> None:
        measurement = self.tracker.measure()
        if measurement is None:
            self.get_logger().warning("no measurement: the simulated arm is where its true linkage cannot close",
                                      throttle_duration_sec=5.0)
            return
        msg = PointStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.frame_id
        msg.point.x, msg.point.y, msg.point.z = (float(v) / 1000.0 for v in measurement.point_mm)
        # Ctrl-C can shut the context down while this timer runs: then there is nobody to tell.
        quietly(self.get_logger(), "publishing the tracker's point", lambda: self.publisher.publish(msg),
                self.context.ok)
