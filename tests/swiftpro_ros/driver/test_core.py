"""The driver core against the simulated arm: state from reports, checked moves, calibration in the loop."""
import time

import numpy as np
import pytest

from helpers.waiting import wait_for
from swiftpro_ros.driver.core import SwiftproDriver
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.errors import UnreachableError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort
from swiftpro_ros.sim.truth import perturbed_geometry

TARGETS = [(280.0, 100.0, 150.0), (330.0, 0.0, 100.0), (150.0, -200.0, 20.0), (200.0, 150.0, 60.0)]


@pytest.fixture
def rig(tmp_path):
    arm = SimulatedArm(perturbed_geometry(7), time_scale=10.0)
    with SimulatedPort(arm, tmp_path / "tty") as port:
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=50.0)
        link.open(wait_s=3.0)
        wait_for(lambda: driver.state.valid, 5.0, "the first position report")
        yield arm, driver, port
        link.close()


def test_state_follows_the_arms_reports(rig):
    arm, driver, port = rig
    driver.move_to(200.0, 50.0, 120.0, wait=True)
    finished = time.time()
    wait_for(lambda: driver.state.stamp > finished + 0.05, 3.0, "a report after the move")
    state = driver.state
    assert (state.x_mm, state.y_mm, state.z_mm) == pytest.approx((200, 50, 120), abs=0.3)
    assert np.allclose([state.base_deg, state.left_deg, state.right_deg], arm.encoder_angles(), atol=0.02)
    assert state.wrist_deg == 90.0 and state.attached


def test_move_to_with_wait_returns_after_the_motion_finished(rig):
    arm, driver, port = rig
    driver.move_to(250.0, -60.0, 90.0, wait=True)
    assert not arm.is_moving()
    assert driver.reached_point() == pytest.approx([250, -60, 90], abs=0.3)


def test_unreachable_targets_are_refused_before_sending_with_the_rule(rig):
    arm, driver, port = rig
    sent = driver.link.stats.sent
    with pytest.raises(UnreachableError, match="minimum radius"):
        driver.move_to(100.0, 0.0, 20.0)
    with pytest.raises(UnreachableError, match="farther than the two arms"):
        driver.move_to(500.0, 0.0, 100.0)
    assert driver.link.stats.sent == sent


def test_toggles_are_tracked_once_acknowledged(rig):
    arm, driver, port = rig
    driver.set_pump(True).wait(5)
    driver.set_gripper(True).wait(5)
    wait_for(lambda: driver.state.pump and driver.state.gripper, 2.0, "pump and gripper state")
    assert port.firmware.state.pump and port.firmware.state.gripper
    driver.set_attached(False).wait(5)
    wait_for(lambda: not driver.state.attached, 2.0, "detached state")
    assert not any(arm.motors_on)


def test_settings_are_restored_after_a_reconnection(tmp_path):
    arm = SimulatedArm(time_scale=10.0)
    with SimulatedPort(arm, tmp_path / "tty") as port:
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        SwiftproDriver(link, ArmModel(Mode.LASER), report_rate_hz=25.0)  # the link keeps its hooks
        link.open(wait_s=3.0)
        state = lambda: port.firmware.state  # noqa: E731 (a reset makes a new one)
        wait_for(lambda: state().report_interval_s == 0.04, 5.0, "report settings")
        port.unplug(for_seconds=0.3)  # the new port's open resets the board: every setting is lost
        wait_for(lambda: link.stats.reconnects == 1, 5.0, "the reconnection")
        wait_for(lambda: state().report_interval_s == 0.04 and state().mode == Mode.LASER, 8.0,
                 "restored report settings and mode")
        link.close()


def test_calibrated_model_puts_the_tool_where_it_was_sent(tmp_path):
    """Calibration in the loop: with the arm's true geometry as the calibration, the tool lands on target."""
    truth = perturbed_geometry(7)
    calibration_file = truth.save(tmp_path / "cal.yaml")
    errors = {}
    for name, model in (("firmware", ArmModel(Mode.NORMAL)),
                        ("calibrated", ArmModel.from_file(Mode.NORMAL, calibration_file))):
        arm = SimulatedArm(truth, time_scale=10.0)
        with SimulatedPort(arm, tmp_path / f"tty-{name}") as port:
            link = SerialLink(str(port.link_path))
            driver = SwiftproDriver(link, model, report_rate_hz=50.0)
            link.open(wait_s=3.0)
            errors[name] = []
            for target in TARGETS:
                driver.move_to(*target, wait=True)
                errors[name].append(np.linalg.norm(arm.true_tool_point() - target))
            finished = time.time()
            wait_for(lambda: driver.state.stamp > finished + 0.05, 3.0, "a report after the last move")
            reported = np.array([driver.state.x_mm, driver.state.y_mm, driver.state.z_mm])
            link.close()
        if name == "calibrated":
            # Reported x, y, z come from the calibrated model: they are where the tool really is.
            assert np.linalg.norm(reported - arm.true_tool_point()) < 0.25
    assert max(errors["firmware"]) > 0.9
    assert max(errors["calibrated"]) < 0.05  # stepper resolution, 1/320 deg
    assert max(errors["calibrated"]) < max(errors["firmware"]) / 20


def test_calibrated_model_refuses_targets_whose_true_angles_break_a_limit():
    # The lower arm really stands 0.5 deg above what its encoder says: a target the firmware would
    # reach with L = 0.2 needs L = -0.3 on this arm.
    model = ArmModel(Mode.NORMAL, Geometry.nominal().with_values(left_offset_deg=0.5))
    target = [float(v) for v in firmware.fk(90.0, 0.2, 60.0)]
    assert int(firmware.reach(*target)) == 0
    with pytest.raises(UnreachableError, match="left motor angle L outside"):
        model.firmware_target(*target)


def test_a_path_through_the_minimum_radius_goes_round_the_base_instead(rig):
    arm, driver, port = rig
    driver.move_to(100.0, -150.0, 20.0, wait=True)
    wait_for(lambda: abs(driver.state.y_mm + 150.0) < 0.3, 3.0, "the state at the first point")
    rejected = driver.link.stats.rejected
    driver.move_to(100.0, 150.0, 20.0, wait=True)  # the straight line passes the base at 43 mm
    assert driver.link.stats.rejected == rejected
    assert np.array(firmware.fk(*arm.physical_angles())).ravel() == pytest.approx([100, 150, 20], abs=0.05)


def test_path_around_min_radius_is_the_target_alone_when_the_line_is_clear():
    from swiftpro_ros.driver.core import path_around_min_radius

    start, target = np.array([200.0, -50.0, 100.0]), np.array([220.0, 60.0, 80.0])
    assert [p.tolist() for p in path_around_min_radius(start, target, Mode.NORMAL)] == [target.tolist()]


def test_a_move_beyond_the_calibration_s_sampled_region_is_said_once_a_while(rig, tmp_path, caplog):
    import logging

    import yaml

    from swiftpro_ros.kinematics.region import SampledRegion

    arm, driver, port = rig
    left, right = np.meshgrid(np.arange(40.0, 81.0, 5.0), np.arange(20.0, 61.0, 5.0))  # poses recorded here only
    recorded = np.column_stack([np.full(left.size, 90.0), left.ravel(), right.ravel()])
    path = tmp_path / "calibration.yaml"
    path.write_text(yaml.safe_dump({"mode": 0, "geometry": perturbed_geometry(7).as_dict(),
                                    "calibration": {"sampled_region": SampledRegion.of(recorded).to_dict()}}))
    driver.model = ArmModel.from_file(Mode.NORMAL, str(path))
    inside, beyond = firmware.fk(90.0, 60.0, 40.0), firmware.fk(100.0, 110.0, 30.0)
    with caplog.at_level(logging.WARNING, logger="swiftpro_ros.driver"):
        driver.move_to(*np.ravel(inside), wait=True)
        assert "beyond the region the calibration's poses sampled" not in caplog.text
        driver.move_to(*np.ravel(beyond), wait=True)
        assert caplog.text.count("beyond the region the calibration's poses sampled") == 1
        assert "L 40..80 deg, R 20..60 deg" in caplog.text
        driver.move_to(*np.ravel(firmware.fk(110.0, 112.0, 28.0)), wait=True)  # beyond again, within the minute
        assert caplog.text.count("beyond the region the calibration's poses sampled") == 1
