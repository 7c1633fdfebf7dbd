"""`swiftpro_recorder`: pairs the arm's reported angles with tracker points, keeps still poses,
and writes an MCAP recording (rosbag2) and a CSV the calibration reads."""
from __future__ import annotations

import sys
import threading
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.parameter import Parameter as RclpyParameter
from std_srvs.srv import Trigger

from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.pairing import MIN_STILL_S, STILL_TOLERANCE_DEG, Samples, pair
from swiftpro_calibration.recording import RecordingWriter
from swiftpro_msgs.msg import SwiftproState
from swiftpro_ros.files import write_atomic
from swiftpro_ros.nodes.edge import answered
from swiftpro_ros.nodes.params import declare
from swiftpro_ros.nodes.runner import run_node


class RecorderNode(Node):
    """Records ``SwiftproState_topic`` and ``tracker/point`` until ``~/finish`` is called."""

    def __init__(self, **node_options) -> None:
        super().__init__("swiftpro_recorder", **node_options)
        # Absolute, and said so in the parameter: the calibration node reads it to find the last recording.
        self.output_dir = Path(declare(self, "output_dir", "recording",
                                       "folder for the MCAP recording and poses.csv")).resolve()
        self.set_parameters([RclpyParameter("output_dir", RclpyParameter.Type.STRING, str(self.output_dir))])
        self.tolerance = declare(self, "still_tolerance", STILL_TOLERANCE_DEG,
                                 "angles within this of a pose's first reading count as still, deg", 0.0, 5.0)
        self.min_still = declare(self, "min_still", MIN_STILL_S, "seconds a pose must hold to be kept, s", 0.05, 60.0)
        self._lock = threading.Lock()
        self._angles: list[tuple[float, float, float, float]] = []
        self._points: list[tuple[float, float, float, float]] = []
        bag = self.output_dir / "recording"
        if bag.exists():
            raise SystemExit(f"swiftpro_recorder: {bag} exists already; choose another output_dir")
        self.output_dir.mkdir(parents=True, exist_ok=True)
        self.writer: RecordingWriter | None = RecordingWriter(bag)
        self.create_subscription(SwiftproState, "SwiftproState_topic", self._on_state, 50)
        self.create_subscription(PointStamped, "tracker/point", self._on_point, 200)
        self.create_service(Trigger, "~/finish", answered(self.get_logger(), "finish", self._finish))
        self.get_logger().info(f"recording into {bag}")

    def _on_state(self, msg: SwiftproState) -> None:
        # SwiftproState (the maker's message) has no header: stamp it on arrival.
        stamp = self.get_clock().now().nanoseconds
        with self._lock:
            if self.writer is None:
                return
            self._angles.append((stamp * 1e-9, msg.motor_angle1, msg.motor_angle2, msg.motor_angle3))
            self.writer.write_state(stamp, (msg.motor_angle1, msg.motor_angle2, msg.motor_angle3, msg.motor_angle4),
                                    (msg.x, msg.y, msg.z))

    def _on_point(self, msg: PointStamped) -> None:
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        with self._lock:
            if self.writer is None:
                return
            self._points.append((stamp * 1e-9, msg.point.x * 1000.0, msg.point.y * 1000.0, msg.point.z * 1000.0))
            self.writer.write_point(stamp, (msg.point.x, msg.point.y, msg.point.z), msg.header.frame_id)

    def finish(self) -> str:
        """Close the recording and write poses.csv; returns a one-line summary."""
        with self._lock:
            if self.writer is None:
                raise CalibrationError("the recording is already finished")
            self.writer.close()
            self.writer = None
            samples = Samples(np.array(self._angles).reshape(-1, 4), np.array(self._points).reshape(-1, 4))
        poses = pair(samples, self.tolerance, self.min_still)
        csv_path = write_atomic(self.output_dir / "poses.csv", poses.to_csv())
        return (f"{len(poses)} still poses from {len(samples.angles)} angle readings and {len(samples.points)} "
                f"tracker points: {csv_path} (recording {self.output_dir / 'recording'})")

    def _finish(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        try:
            response.message, response.success = self.finish(), True
        except CalibrationError as error:
            response.message, response.success = str(error), False
        self.get_logger().info(response.message)
        return response


def _finish_on_exit(node: RecorderNode) -> None:
    """Stopped before ~/finish: still close the recording and write what was recorded."""
    if node.writer is not None:
        try:
            print(f"swiftpro_recorder: {node.finish()}", file=sys.stderr)
        except CalibrationError as error:
            print(f"swiftpro_recorder: {error}", file=sys.stderr)


def main() -> int:
    return run_node(RecorderNode, on_exit=_finish_on_exit)
