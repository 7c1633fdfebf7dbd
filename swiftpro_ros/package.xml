<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swiftpro_ros</name>
  <version>0.1.0</version>
  <description>ROS 2 driver, simulator, kinematics and calibration for the uArm Swift Pro (nodes compatible with the maker's swiftpro package).</description>
  <maintainer email="maintainers@swiftpro-ros.dev">swiftpro_ros maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <!-- For the follow_joint_trajectory action (MoveIt); without it the driver serves the topics only. -->
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>swiftpro_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>xacro</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
