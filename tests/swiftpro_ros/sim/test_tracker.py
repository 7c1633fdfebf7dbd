import numpy as np
import pytest

from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.tracker import LaserTracker, TrackerPose, rotation_rpy
from swiftpro_ros.sim.truth import perturbed_geometry


def test_tracker_sees_the_true_tool_point_with_the_configured_noise():
    arm = SimulatedArm(perturbed_geometry(7))
    tracker = LaserTracker(arm, noise_mm=0.02, seed=1)
    samples = np.array([tracker.measure().point_mm for _ in range(4000)])
    assert samples.mean(axis=0) == pytest.approx(arm.true_tool_point(), abs=0.002)
    assert samples.std(axis=0) == pytest.approx([0.02] * 3, rel=0.06)


def test_no_measurement_where_the_true_linkage_cannot_close_and_the_next_one_where_it_can():
    # A straight move can pass poses the firmware would refuse as targets, where an imperfect arm's
    # rigid linkage would bind; here a rear rod 30 mm long binds it at L = 100, R = 20.
    binding = Geometry.nominal().with_values(rear_rod_mm=Geometry.nominal()["rear_rod_mm"] + 30.0)
    arm = SimulatedArm(binding)
    arm.motors_on[:3] = [False] * 3
    tracker = LaserTracker(arm, noise_mm=0.0)
    arm.move_by_hand(90.0, 100.0, 20.0)
    assert tracker.measure() is None
    arm.move_by_hand(90.0, 60.0, 40.0)
    assert tracker.measure().point_mm == pytest.approx(arm.true_tool_point(), abs=1e-9)


def test_tracker_frame_transforms_robot_points_into_tracker_coordinates():
    arm = SimulatedArm()
    pose = TrackerPose.from_xyz_rpy((500.0, -200.0, 30.0), (0.1, -0.2, 1.2))
    measured = LaserTracker(arm, pose, noise_mm=0.0).measure().point_mm
    back = pose.rotation @ measured + pose.translation_mm
    assert back == pytest.approx(arm.true_tool_point(), abs=1e-9)


def test_rotation_rpy_is_a_proper_rotation():
    r = rotation_rpy(0.3, -0.7, 2.0)
    assert r @ r.T == pytest.approx(np.eye(3), abs=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    assert rotation_rpy(0, 0, np.pi / 2) @ [1, 0, 0] == pytest.approx([0, 1, 0], abs=1e-12)


def test_negative_noise_is_rejected():
    with pytest.raises(ValueError, match="must not be negative"):
        LaserTracker(SimulatedArm(), noise_mm=-1)
