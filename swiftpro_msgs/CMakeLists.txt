cmake_minimum_required(VERSION 3.16)
project(swiftpro_msgs NONE)
enable_language(C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/SwiftproState.msg"
  "msg/Position.msg"
  "msg/Angle4th.msg"
  "msg/Status.msg"
  "msg/ButtonEvent.msg"
  "msg/CartesianPath.msg"
  "msg/TrajectoryProgress.msg"
  "msg/MarkerCorners.msg"
  "srv/MoveTo.srv"
  "srv/Calibrate.srv"
  "srv/Probe.srv"
  "srv/SeatTip.srv"
  "srv/PixelToPoint.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
