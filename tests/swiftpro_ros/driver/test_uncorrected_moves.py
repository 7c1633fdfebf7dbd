"""A plan's poses are the firmware's: sent uncorrected, a calibrated driver still puts the arm at
the planned angles (the quick start's plan row 3 failed E22 through the calibration)."""
import numpy as np
import pytest

from swiftpro_calibration.planning import candidate_poses
from swiftpro_ros.driver.core import SwiftproDriver
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.errors import UnreachableError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort
from swiftpro_ros.sim.truth import perturbed_geometry


def test_a_planned_pose_refused_through_the_calibration_is_reached_at_its_planned_angles_uncorrected(tmp_path):
    angles = np.array([142.4022, 129.6411, 9.4522])  # at the minimum radius once the calibration moves L
    target = np.ravel(firmware.fk(*angles))
    arm = SimulatedArm(time_scale=10.0)
    with SimulatedPort(arm, tmp_path / "tty") as port:
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        driver = SwiftproDriver(link, ArmModel(Mode.NORMAL, perturbed_geometry(7)), report_rate_hz=50.0)
        try:
            link.open(wait_s=3.0)
            driver.wait_ready(15.0)
            with pytest.raises(UnreachableError, match="inside the minimum radius"):
                driver.move_to(*target, wait=True)  # refused before sending, in words
            driver.move_to(*target, wait=True, uncorrected=True)
            assert np.array(driver.read_angles()) == pytest.approx(angles, abs=0.2)  # the planned pose
            for pose in candidate_poses(5, seed=3):  # and any planned pose, likewise
                driver.move_to(*np.ravel(firmware.fk(*pose)), wait=True, uncorrected=True)
                assert np.array(driver.read_angles()) == pytest.approx(pose, abs=0.2)
        finally:
            link.close()
