"""The driver plus RViz showing /robot_description and /joint_states (needs rviz2 installed).

ros2 launch swiftpro_ros pro_display.launch.py port:=/dev/ttyACM0
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory("swiftpro_ros")
    control = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(os.path.join(share, "launch", "swift_control.launch.py")),
        launch_arguments={"port": LaunchConfiguration("port")}.items())
    # robot_state_publisher turns /joint_states + /robot_description into TF for RViz.
    return LaunchDescription([
        DeclareLaunchArgument("port", default_value="/dev/ttyACM0"),
        control,
        Node(package="robot_state_publisher", executable="robot_state_publisher",
             parameters=[{"robot_description": ""}], arguments=["--ros-args", "-p", "use_sim_time:=false"]),
        Node(package="rviz2", executable="rviz2", output="screen"),
    ])
