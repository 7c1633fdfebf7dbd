"""The driver's core: the arm's state, commands with reach checks, and calibration in the loop; no ROS."""
