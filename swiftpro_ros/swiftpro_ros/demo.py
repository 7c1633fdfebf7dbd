"""`make demo`: what the project can show end to end so far.

Foundation stage: two nodes in separate processes exchange swiftpro_msgs/SwiftproState over DDS
(this process publishes, a `swiftpro_echo` process prints what it receives).
"""
from __future__ import annotations

import math
import sys
import time

from swiftpro_ros.processes import ChildProcesses, python_module

MESSAGES = 5


def main() -> int:
    import rclpy
    from swiftpro_msgs.msg import SwiftproState

    print("swiftpro_ros demo (foundation stage): two processes exchange SwiftproState over DDS.")
    print("The simulator, driver and calibration steps are added by the issues that build them.\n")
    with ChildProcesses() as children:
        echo = children.start(python_module(
            "swiftpro_ros.nodes.echo_node", "--count", str(MESSAGES), "--timeout", "30"))
        rclpy.init()
        node = rclpy.create_node("swiftpro_demo_publisher")
        publisher = node.create_publisher(SwiftproState, "SwiftproState_topic", 10)
        try:
            step = 0
            deadline = time.monotonic() + 35.0
            while echo.poll() is None and time.monotonic() < deadline:
                msg = SwiftproState()
                msg.motor_angle1 = 90.0 + 10.0 * math.sin(step / 5.0)
                msg.motor_angle2, msg.motor_angle3, msg.motor_angle4 = 60.0, 30.0, 90.0
                msg.swiftpro_status = 1
                publisher.publish(msg)
                step += 1
                rclpy.spin_once(node, timeout_sec=0.1)
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
        code = echo.wait(timeout=5)
    if code != 0:
        print("demo: the echo process did not receive the messages", file=sys.stderr)
        return 1
    print(f"\ndemo: {MESSAGES} SwiftproState messages crossed from one process to another over DDS.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
