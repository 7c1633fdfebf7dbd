"""The driver (port owner, write and state nodes) for users with a full ROS 2 install.

ros2 launch swiftpro_ros swift_control.launch.py port:=/dev/ttyACM0 calibration_file:=/path/cal.yaml
Several arms: one launch each, in its own namespace with its own link and joint names:
ros2 launch swiftpro_ros swift_control.launch.py port:=/dev/ttyACM1 namespace:=arm2 frame_prefix:=arm2_
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory("swiftpro_ros")
    return LaunchDescription([
        DeclareLaunchArgument("port", default_value="/dev/ttyACM0", description="serial device of the arm"),
        DeclareLaunchArgument("calibration_file", default_value="", description="calibrated geometry YAML"),
        DeclareLaunchArgument("namespace", default_value="", description="the arm's namespace (several arms)"),
        DeclareLaunchArgument("frame_prefix", default_value="",
                              description="before every link and joint name (several arms), e.g. arm2_"),
        Node(package="swiftpro_ros", executable="swiftpro_bringup", output="screen",
             namespace=LaunchConfiguration("namespace"),
             parameters=[os.path.join(share, "config", "swiftpro.yaml"),
                         {"port": LaunchConfiguration("port"),
                          "calibration_file": LaunchConfiguration("calibration_file"),
                          "frame_prefix": LaunchConfiguration("frame_prefix")}]),
    ])
