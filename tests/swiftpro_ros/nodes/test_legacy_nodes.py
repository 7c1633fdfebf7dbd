"""The maker's helper roles: moveit (JointState -> Position, without flooding) and rviz (state -> joints)."""
import math
import time

import numpy as np
import pytest

from helpers.ros import Inbox, hosted, ros_node, spin_until
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.joints import JOINT_NAMES
from swiftpro_ros.nodes.legacy_nodes import MoveitNode, RvizNode, firmware_angles_from_joints


def joint_state(j1: float, j2: float, j3: float):
    from sensor_msgs.msg import JointState

    return JointState(name=["Joint1", "Joint2", "Joint3"], position=[j1, j2, j3])


def test_joint_angles_map_back_to_firmware_angles():
    assert firmware_angles_from_joints(0.0, math.radians(60), math.radians(-90)) == pytest.approx((90, 60, 30))


def test_moveit_node_sends_only_changed_targets_at_a_bounded_rate():
    from sensor_msgs.msg import JointState

    from swiftpro_msgs.msg import Position

    with ros_node("moveit_tester") as (node, executor), hosted(executor, MoveitNode(context=node.context)):
        inbox = Inbox(node, Position, "position_write_topic")
        publisher = node.create_publisher(JointState, "move_group/fake_controller_joint_states", 10)
        spin_until(executor, lambda: publisher.get_subscription_count() > 0, 10.0, "the moveit node")
        same = joint_state(0.1, math.radians(60), math.radians(-90))
        start = time.monotonic()
        while time.monotonic() - start < 1.0:  # 50 identical messages in a second
            publisher.publish(same)
            executor.spin_once(timeout_sec=0.02)
        spin_until(executor, lambda: inbox.messages, 5.0, "the first target")
        expected = np.array(firmware.fk(90 + math.degrees(0.1), 60, 30)).ravel()
        assert [inbox.messages[0].x, inbox.messages[0].y, inbox.messages[0].z] == pytest.approx(expected, abs=1e-6)
        sweep_start = time.monotonic()
        for k in range(50):  # a fast sweep: 50 different targets
            publisher.publish(joint_state(0.1 + 0.01 * k, math.radians(60), math.radians(-90)))
            executor.spin_once(timeout_sec=0.01)
        # A last, distinct target, published until its position arrives: everything before it has
        # been handled by then (one subscription, in order).
        last = joint_state(1.0, math.radians(60), math.radians(-90))
        last_x = float(firmware.fk(90 + math.degrees(1.0), 60, 30)[0])

        def last_arrived() -> bool:
            publisher.publish(last)
            return abs(inbox.last.x - last_x) < 1e-6

        spin_until(executor, last_arrived, 5.0, "the last target")
        elapsed = time.monotonic() - sweep_start
    targets = np.array([[m.x, m.y, m.z] for m in inbox.messages])
    # Only changed targets: none of the 50 identical messages, nor the repeated last one, came twice.
    assert np.all(np.abs(np.diff(targets, axis=0)).max(axis=1) >= 0.05)
    # Changed targets get through, but never more than max_rate (10/s) of them.
    assert 3 <= len(targets) <= 2 + 10 * elapsed
    assert len(targets) < 50


def test_rviz_node_turns_swiftpro_state_into_every_joint():
    from sensor_msgs.msg import JointState

    from swiftpro_msgs.msg import SwiftproState

    with ros_node("rviz_tester") as (node, executor), hosted(executor, RvizNode(context=node.context)):
        inbox = Inbox(node, JointState, "joint_states")
        publisher = node.create_publisher(SwiftproState, "SwiftproState_topic", 10)
        spin_until(executor, lambda: publisher.get_subscription_count() > 0, 10.0, "the rviz node")
        x, y, z = (float(v) for v in firmware.fk(120.0, 50.0, 30.0))

        def published() -> bool:
            publisher.publish(SwiftproState(x=x, y=y, z=z))
            return bool(inbox.messages)

        spin_until(executor, published, 10.0, "joint states")
        assert list(inbox.last.name) == list(JOINT_NAMES)
        assert inbox.last.position[0] == pytest.approx(math.radians(30.0), abs=1e-9)
        assert inbox.last.position[1] == pytest.approx(math.radians(50.0), abs=1e-9)
