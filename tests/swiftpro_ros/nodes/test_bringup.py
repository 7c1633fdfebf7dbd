"""`swiftpro_bringup` in its own process, driving the simulated arm over a pty: every topic and service."""
import subprocess

import numpy as np
import pytest

from helpers.bringup import BRINGUP, bringup
from helpers.ros import Inbox, ros_node, spin_until, wait_future
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.kinematics.joints import JOINT_NAMES
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort
from swiftpro_ros.sim.truth import perturbed_geometry


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bringup")
    arm = SimulatedArm(perturbed_geometry(7), time_scale=10.0)
    with SimulatedPort(arm, tmp / "ttySwiftPro") as port, \
            bringup(port.link_path, tmp / "bringup.log", "report_rate:=50.0", "reconnect_period:=0.2", "rate:=20.0"), \
            ros_node("bringup_tester") as (node, executor):
        yield arm, port, node, executor, tmp


def call(rig, srv_type, name, request, timeout_s=30.0):
    _, _, node, executor, _ = rig
    client = node.create_client(srv_type, name)
    spin_until(executor, client.service_is_ready, 30.0, f"service {name}")
    return wait_future(executor, client.call_async(request), timeout_s, f"the reply of {name}")


def wait_arm(rig, condition, timeout_s, what):
    _, _, _, executor, _ = rig
    spin_until(executor, condition, timeout_s, what)


def test_state_topic_reports_what_the_arm_reports(rig):
    from swiftpro_msgs.msg import SwiftproState

    arm, _, node, executor, _ = rig
    inbox = Inbox(node, SwiftproState, "SwiftproState_topic")
    spin_until(executor, lambda: len(inbox.messages) >= 3, 30.0, "SwiftproState_topic")
    msg = inbox.last
    angles = arm.encoder_angles()
    assert [msg.motor_angle1, msg.motor_angle2, msg.motor_angle3] == pytest.approx(angles, abs=0.02)
    assert msg.motor_angle4 == 90.0
    assert [msg.x, msg.y, msg.z] == pytest.approx(np.array(firmware.fk(*angles)).ravel(), abs=0.02)
    assert (msg.swiftpro_status, msg.pump, msg.gripper) == (1, 0, 0)


def test_joint_states_cover_every_urdf_joint_in_radians(rig):
    from sensor_msgs.msg import JointState

    arm, _, node, executor, _ = rig
    inbox = Inbox(node, JointState, "joint_states")
    spin_until(executor, lambda: inbox.messages, 10.0, "/joint_states")
    msg = inbox.last
    assert list(msg.name) == list(JOINT_NAMES)
    assert msg.position[0] == pytest.approx(np.radians(arm.encoder_angles()[0] - 90.0), abs=1e-3)
    assert msg.position[1] == pytest.approx(np.radians(arm.encoder_angles()[1]), abs=1e-3)
    assert all(np.isfinite(msg.position))


def test_robot_description_is_latched_for_late_subscribers(rig):
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    _, _, node, executor, _ = rig
    inbox = Inbox(node, String, "robot_description", QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    spin_until(executor, lambda: inbox.messages, 10.0, "/robot_description")
    assert '<robot name="swiftpro">' in inbox.last.data
    assert all(f'name="{joint}"' in inbox.last.data for joint in JOINT_NAMES)


def test_position_topic_moves_the_arm(rig):
    from swiftpro_msgs.msg import Position

    arm, _, node, executor, _ = rig
    publisher = node.create_publisher(Position, "position_write_topic", 10)
    spin_until(executor, lambda: publisher.get_subscription_count() > 0, 10.0, "the write node")
    publisher.publish(Position(x=220.0, y=30.0, z=110.0))
    wait_arm(rig, lambda: not arm.is_moving() and np.allclose(
        np.array(firmware.fk(*arm.physical_angles())).ravel(), [220, 30, 110], atol=0.05),
        10.0, "the arm at the target")


def test_unreachable_position_is_refused_before_it_reaches_the_arm(rig):
    from rcl_interfaces.msg import Log
    from rclpy.qos import DurabilityPolicy, QoSProfile

    from swiftpro_msgs.msg import Position

    arm, port, node, executor, _ = rig
    # /rosout keeps its last messages for late subscribers: no race with the subscription's matching.
    rosout = Inbox(node, Log, "/rosout", QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    publisher = node.create_publisher(Position, "position_write_topic", 10)
    spin_until(executor, lambda: publisher.get_subscription_count() > 0, 10.0, "the write node")
    port.line_log = []
    try:
        publisher.publish(Position(x=500.0, y=0.0, z=100.0))
        spin_until(executor, lambda: any(m.name == "swiftpro_write_node" and m.level == Log.ERROR
                                         and "position refused: target (500.00, 0.00, 100.00) mm is unreachable"
                                         in m.msg for m in rosout.messages), 10.0, "the write node's refusal")
        # A reachable target after it: once its G0 is at the arm, anything sent before it would be too.
        publisher.publish(Position(x=210.0, y=10.0, z=120.0))
        spin_until(executor, lambda: any(line.split()[1:3] == ["G0", "X210"] for _, line in port.line_log),
                   10.0, "the next position's G0 at the arm")
    finally:
        lines = [line for _, line in port.line_log]
        port.line_log = None
    assert not [line for line in lines if "X500" in line]


def test_wrist_attach_gripper_and_pump_topics(rig):
    from swiftpro_msgs.msg import Angle4th, Status

    arm, port, node, executor, _ = rig
    pubs = {topic: node.create_publisher(t, topic, 10) for topic, t in
            [("angle4th_topic", Angle4th), ("gripper_topic", Status), ("pump_topic", Status)]}
    spin_until(executor, lambda: all(p.get_subscription_count() for p in pubs.values()), 10.0, "the write node")
    pubs["angle4th_topic"].publish(Angle4th(angle4th=45.0))
    pubs["gripper_topic"].publish(Status(status=1))
    pubs["pump_topic"].publish(Status(status=1))
    wait_arm(rig, lambda: port.firmware.state.wrist_deg == 45.0 and port.firmware.state.gripper
             and port.firmware.state.pump, 5.0, "wrist, gripper, pump")
    pubs["pump_topic"].publish(Status(status=0))
    pubs["gripper_topic"].publish(Status(status=0))
    wait_arm(rig, lambda: not port.firmware.state.pump and not port.firmware.state.gripper, 5.0, "pump and gripper off")


def test_status_topic_detaches_and_attaches(rig):
    from swiftpro_msgs.msg import Status

    arm, _, node, executor, _ = rig
    publisher = node.create_publisher(Status, "swiftpro_status_topic", 10)
    spin_until(executor, lambda: publisher.get_subscription_count() > 0, 10.0, "the write node")
    publisher.publish(Status(status=0))
    wait_arm(rig, lambda: not any(arm.motors_on), 5.0, "detached motors")
    publisher.publish(Status(status=1))
    wait_arm(rig, lambda: all(arm.motors_on), 5.0, "attached motors")


def test_toggle_services(rig):
    from std_srvs.srv import SetBool

    port = rig[1]
    arm = rig[0]
    assert call(rig, SetBool, "swiftpro_driver/pump", SetBool.Request(data=True)).success
    assert port.firmware.state.pump
    assert call(rig, SetBool, "swiftpro_driver/gripper", SetBool.Request(data=True)).success
    assert port.firmware.state.gripper
    assert call(rig, SetBool, "swiftpro_driver/attach", SetBool.Request(data=False)).success
    assert not any(arm.motors_on)
    assert call(rig, SetBool, "swiftpro_driver/attach", SetBool.Request(data=True)).success
    assert all(arm.motors_on)
    call(rig, SetBool, "swiftpro_driver/pump", SetBool.Request(data=False))
    call(rig, SetBool, "swiftpro_driver/gripper", SetBool.Request(data=False))


def test_move_to_returns_when_the_motion_has_finished(rig):
    from swiftpro_msgs.srv import MoveTo

    arm = rig[0]
    response = call(rig, MoveTo, "swiftpro_driver/move_to", MoveTo.Request(x=260.0, y=-80.0, z=130.0))
    assert response.success, response.message
    assert not arm.is_moving()
    assert [response.x, response.y, response.z] == pytest.approx([260, -80, 130], abs=0.3)


def test_move_to_an_unreachable_target_says_which_rule_it_breaks(rig):
    from swiftpro_msgs.srv import MoveTo

    response = call(rig, MoveTo, "swiftpro_driver/move_to", MoveTo.Request(x=100.0, y=0.0, z=20.0))
    assert not response.success
    assert "minimum radius" in response.message


def test_home_and_stop_services(rig):
    from std_srvs.srv import Trigger

    arm = rig[0]
    assert call(rig, Trigger, "swiftpro_driver/home", Trigger.Request()).success
    assert np.array(firmware.fk(*arm.physical_angles())).ravel() == pytest.approx([200, 0, 150], abs=0.05)
    assert call(rig, Trigger, "swiftpro_driver/stop", Trigger.Request()).success


def test_diagnostics_show_the_link_and_its_counts(rig):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from swiftpro_msgs.srv import MoveTo

    arm, _, node, executor, _ = rig
    inbox = Inbox(node, DiagnosticArray, "/diagnostics")
    spin_until(executor, lambda: inbox.messages, 5.0, "/diagnostics")
    status = inbox.last.status[0]

    def values() -> dict[str, str]:
        return {kv.key: kv.value for kv in inbox.last.status[0].values}

    assert status.name == "swiftpro_driver: serial link"
    assert values()["connected"] == "True" and int(values()["acknowledged"]) > 5
    assert values()["firmware"] == "3.2.0" and values()["ready"] == "True" and values()["power"] == "True"
    arm.power = False  # 3.2.0 would answer a move with ok and not turn: the driver refuses it
    try:
        spin_until(executor, lambda: values()["power"] == "False", 10.0, "no power on /diagnostics")
        response = call(rig, MoveTo, "swiftpro_driver/move_to", MoveTo.Request(x=210.0, y=0.0, z=120.0))
    finally:
        arm.power = True
    assert not response.success and "no 12 V" in response.message
    spin_until(executor, lambda: values()["power"] == "True", 10.0, "power back on /diagnostics")
    bad_lines, faults = int(values()["bad_lines"]), rig[1].faults
    faults.garble_probability = 1.0  # a noisy cable for a moment: the @3 reports come garbled
    try:
        spin_until(executor, lambda: int(values()["bad_lines"]) > bad_lines, 10.0, "bad lines counted")
    finally:
        faults.garble_probability = 0.0
    assert inbox.last.status[0].level == DiagnosticStatus.WARN


def test_garbled_lines_are_counted_and_survived(rig):
    from diagnostic_msgs.msg import DiagnosticArray

    from swiftpro_msgs.msg import SwiftproState

    arm, port, node, executor, _ = rig
    inbox = Inbox(node, DiagnosticArray, "/diagnostics")
    port.faults.garble_probability = 0.5
    try:
        spin_until(executor, lambda: inbox.messages and int(
            {kv.key: kv.value for kv in inbox.last.status[0].values}["bad_lines"]) > 0, 10.0, "bad lines counted")
    finally:
        port.faults.garble_probability = 0.0
    states = Inbox(node, SwiftproState, "SwiftproState_topic")
    spin_until(executor, lambda: len(states.messages) >= 3, 10.0, "state after garbled lines")


def test_disconnect_is_reported_at_once_and_the_driver_reconnects(rig):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from swiftpro_msgs.msg import SwiftproState
    from swiftpro_msgs.srv import MoveTo

    arm, port, node, executor, _ = rig
    inbox = Inbox(node, DiagnosticArray, "/diagnostics")
    port.unplug(for_seconds=1.5)
    spin_until(executor, lambda: inbox.messages and inbox.last.status[0].level == DiagnosticStatus.ERROR,
               5.0, "an ERROR diagnostic after the port dropped")
    assert "disconnected" in inbox.last.status[0].message
    spin_until(executor, lambda: inbox.last.status[0].level != DiagnosticStatus.ERROR, 10.0, "the reconnection")
    states = Inbox(node, SwiftproState, "SwiftproState_topic")
    spin_until(executor, lambda: len(states.messages) >= 3, 10.0, "state after reconnecting")
    response = call(rig, MoveTo, "swiftpro_driver/move_to", MoveTo.Request(x=210.0, y=20.0, z=100.0))
    assert response.success, response.message


def test_calibration_file_parameter_switches_to_the_calibrated_model(rig):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    from swiftpro_msgs.srv import MoveTo

    arm, _, _, _, tmp = rig
    truth_file = perturbed_geometry(7).save(tmp / "truth.yaml")
    bad = SetParameters.Request(parameters=[Parameter(name="calibration_file", value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value=str(tmp / "missing.yaml")))])
    result = call(rig, SetParameters, "swiftpro_driver/set_parameters", bad).results[0]
    assert not result.successful and "cannot read geometry file" in result.reason
    runaway = Geometry.nominal().with_values(connecting_rod_mm=Geometry.nominal()["connecting_rod_mm"] - 7.0)
    runaway_file = runaway.save(tmp / "runaway.yaml")  # its loops cannot close over the workspace
    implausible = SetParameters.Request(parameters=[Parameter(name="calibration_file", value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value=str(runaway_file)))])
    result = call(rig, SetParameters, "swiftpro_driver/set_parameters", implausible).results[0]
    assert not result.successful and "cannot be this arm's calibration" in result.reason
    good = SetParameters.Request(parameters=[Parameter(name="calibration_file", value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value=str(truth_file)))])
    assert call(rig, SetParameters, "swiftpro_driver/set_parameters", good).results[0].successful
    target = [330.0, 0.0, 100.0]
    response = call(rig, MoveTo, "swiftpro_driver/move_to", MoveTo.Request(x=target[0], y=target[1], z=target[2]))
    assert response.success, response.message
    assert np.linalg.norm(arm.true_tool_point() - target) < 0.05
    assert [response.x, response.y, response.z] == pytest.approx(arm.true_tool_point(), abs=0.25)


def set_calibration_file(rig, path) -> None:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    request = SetParameters.Request(parameters=[Parameter(name="calibration_file", value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value=str(path)))])
    assert call(rig, SetParameters, "swiftpro_driver/set_parameters", request).results[0].successful


def tool_error_after_moving_to(rig, target: list[float]) -> float:
    from swiftpro_msgs.srv import MoveTo

    response = call(rig, MoveTo, "swiftpro_driver/move_to", MoveTo.Request(x=target[0], y=target[1], z=target[2]))
    assert response.success, response.message
    return float(np.linalg.norm(rig[0].true_tool_point() - target))


def test_reload_calibration_reads_the_calibration_file_again(rig):
    from std_srvs.srv import Trigger

    tmp = rig[4]
    truth = perturbed_geometry(7)
    path = truth.with_values(lower_arm_mm=truth["lower_arm_mm"] + 1.0).save(tmp / "reloaded.yaml")  # 1 mm off
    set_calibration_file(rig, path)
    assert tool_error_after_moving_to(rig, [300.0, 40.0, 110.0]) > 0.5
    truth.save(path)  # the file is replaced under the running driver
    reply = call(rig, Trigger, "swiftpro_driver/reload_calibration", Trigger.Request())
    assert reply.success and reply.message == f"using the calibrated model from {path}"
    assert tool_error_after_moving_to(rig, [300.0, 40.0, 110.0]) < 0.05
    path.unlink()
    reply = call(rig, Trigger, "swiftpro_driver/reload_calibration", Trigger.Request())
    assert not reply.success and "cannot read geometry file" in reply.message
    assert tool_error_after_moving_to(rig, [250.0, -60.0, 90.0]) < 0.05  # the model it had is kept


def test_the_driver_refuses_at_start_up_a_calibration_no_arm_can_be(tmp_path):
    runaway = Geometry.nominal().with_values(left_offset_deg=28.6)  # radians taken for degrees
    path = runaway.save(tmp_path / "runaway.yaml")
    result = subprocess.run([*BRINGUP, "--ros-args", "-p", f"port:={tmp_path / 'none'}", "-p",
                             f"calibration_file:={path}"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "cannot be this arm's calibration: left_offset_deg = 28.600" in result.stderr
