"""ROS 2 driver, simulator and kinematics for the uArm Swift Pro.

Subpackages that import no ROS module: ``kinematics``, ``protocol``, ``sim`` (the simulated arm's
physics and firmware). ROS plumbing lives in ``nodes``.
"""

__version__ = "0.1.0"
