"""The view's scene of one arm: posed by joint states as the URDF says, with what happens around it."""
import socket

import numpy as np
import pytest

from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.kinematics.joints import JOINT_NAMES, joint_positions
from swiftpro_ros.kinematics.urdf import expand_urdf
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.view.scene import TARGETS_KEPT, ArmScene, serve


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def server():
    srv = serve("127.0.0.1", free_port())
    yield srv
    srv.stop()


def joint_state(geometry: Geometry, angles):
    a = np.atleast_2d(np.asarray(angles, dtype=float))
    return list(JOINT_NAMES), joint_positions(geometry, vector_loop.solve(geometry, *a.T), *a.T)[0]


@pytest.mark.parametrize("angles", [(90.0, 90.0, 40.0), (60.0, 70.0, 30.0), (125.0, 110.0, 60.0)])
def test_the_drawn_tool_point_is_where_the_firmware_puts_the_tool_for_those_angles(server, angles):
    scene = ArmScene(server, "arm")
    scene.set_description(expand_urdf(Geometry.nominal()))
    scene.set_joint_state(*joint_state(Geometry.nominal(), angles))
    assert scene.tool_m * 1000.0 == pytest.approx(np.ravel(firmware.fk(*angles)), abs=1e-6)


def test_a_calibrated_urdf_with_a_prefix_is_drawn_by_its_own_geometry(server):
    geometry = perturbed_geometry(4)
    scene = ArmScene(server, "arm2", prefix="arm2_")
    scene.set_description(expand_urdf(geometry, prefix="arm2_"))
    names, values = joint_state(geometry, (80.0, 85.0, 35.0))
    scene.set_joint_state(["arm2_" + n for n in names], values)
    assert scene.tool_m * 1000.0 == pytest.approx(vector_loop.tool_point(geometry, 80.0, 85.0, 35.0)[0], abs=1e-6)


def test_joints_not_in_a_message_keep_their_pose_and_a_new_description_keeps_the_pose(server):
    scene = ArmScene(server, "arm")
    scene.set_description(expand_urdf(Geometry.nominal()))
    scene.set_joint_state(*joint_state(Geometry.nominal(), (70.0, 80.0, 30.0)))
    before = scene.tool_m.copy()
    scene.set_joint_state(["NoSuchJoint"], [1.0])
    assert scene.tool_m == pytest.approx(before)
    scene.set_description(expand_urdf(Geometry.nominal()))
    assert scene.tool_m == pytest.approx(before)


def test_a_joint_state_before_the_description_is_ignored_not_an_error(server):
    scene = ArmScene(server, "arm")
    scene.set_joint_state(*joint_state(Geometry.nominal(), (70.0, 80.0, 30.0)))
    assert not scene.loaded and scene.tool_m is None


def test_only_the_last_targets_stay_shown(server):
    scene = ArmScene(server, "arm")
    for k in range(TARGETS_KEPT + 5):
        scene.add_target((0.2, 0.01 * k, 0.1))
    assert len(scene._targets) == TARGETS_KEPT and scene._targets[-1][1] == pytest.approx(0.01 * (TARGETS_KEPT + 4))
