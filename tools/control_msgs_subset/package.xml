<?xml version="1.0"?>
<package format="3">
  <!-- FollowJointTrajectory and the two messages it uses, as ros-controls/control_msgs 5.8.0
       (jazzy) defines them: the same fields, types and constants, so the same type hashes
       (tests/test_interfaces_over_dds.py compares them); the files' text is this project's. Built
       by tools/build_msgs.sh only where no control_msgs is importable (the PyPI venv), so the
       driver's FollowJointTrajectory action can be tested with a real action client. -->
  <name>control_msgs</name>
  <version>5.8.0</version>
  <description>FollowJointTrajectory as control_msgs 5.8.0 defines it (a subset, for the venv's tests)</description>
  <maintainer email="maintainers@swiftpro-ros.dev">swiftpro_ros maintainers</maintainer>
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
