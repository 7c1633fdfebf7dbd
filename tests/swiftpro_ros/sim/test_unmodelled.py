"""The simulated arm's errors outside the rigid model: each does what a real arm's does, and
together they keep a rigid-model calibration off the noise floor."""
from dataclasses import replace

import numpy as np
import pytest

from helpers.clock import FakeClock
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.planning import candidate_poses
from swiftpro_calibration.solver import fit
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.firmware import ENCODER_STEP_DEG
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.protocol.messages import parse_command
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.firmware_v3 import Firmware3
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import KINDS, NONE, UnmodelledErrors, drawn


def test_an_eccentric_encoder_reads_the_joint_off_by_a_once_per_revolution_sinusoid():
    errors = UnmodelledErrors(encoder_amplitude_deg=(0.0, 0.3, 0.0), encoder_phase_deg=(0.0, 30.0, 0.0))
    arm = SimulatedArm(clock=FakeClock(), errors=errors)
    joint = arm.joint_angles()
    reading = arm.encoder_angles()
    expected = 0.3 * np.sin(np.radians(joint[1] + 30.0))
    assert reading[1] - joint[1] == pytest.approx(expected, abs=ENCODER_STEP_DEG)
    assert errors.joint_from_reading(joint + errors.encoder_error_deg(joint)) == pytest.approx(joint, abs=1e-9)


def test_backlash_makes_the_tool_depend_on_the_direction_it_came_from():
    clock = FakeClock()
    arm = SimulatedArm(clock=clock, errors=UnmodelledErrors(backlash_deg=(0.4, 0.4, 0.4)))
    firmware = Firmware3(arm)
    points, motors, readings = [], [], []
    for approach in ((220, -40, 100), (180, 40, 140)):
        firmware.execute(parse_command(f"#1 G0 X{approach[0]} Y{approach[1]} Z{approach[2]} F3000"))
        clock.t += 30
        firmware.execute(parse_command("#2 G0 X200 Y0 Z120 F3000"))
        clock.t += 30
        points.append(arm.true_tool_point())
        motors.append(arm.physical_angles())
        readings.append(arm.encoder_angles())
    assert np.linalg.norm(points[0] - points[1]) > 0.5  # same command, two places: 0.4 deg of play
    assert np.array_equal(motors[0], motors[1])  # the motors stand where commanded; the joints lag
    assert np.abs(readings[0] - readings[1]).max() > 0.3  # the encoders, on the joints, see it


def test_the_encoders_second_harmonic_adds_a_twice_per_revolution_term():
    errors = UnmodelledErrors(encoder_amplitude2_deg=(0.0, 0.0, 0.1), encoder_phase2_deg=(0.0, 0.0, 90.0))
    joints = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 90.0], [0.0, 0.0, 45.0]])
    assert errors.encoder_error_deg(joints)[:, 2] == pytest.approx([0.1, -0.1, 0.0], abs=1e-12)


def test_the_weights_bend_the_arm_down_more_at_full_reach_and_the_encoders_do_not_see_it():
    errors = UnmodelledErrors(shoulder_compliance_deg_per_nm=0.07, elbow_compliance_deg_per_nm=0.2)
    geometry = Geometry.nominal()
    near, far = (np.array(firmware.ik(*xyz)).ravel()[:3] for xyz in ((150.0, 0.0, 50.0), (330.0, 0.0, 20.0)))
    drop = [vector_loop.tool_point(geometry, *a)[0][2] - errors.tool_points(geometry, a)[0][2] for a in (near, far)]
    assert 0.0 < drop[0] < drop[1]  # the moments grow with the reach
    assert 0.15 < drop[1] < 0.6  # about 0.3 mm at full reach, as documented
    heavier = replace(errors, payload_kg=0.2)
    assert vector_loop.tool_point(geometry, *far)[0][2] - heavier.tool_points(geometry, far)[0][2] > drop[1] * 1.5
    arm = SimulatedArm(geometry, clock=FakeClock(), errors=errors)
    rigid = SimulatedArm(geometry, clock=FakeClock())
    assert np.array_equal(arm.encoder_angles(), rigid.encoder_angles())  # past the encoders
    assert arm.true_tool_point()[2] < rigid.true_tool_point()[2]


def test_a_tilted_base_turns_the_whole_arm():
    tilt = UnmodelledErrors(base_tilt_deg=(0.0, 0.1))
    angles = np.array([[90.0, 40.0, 40.0]])
    level = vector_loop.tool_point(Geometry.nominal(), *angles.T)[0]
    moved = tilt.tool_points(Geometry.nominal(), angles)[0]
    assert moved[2] - level[2] == pytest.approx(-level[0] * np.sin(np.radians(0.1)), abs=1e-3)


def test_each_error_can_be_left_out_and_an_unknown_one_is_refused():
    errors = drawn(4)
    assert errors.without("encoder").encoder_amplitude_deg == (0.0, 0.0, 0.0)
    assert errors.without("encoder").backlash_deg == errors.backlash_deg
    assert errors.without(*KINDS) == NONE
    with pytest.raises(ValueError, match="unknown"):
        errors.without("sag")


def test_no_errors_leave_the_rigid_world_as_it_was():
    assert not NONE.any and drawn(3).any
    angles = candidate_poses(50, seed=1)
    truth = perturbed_geometry(3)
    assert np.array_equal(measured_points(truth, angles, seed=1), measured_points(truth, angles, seed=1, errors=NONE))


def test_a_rigid_calibration_stays_far_off_the_noise_floor_on_a_realistic_arm():
    truth, angles = perturbed_geometry(7), candidate_poses(300, seed=7)
    rigid = fit(PoseData(angles, measured_points(truth, angles, 0.02, seed=7)))
    real = fit(PoseData(angles, measured_points(truth, angles, 0.02, seed=7, errors=drawn(7))))
    assert rigid.rms_after_mm < 0.04  # the noise floor: 0.02 mm per axis
    assert real.rms_after_mm > 5 * rigid.rms_after_mm  # what the 24 parameters cannot hold
