"""Kinematic calibration of the uArm Swift Pro's vector-loop model; imports no ROS module."""
