"""The simulated Swift Pro: its physics, its firmware and its serial port, and a laser tracker; no ROS."""
