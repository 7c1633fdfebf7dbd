"""The Swift Pro's serial protocol (firmware 3.2.0): command lines, replies and reports; no ROS."""
