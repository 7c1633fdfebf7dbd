"""Trajectories over DDS: `swiftpro_bringup` in its own process follows a JointTrajectory and a
CartesianPath on the simulated arm (real time, 3.2.0), says how it goes on ~/trajectory_progress,
and refuses a trajectory it cannot follow before anything moves."""
import subprocess
import sys

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from helpers.bringup import bringup, wait_first_state
from helpers.ros import Inbox, ros_node, spin_until
from swiftpro_msgs.msg import CartesianPath, TrajectoryProgress
from swiftpro_ros.driver.trajectory import DRIVEN_JOINTS
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.kinematics.joints import JOINT_NAMES, joint_positions
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort

PROGRESS = "swiftpro_driver/trajectory_progress"


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("trajectories")
    arm = SimulatedArm(time_scale=1.0)
    with SimulatedPort(arm, tmp / "ttySwiftPro", line_timing=True) as port, \
            bringup(port.link_path, tmp / "bringup.log", "report_rate:=50.0"), \
            ros_node("trajectory_tester") as (node, executor):
        inbox = Inbox(node, TrajectoryProgress, PROGRESS)
        joints = node.create_publisher(JointTrajectory, "swiftpro_driver/joint_trajectory", 10)
        cartesian = node.create_publisher(CartesianPath, "swiftpro_driver/cartesian_path", 10)
        spin_until(executor, lambda: joints.get_subscription_count() and cartesian.get_subscription_count(),
                   30.0, "the driver's trajectory subscriptions")
        wait_first_state(node, executor)
        yield arm, node, executor, inbox, joints, cartesian


def ended(inbox: Inbox) -> list[TrajectoryProgress]:
    return [m for m in inbox.messages if m.state != "running"]


def duration(seconds: float) -> Duration:
    return Duration(sec=int(seconds), nanosec=int(round((seconds % 1) * 1e9)))


def urdf_values(angles) -> list[float]:
    g = Geometry.nominal()
    a = np.atleast_2d(np.asarray(angles, dtype=float))
    values = joint_positions(g, vector_loop.solve(g, *a.T), *a.T)[0]
    return [float(values[JOINT_NAMES.index(n)]) for n in DRIVEN_JOINTS]


def test_a_joint_trajectory_is_followed_and_its_progress_published(rig):
    arm, node, executor, inbox, joints, _ = rig
    inbox.clear()
    start = arm.encoder_angles()
    goal = start + np.array([-15.0, -8.0, 6.0])
    msg = JointTrajectory(joint_names=list(DRIVEN_JOINTS))
    msg.points = [JointTrajectoryPoint(positions=urdf_values(goal), time_from_start=duration(2.0))]
    joints.publish(msg)
    spin_until(executor, lambda: ended(inbox), 20.0, "the trajectory's end on the progress topic")
    final = ended(inbox)[0]
    assert final.state == "succeeded", final.message
    running = [m for m in inbox.messages if m.state == "running"]
    assert len(running) > 20 and running[-1].elapsed > 1.5
    assert max(m.path_deviation for m in running) < 0.002  # metres
    assert arm.encoder_angles() == pytest.approx(goal, abs=0.2)


def test_a_cartesian_path_in_metres_is_followed(rig):
    arm, node, executor, inbox, _, cartesian = rig
    inbox.clear()
    here = np.ravel(firmware.fk(*arm.encoder_angles()))
    goal = here + [25.0, -20.0, 15.0]
    msg = CartesianPath(points=[Point(x=float(v[0]) / 1000, y=float(v[1]) / 1000, z=float(v[2]) / 1000)
                                for v in (here, goal)], time_from_start=[duration(0.0), duration(1.5)])
    cartesian.publish(msg)
    spin_until(executor, lambda: ended(inbox), 20.0, "the path's end on the progress topic")
    assert ended(inbox)[0].state == "succeeded", ended(inbox)[0].message
    assert np.ravel(firmware.fk(*arm.encoder_angles())) == pytest.approx(goal, abs=0.4)


def test_a_trajectory_with_a_point_out_of_reach_is_refused_before_anything_moves(rig):
    arm, node, executor, inbox, _, cartesian = rig
    inbox.clear()
    before = arm.commanded_angles()
    here = np.ravel(firmware.fk(*arm.encoder_angles()))
    msg = CartesianPath(points=[Point(x=here[0] / 1000, y=here[1] / 1000, z=here[2] / 1000),
                                Point(x=0.6, y=0.0, z=0.1)], time_from_start=[duration(0.0), duration(2.0)])
    cartesian.publish(msg)
    spin_until(executor, lambda: ended(inbox), 20.0, "the refusal on the progress topic")
    refusal = ended(inbox)[0]
    assert refusal.state == "aborted" and "refused" in refusal.message and "unreachable" in refusal.message
    assert arm.commanded_angles() == pytest.approx(before)


def test_the_stop_service_ends_a_running_trajectory(rig):
    arm, node, executor, inbox, joints, _ = rig
    inbox.clear()
    start = arm.encoder_angles()
    msg = JointTrajectory(joint_names=list(DRIVEN_JOINTS))
    msg.points = [JointTrajectoryPoint(positions=urdf_values(start + [40.0, 0.0, 0.0]), time_from_start=duration(4.0))]
    joints.publish(msg)
    spin_until(executor, lambda: any(m.state == "running" and m.elapsed > 0.5 for m in inbox.messages), 20.0,
               "the trajectory under way")
    client = node.create_client(Trigger, "swiftpro_driver/stop")
    spin_until(executor, client.service_is_ready, 20.0, "the stop service")
    future = client.call_async(Trigger.Request())
    spin_until(executor, future.done, 20.0, "the stop's reply")
    assert future.result().success
    spin_until(executor, lambda: ended(inbox), 20.0, "the trajectory's end")
    assert ended(inbox)[0].state == "stopped"
    assert arm.encoder_angles()[0] < start[0] + 30.0  # it did not get to the end


def swiftpro(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "swiftpro_ros.command", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_swiftpro_circle_follows_a_circle_and_says_how_well(rig):
    arm, node, executor, inbox, _, _ = rig
    here = np.ravel(firmware.fk(*arm.encoder_angles()))
    centre = here - [20.0, 0.0, 0.0]  # starts at its +x point: where the tool is
    result = swiftpro("circle", *(f"{v:.3f}" for v in centre), "--radius", "20", "--speed", "40")
    assert result.returncode == 0, result.stderr
    assert "RMS deviation from the path" in result.stdout
    deviation = float(result.stdout.split("path ")[1].split(" mm")[0])
    assert deviation < 0.5
    assert np.ravel(firmware.fk(*arm.encoder_angles())) == pytest.approx(here, abs=0.5)  # round, and back


def test_swiftpro_path_refuses_a_file_without_its_columns(rig, tmp_path):
    bad = tmp_path / "path.csv"
    bad.write_text("t,x,y,z\n0,200,0,100\n")
    result = swiftpro("path", str(bad))
    assert result.returncode == 2 and "t_s, x_mm, y_mm, z_mm" in result.stderr
