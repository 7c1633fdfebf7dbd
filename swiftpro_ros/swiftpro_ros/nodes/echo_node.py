"""`swiftpro_echo`: print SwiftproState messages, for machines without `ros2 topic echo`."""
import argparse
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from swiftpro_msgs.msg import SwiftproState
from swiftpro_ros.arguments import split_ros_args
from swiftpro_ros.processes import ending_within


def format_state(msg: SwiftproState) -> str:
    return (
        f"angles B={msg.motor_angle1:.2f} L={msg.motor_angle2:.2f} R={msg.motor_angle3:.2f} "
        f"W={msg.motor_angle4:.2f} deg  tool x={msg.x:.2f} y={msg.y:.2f} z={msg.z:.2f} mm  "
        f"pump={msg.pump} attached={msg.swiftpro_status} gripper={msg.gripper}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="swiftpro_echo", description="Print swiftpro_msgs/SwiftproState messages.")
    parser.add_argument("--topic", default="SwiftproState_topic")
    parser.add_argument("--count", type=int, default=0, help="exit after this many (0 = run until Ctrl-C)")
    parser.add_argument("--timeout", type=float, default=0.0, help="give up after this many seconds (0 = never)")
    ours, ros_args = split_ros_args(argv)
    args = parser.parse_args(ours)
    rclpy.init(args=[sys.argv[0], *ros_args])
    node = Node("swiftpro_echo")
    received = 0

    def on_state(msg: SwiftproState) -> None:
        nonlocal received
        received += 1
        print(format_state(msg), flush=True)

    node.create_subscription(SwiftproState, args.topic, on_state, 10)
    deadline = node.get_clock().now().nanoseconds + int(args.timeout * 1e9)
    try:
        while rclpy.ok() and (args.count == 0 or received < args.count):
            rclpy.spin_once(node, timeout_sec=0.1)
            if args.timeout and node.get_clock().now().nanoseconds > deadline:
                print(f"swiftpro_echo: got {received} of {args.count} messages on "
                      f"{args.topic} within {args.timeout} s", file=sys.stderr)
                return 1
    except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C, or SIGTERM through rclpy's handler
        pass
    except Exception:
        if rclpy.ok():
            raise
        # the signal's shutdown came between rclpy.ok() and the wait: the end all the same
    finally:
        with ending_within("swiftpro_echo"):
            node.destroy_node()
            rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
