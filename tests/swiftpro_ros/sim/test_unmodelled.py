"""The simulated arm's errors outside the rigid model: each does what a real arm's does, and
together they keep a rigid-model calibration off the noise floor."""
import numpy as np
import pytest
from helpers.clock import FakeClock

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.planning import candidate_poses
from swiftpro_calibration.solver import fit
from swiftpro_ros.protocol.messages import parse_command
from swiftpro_ros.sim.arm import ENCODER_STEP_DEG, SimulatedArm
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.firmware_v3 import Firmware3
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import NONE, UnmodelledErrors, drawn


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


def test_sag_grows_with_the_reach_squared_and_tilt_turns_the_arm():
    sag = UnmodelledErrors(sag_mm=0.4)
    near, far = sag.deform(np.array([[175.0, 0.0, 100.0], [350.0, 0.0, 100.0]]))
    assert 100.0 - far[2] == pytest.approx(0.4) and 100.0 - near[2] == pytest.approx(0.1)
    tilt = UnmodelledErrors(base_tilt_deg=(0.0, 0.1))
    moved = tilt.deform(np.array([300.0, 0.0, 0.0]))
    assert moved[2] == pytest.approx(-300.0 * np.sin(np.radians(0.1)), rel=1e-6)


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
