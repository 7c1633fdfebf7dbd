"""The driver plus robot_state_publisher (TF) and RViz, for users with a full ROS 2 install.

ros2 launch swiftpro_ros pro_display.launch.py port:=/dev/ttyACM0 [namespace:=arm2 frame_prefix:=arm2_]
The driver publishes /joint_states (every joint, passive ones included) and /robot_description;
robot_state_publisher turns them into TF for RViz (add a RobotModel display on /robot_description).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import Command, LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory("swiftpro_ros")
    geometry, namespace, prefix = (LaunchConfiguration(n) for n in ("geometry", "namespace", "frame_prefix"))
    # The URDF's names carry the prefix already: robot_state_publisher adds none of its own.
    description = ParameterValue(
        Command(["xacro ", os.path.join(share, "urdf", "swiftpro.urdf.xacro"), " geometry:=", geometry,
                 " prefix:=", prefix]),
        value_type=str)
    control = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(os.path.join(share, "launch", "swift_control.launch.py")),
        launch_arguments={"port": LaunchConfiguration("port"), "namespace": namespace,
                          "frame_prefix": prefix}.items())
    return LaunchDescription([
        DeclareLaunchArgument("port", default_value="/dev/ttyACM0"),
        DeclareLaunchArgument("geometry", default_value=os.path.join(share, "config", "nominal_geometry.yaml")),
        DeclareLaunchArgument("namespace", default_value="", description="the arm's namespace (several arms)"),
        DeclareLaunchArgument("frame_prefix", default_value="", description="before every link and joint name"),
        control,
        Node(package="robot_state_publisher", executable="robot_state_publisher", namespace=namespace,
             parameters=[{"robot_description": description}]),
        Node(package="rviz2", executable="rviz2", output="screen"),
    ])
