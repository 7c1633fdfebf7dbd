"""After a detach and a hand move, 3.2.0 plans the next G0 from where it believed the arm was; the
driver re-reads the encoders first (M17), so no move goes wrong."""
import numpy as np
import pytest

from swiftpro_ros.driver.core import SwiftproDriver
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort

TARGET = (220.0, 40.0, 110.0)


@pytest.fixture
def arm_and_link(tmp_path):
    arm = SimulatedArm(time_scale=10.0)  # nominal: the firmware's target is where the tool goes
    with SimulatedPort(arm, tmp_path / "tty") as port:
        link = SerialLink(str(port.link_path))
        assert link.open(wait_s=3.0)
        link.wait_for_firmware(10.0)  # opening the port reset the board
        yield arm, link
        link.close()


def hand_move(arm: SimulatedArm) -> None:
    b, l, r = arm.physical_angles()
    arm.move_by_hand(b + 15.0, l - 10.0, r + 8.0)


def test_the_firmware_moves_from_its_old_position_after_a_hand_move_until_m17(arm_and_link):
    arm, link = arm_and_link
    link.request("M2019")
    hand_move(arm)
    link.request("G0", 10.0, X=TARGET[0], Y=TARGET[1], Z=TARGET[2], F=6000)
    link.request("G2203", 10.0)
    off = np.linalg.norm(arm.true_tool_point() - TARGET)
    assert off > 10.0  # the hand's displacement stays in every later move
    link.request("M17", 5.0)
    link.request("G0", 10.0, X=TARGET[0], Y=TARGET[1], Z=TARGET[2] + 1, F=6000)
    link.request("G2203", 10.0)
    assert arm.true_tool_point() == pytest.approx(np.add(TARGET, (0, 0, 1)), abs=0.3)


def test_the_driver_resynchronises_before_the_first_move_after_a_detach(arm_and_link):
    arm, link = arm_and_link
    driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=50.0)
    driver.set_attached(False).wait(5)
    hand_move(arm)
    driver.move_to(*TARGET, wait=True)
    assert arm.true_tool_point() == pytest.approx(TARGET, abs=0.3)
