<?xml version="1.0"?>
<package format="3">
  <!-- A subset of ros-controls/control_msgs 5.8.0 (jazzy branch, f901df2): FollowJointTrajectory and
       the two messages it uses, unchanged, so its type hash is the real one. Built by
       tools/build_msgs.sh only where no control_msgs is importable (the PyPI venv), so the driver's
       FollowJointTrajectory action can be tested with a real action client. BSD-3-Clause: LICENSE. -->
  <name>control_msgs</name>
  <version>5.8.0</version>
  <description>FollowJointTrajectory from control_msgs 5.8.0 (a subset, for the venv's tests)</description>
  <maintainer email="bence.magyar.robotics@gmail.com">Bence Magyar</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>action_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>trajectory_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
