"""control_msgs/FollowJointTrajectory, as MoveIt sends a plan, over DDS with a real action client:
`swiftpro_bringup` (its own process, real time, 3.2.0 simulated arm) follows the goal, gives
feedback, refuses a goal it cannot follow, and a cancel stops the arm."""
import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory
from rclpy.action import ActionClient
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from helpers.bringup import bringup, wait_first_state
from helpers.ros import ros_node, spin_until
from swiftpro_ros.driver.trajectory import DRIVEN_JOINTS
from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.kinematics.joints import JOINT_NAMES, joint_positions
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("action")
    arm = SimulatedArm(time_scale=1.0)
    with SimulatedPort(arm, tmp / "ttySwiftPro", line_timing=True) as port, \
            bringup(port.link_path, tmp / "bringup.log", "report_rate:=50.0"), \
            ros_node("action_tester") as (node, executor):
        client = ActionClient(node, FollowJointTrajectory, "swiftpro_driver/follow_joint_trajectory")
        spin_until(executor, client.server_is_ready, 30.0, "the follow_joint_trajectory action server")
        wait_first_state(node, executor)
        yield arm, node, executor, client, port


def goal_to(angles_list, seconds_list, names=DRIVEN_JOINTS) -> FollowJointTrajectory.Goal:
    g = Geometry.nominal()
    goal = FollowJointTrajectory.Goal()
    goal.trajectory = JointTrajectory(joint_names=list(names))
    for angles, seconds in zip(angles_list, seconds_list):
        a = np.atleast_2d(np.asarray(angles, dtype=float))
        values = joint_positions(g, vector_loop.solve(g, *a.T), *a.T)[0]
        point = JointTrajectoryPoint(positions=[float(values[JOINT_NAMES.index(n)]) for n in DRIVEN_JOINTS],
                                     time_from_start=Duration(sec=int(seconds), nanosec=int((seconds % 1) * 1e9)))
        goal.trajectory.points.append(point)
    return goal


def send(executor, client, goal, feedback=None):
    future = client.send_goal_async(goal, feedback_callback=feedback)
    spin_until(executor, future.done, 20.0, "the goal's acceptance")
    return future.result()


def test_a_goal_is_followed_with_feedback_and_succeeds(rig):
    arm, node, executor, client, port = rig
    start = arm.encoder_angles()
    end = start + [-12.0, -6.0, 5.0]
    feedback = []
    handle = send(executor, client, goal_to([start + [-6.0, -3.0, 2.5], end], [1.0, 2.0]), feedback.append)
    assert handle.accepted
    result = handle.get_result_async()
    spin_until(executor, result.done, 30.0, "the goal's result")
    assert result.result().result.error_code == FollowJointTrajectory.Result.SUCCESSFUL, \
        result.result().result.error_string
    assert len(feedback) >= 5
    last = feedback[-1].feedback
    assert list(last.joint_names) == list(DRIVEN_JOINTS)
    assert max(abs(e) for e in last.error.positions) < 0.05  # rad
    assert arm.encoder_angles() == pytest.approx(end, abs=0.2)


def test_a_goal_naming_other_joints_is_refused_as_invalid_joints(rig):
    arm, node, executor, client, port = rig
    before = arm.commanded_angles()
    goal = goal_to([arm.encoder_angles()], [1.0], names=("Joint1", "Joint2", "Joint3"))
    handle = send(executor, client, goal)
    result = handle.get_result_async()
    spin_until(executor, result.done, 20.0, "the refusal")
    assert result.result().result.error_code == FollowJointTrajectory.Result.INVALID_JOINTS
    assert "Joint5" in result.result().result.error_string
    assert arm.commanded_angles() == pytest.approx(before)


def test_cancelling_a_goal_stops_the_arm_short_of_its_end(rig):
    arm, node, executor, client, port = rig
    start = arm.encoder_angles()
    handle = send(executor, client, goal_to([start + [40.0, 0.0, 0.0]], [4.0]))
    spin_until(executor, lambda: abs(arm.encoder_angles()[0] - start[0]) > 3.0, 10.0, "the arm under way")
    port.line_log = []
    cancel = handle.cancel_goal_async()
    spin_until(executor, cancel.done, 20.0, "the cancel's answer")
    result = handle.get_result_async()
    spin_until(executor, result.done, 20.0, "the cancelled goal's result")
    spin_until(executor, lambda: not arm.is_moving(), 10.0, "the arm at rest")
    assert abs(arm.encoder_angles()[0] - start[0]) < 30.0
    assert any(line.endswith("M2000") for _, line in port.line_log)  # a quick stop, not only no more moves
