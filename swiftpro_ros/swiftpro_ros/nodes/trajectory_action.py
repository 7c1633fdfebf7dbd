"""``control_msgs/FollowJointTrajectory`` on ``swiftpro_driver/follow_joint_trajectory``: how MoveIt
executes a plan (its ``FollowJointTrajectory`` controller type). Served only where control_msgs is
importable; a goal is checked whole, then followed like ``~/joint_trajectory``; a new goal replaces
the running one (as ros2_controllers' joint trajectory controller does); cancel stops the arm."""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from swiftpro_ros.driver import trajectory
from swiftpro_ros.driver.following import Outcome
from swiftpro_ros.errors import SwiftproError
from swiftpro_ros.protocol.pending import CommandError

if TYPE_CHECKING:
    from swiftpro_ros.nodes.driver_node import DriverNode

FEEDBACK_PERIOD_S = 0.1

try:
    from control_msgs.action import FollowJointTrajectory
except ImportError:  # no control_msgs here (the PyPI install): the topics remain
    FollowJointTrajectory = None


def serve(node: DriverNode, group) -> object | None:
    """The action server, or None where control_msgs is not importable."""
    if FollowJointTrajectory is None:
        node.get_logger().info("control_msgs is not importable: no follow_joint_trajectory action "
                               "(the joint_trajectory topic takes the same trajectories)")
        return None
    from rclpy.action import ActionServer, CancelResponse, GoalResponse

    return ActionServer(node, FollowJointTrajectory, "~/follow_joint_trajectory",
                        execute_callback=lambda goal: _execute(node, goal),
                        goal_callback=lambda request: GoalResponse.ACCEPT,
                        cancel_callback=lambda goal: CancelResponse.ACCEPT, callback_group=group)


def urdf_values(node: DriverNode) -> list[float]:
    """Joint1, Joint2, Joint5 (rad) of the angles the arm reports now, by the driver's model."""
    state, model = node.driver.state, node.driver.model
    joints = model.joint_angles(state.base_deg, state.left_deg, state.right_deg)
    return [float(v) for v in trajectory.urdf_values(model, joints)[0]]


def _desired(goal_trajectory, order: list[int], elapsed: float) -> list[float]:
    """The goal's positions at ``elapsed`` s (straight between its points), in DRIVEN_JOINTS order."""
    times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in goal_trajectory.points]
    positions = np.array([list(p.positions) for p in goal_trajectory.points])[:, order]
    return [float(np.interp(elapsed, times, positions[:, k])) for k in range(positions.shape[1])]


def _execute(node: DriverNode, goal_handle):
    from trajectory_msgs.msg import JointTrajectoryPoint

    result = FollowJointTrajectory.Result()
    goal = goal_handle.request
    try:
        order = trajectory.joint_order(list(goal.trajectory.joint_names), node.joint_prefix)
        job = node.start_path(node.joint_path(goal.trajectory))
    except (CommandError, SwiftproError, ValueError) as error:
        invalid_names = "driven joints" in str(error)
        result.error_code = result.INVALID_JOINTS if invalid_names else result.INVALID_GOAL
        result.error_string = str(error)
        node.get_logger().error(f"follow_joint_trajectory refused: {error}")
        goal_handle.abort()
        return result
    names = [node.joint_prefix + n for n in trajectory.DRIVEN_JOINTS]
    while not job.done.wait(FEEDBACK_PERIOD_S):
        if goal_handle.is_cancel_requested:
            node.follower.stop()
            node.driver.stop().wait(5.0)
            job.wait(10.0)
            goal_handle.canceled()
            result.error_string = "cancelled: the arm was stopped"
            return result
        if not goal_handle.is_active:  # replaced by a newer goal
            break
        elapsed = time.monotonic() - job.start
        desired, actual = _desired(goal.trajectory, order, elapsed), urdf_values(node)
        feedback = FollowJointTrajectory.Feedback(joint_names=names)
        feedback.desired = JointTrajectoryPoint(positions=desired)
        feedback.actual = JointTrajectoryPoint(positions=actual)
        feedback.error = JointTrajectoryPoint(positions=[a - d for a, d in zip(actual, desired)])
        feedback.header.stamp = node.get_clock().now().to_msg()
        goal_handle.publish_feedback(feedback)
    job.wait(30.0)
    if job.outcome is Outcome.SUCCEEDED:
        result.error_code = result.SUCCESSFUL
        goal_handle.succeed()
    else:
        result.error_code = result.PATH_TOLERANCE_VIOLATED
        result.error_string = f"{job.outcome.value}: {job.message}"
        goal_handle.abort()
    return result
