"""Kinematics of the uArm Swift Pro; imports no ROS module.

``firmware``: the firmware 3.2.0 model (ideal parallelogram), exactly. ``geometry``: the named
parameters of the real mechanism. ``vector_loop``: the thesis's 4-loop model of the mechanism plus
the base rotation, with parameter derivatives.
"""
