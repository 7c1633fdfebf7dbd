"""Timed paths from joint trajectories and Cartesian paths: sampling, checks before any move, and
the measures of how well a path was followed."""
import numpy as np
import pytest

from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.driver.trajectory import (
    DRIVEN_JOINTS,
    SAMPLE_PERIOD_S,
    TimedPath,
    cartesian_path,
    check_times,
    drive_angles,
    joint_order,
    joint_path,
)
from swiftpro_ros.driver.trajectory import urdf_values as joint_values
from swiftpro_ros.errors import TrajectoryError
from swiftpro_ros.kinematics import firmware, firmware_v4, vector_loop
from swiftpro_ros.kinematics.corrections import Corrections
from swiftpro_ros.kinematics.joints import JOINT_NAMES, joint_positions
from swiftpro_ros.sim.truth import perturbed_geometry

HOME = (90.0, 90.0, 40.0)


def urdf_values(model: ArmModel, angles) -> np.ndarray:
    """Joint1, Joint2, Joint5 (rad) of drive angles, as /joint_states publishes them."""
    g = model.geometry
    solution = vector_loop.solve(g, *np.asarray(angles, dtype=float).T)
    joints = joint_positions(g, solution, *np.asarray(angles, dtype=float).T)
    return joints[:, [JOINT_NAMES.index(n) for n in DRIVEN_JOINTS]]


@pytest.mark.parametrize("calibrated", [False, True], ids=["firmware model", "calibrated geometry"])
def test_urdf_joint_values_give_back_the_drive_angles_they_were_published_for(calibrated):
    model = ArmModel(calibration=perturbed_geometry(3)) if calibrated else ArmModel()
    angles = np.array([[90.0, 90.0, 40.0], [60.0, 70.0, 30.0], [120.0, 100.0, 55.0]])
    assert drive_angles(model, urdf_values(model, angles)) == pytest.approx(angles, abs=1e-9)
    assert joint_values(model, angles) == pytest.approx(urdf_values(model, angles), abs=1e-12)


def test_joint_names_are_the_driven_joints_in_any_order_with_the_prefix():
    assert joint_order(["arm2/Joint5", "arm2/Joint1", "arm2/Joint2"], "arm2/") == [1, 2, 0]
    with pytest.raises(TrajectoryError, match="Joint5"):
        joint_order(["Joint1", "Joint2"])
    with pytest.raises(TrajectoryError, match="once each"):
        joint_order(["Joint1", "Joint2", "Joint5", "Joint3"])


@pytest.mark.parametrize("times, words", [([], "no points"), ([0.0, 1.0, 1.0], "point 3"),
                                          ([-1.0, 1.0], "not negative"), ([0.0, float("nan")], "finite")])
def test_times_that_do_not_increase_from_zero_are_refused(times, words):
    with pytest.raises(TrajectoryError, match=words):
        check_times(times)


def test_a_joint_trajectory_is_sampled_every_period_through_its_points():
    model = ArmModel()
    angles = np.array([HOME, [80.0, 80.0, 35.0], [70.0, 85.0, 45.0]])
    path = joint_path(model, list(DRIVEN_JOINTS), urdf_values(model, angles), None, [0.0, 1.0, 2.0], HOME)
    assert np.diff(path.times) == pytest.approx(np.full(len(path.times) - 1, SAMPLE_PERIOD_S))
    for t, a in zip([0.0, 1.0, 2.0], angles):
        k = int(np.argmin(np.abs(path.times - t)))
        assert path.points[k] == pytest.approx(np.ravel(firmware.fk(*a)), abs=1e-6)
    assert path.sent == pytest.approx(path.points, abs=1e-9)  # the firmware model sends what it expects


def test_velocities_make_the_samples_a_smooth_curve_with_those_slopes():
    model = ArmModel()
    angles = np.array([HOME, [80.0, 90.0, 40.0]])
    q = urdf_values(model, angles)
    path = joint_path(model, list(DRIVEN_JOINTS), q, [np.zeros(3), np.zeros(3)], [0.0, 2.0], HOME)
    base = np.degrees(np.arctan2(path.points[:, 1], path.points[:, 0]))
    # Starting and ending at rest, moving fastest in the middle (cubic), through both ends.
    steps = np.abs(np.diff(base))
    assert steps[0] < 0.5 * steps[len(steps) // 2] > steps[-1] * 2
    linear = joint_path(model, list(DRIVEN_JOINTS), q, None, [0.0, 2.0], HOME)
    assert path.points[-1] == pytest.approx(linear.points[-1], abs=1e-9)


def test_a_first_point_with_a_time_is_reached_from_where_the_arm_is():
    model = ArmModel()
    far = np.array([[70.0, 80.0, 30.0]])
    path = joint_path(model, list(DRIVEN_JOINTS), urdf_values(model, far), None, [1.5], HOME)
    assert path.times[0] == 0.0 and path.duration == pytest.approx(1.5)
    assert path.points[0] == pytest.approx(np.ravel(firmware.fk(*HOME)), abs=1e-6)


def test_a_trajectory_starting_away_from_the_tool_at_time_zero_is_refused():
    model = ArmModel()
    far = np.array([[70.0, 80.0, 30.0], [72.0, 80.0, 30.0]])
    with pytest.raises(TrajectoryError, match="mm from the tool at time 0"):
        joint_path(model, list(DRIVEN_JOINTS), urdf_values(model, far), None, [0.0, 1.0], HOME)


def test_a_cartesian_path_with_a_point_out_of_reach_is_refused_naming_its_time():
    model = ArmModel()
    here = np.ravel(firmware.fk(*HOME))
    points = [here, [250.0, 0.0, 100.0], [600.0, 0.0, 100.0]]
    with pytest.raises(TrajectoryError, match=r"at \d+\.\d\d s"):
        cartesian_path(model, points, [0.0, 1.0, 2.0], here)


def test_a_calibrated_model_sends_the_points_that_put_the_tool_on_the_path():
    geometry = perturbed_geometry(5)
    model = ArmModel(calibration=geometry)
    here = model.tool_point(*HOME)
    points = [here, here + [20.0, 30.0, -10.0]]
    path = cartesian_path(model, points, [0.0, 1.0], here)
    reached = [model.tool_point(*np.ravel(firmware.ik(*p))) for p in path.sent]
    assert np.array(reached) == pytest.approx(path.points, abs=1e-6)
    assert np.max(np.linalg.norm(path.sent - path.points, axis=1)) > 0.1  # not the same points


def test_deviation_is_the_distance_to_the_path_and_lateness_the_time_behind_it():
    times = np.linspace(0.0, 2.0, 41)
    points = np.stack([100.0 + 50.0 * times, np.zeros_like(times), np.full_like(times, 100.0)], axis=1)
    path = TimedPath(times, points, points)
    assert path.deviation([150.0, 0.3, 100.4]) == pytest.approx(0.5)
    # At t = 1 s the tool is where the path was at 0.9 s: 0.1 s late.
    assert path.lateness(1.0, path.point_at(0.9)) == pytest.approx(0.1, abs=0.006)
    assert path.lateness(1.0, path.point_at(1.2)) == pytest.approx(-0.2, abs=0.006)


@pytest.mark.parametrize("kinematics", [firmware, firmware_v4], ids=["3.x", "4.x"])
def test_a_calibrated_path_s_samples_are_close_enough_for_the_firmware_s_own_interpolation(kinematics):
    """Between two sent points 3.x goes straight in its own frame, 4.x straight in joint space: the
    tool's path between them, by the calibrated model, stays on the desired path within 0.02 mm
    (a 60 mm circle at 50 mm/s; the calibration bends the firmware's frame by less than a um there),
    so a calibrated arm follows a path as closely as an uncalibrated one."""
    corrections = Corrections({"left_encoder_sin_deg": 0.6, "right_encoder_cos_deg": 0.9, "base_encoder_cos_deg": 0.15,
                               "tilt_x_deg": -0.05, "tilt_y_deg": 0.09})
    model = ArmModel(calibration=perturbed_geometry(7), corrections=corrections, kinematics=kinematics)
    t = np.linspace(0.0, 2 * np.pi * 60.0 / 50.0, 400)
    a = 50.0 * t / 60.0
    points = np.stack([200.0 + 60.0 * np.cos(a), 60.0 * np.sin(a), np.full_like(a, 100.0)], axis=1)
    path = cartesian_path(model, points, t, points[0])
    worst = 0.0
    for start, end in zip(path.sent[:-1], path.sent[1:]):
        for u in (0.25, 0.5, 0.75):
            if kinematics is firmware:
                angles = np.ravel(kinematics.ik(*(start + u * (end - start)), model.mode))
            else:
                angles = (1 - u) * np.ravel(kinematics.ik(*start, model.mode)) \
                    + u * np.ravel(kinematics.ik(*end, model.mode))
            worst = max(worst, path.deviation(model.tool_point(*angles)))
    assert worst < 0.02
