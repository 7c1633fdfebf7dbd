"""The driver's integration behaviours against the maker's firmware itself (3.2.0 built from its tag,
the released 4.10.0) on the emulated board, moving the simulated body in real time: what
``test_both_firmwares.py``, ``test_probe.py`` and ``test_following.py`` hold against the simulator
holds against the firmware. Where a check needs the body's truth, it is the body's (the emulated
board has no simulator state to ask). Skipped, with one line, where simavr or the images are missing."""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np
import pytest

from helpers.waiting import wait_for
from swiftpro_ros.driver.core import SwiftproDriver
from swiftpro_ros.driver.following import Follower, Outcome
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.driver.trajectory import cartesian_path
from swiftpro_ros.errors import UnreachableError
from swiftpro_ros.kinematics import firmware, firmware_v4, vector_loop
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.protocol.dialects import GRBL_4, MARLIN_3
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim import board
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.emulated import EmulatedPort
from swiftpro_ros.sim.scene import Scene
from swiftpro_ros.sim.truth import perturbed_geometry

MISSING = board.missing()
pytestmark = pytest.mark.skipif(bool(MISSING), reason=MISSING)
FIRMWARES = ["3.2.0", "4.10.0"]
TARGETS = [(220.0, 40.0, 110.0), (180.0, -90.0, 60.0), (260.0, 20.0, 150.0)]
# A 12-bit sensor's count (0.088 deg) read at the boot's sync, at the tool: where the firmware
# steps from is that far from the body's truth.
SYNC_MM = 0.3


def kinematics_of(version: str):
    return firmware_v4 if version.startswith("4.") else firmware


@contextmanager
def on_the_firmware(tmp_path, version: str, arm: SimulatedArm | None = None, model: ArmModel | None = None):
    """(arm, port, link, driver): the driver connected to ``version`` itself, reports at 20 Hz asked."""
    arm = arm or SimulatedArm()
    with EmulatedPort(arm, tmp_path / f"tty-itself-{version}", firmware=version) as port:
        port.say = lambda line: None  # lagging the wall clock is said by the benchmark, not here
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        driver = SwiftproDriver(link, model or ArmModel(Mode.NORMAL), report_rate_hz=20.0)
        try:
            link.open(wait_s=5.0)
            driver.wait_ready(60.0)
            yield arm, port, link, driver
        finally:
            link.close()


def aimed_tool_point(arm: SimulatedArm, version: str, target) -> np.ndarray:
    """Where the body's tool is at the joints the firmware's own IK gives for ``target``."""
    return vector_loop.tool_point(arm.geometry, *np.ravel(kinematics_of(version).ik(*target)))[0]


@pytest.mark.parametrize("version", FIRMWARES)
def test_the_driver_reads_each_images_version_speaks_its_dialect_and_gets_its_reports(tmp_path, version):
    with on_the_firmware(tmp_path, version) as (_, _, link, driver):
        assert driver.firmware_version == version
        assert link.dialect == (GRBL_4 if version.startswith("4.") else MARLIN_3)
        assert driver.model.kinematics is kinematics_of(version)
        reports = link.stats.reports
        wait_for(lambda: driver.state.valid and link.stats.reports >= reports + 5, 10.0, "position reports")


@pytest.mark.parametrize("version", FIRMWARES)
def test_moves_land_where_the_firmwares_own_kinematics_send_them_and_a_target_out_of_reach_is_refused(tmp_path,
                                                                                                     version):
    with on_the_firmware(tmp_path, version) as (arm, _, link, driver):
        for target in TARGETS:
            driver.move_to(*target, wait=True)
            assert arm.true_tool_point() == pytest.approx(aimed_tool_point(arm, version, target), abs=SYNC_MM)
        sent = link.stats.sent
        with pytest.raises(UnreachableError):
            driver.move_to(400.0, 0.0, 100.0, wait=True)
        assert link.stats.sent == sent  # refused before anything went to the firmware
        assert link.stats.failed == 0 and link.stats.rejected == 0


@pytest.mark.parametrize("version", FIRMWARES)
def test_after_a_detach_and_a_hand_move_the_next_move_lands_where_sent(tmp_path, version):
    with on_the_firmware(tmp_path, version) as (arm, _, _, driver):
        driver.move_to(*TARGETS[1], wait=True)
        driver.set_attached(False).wait(5)
        wait_for(lambda: not any(arm.motors_on[:3]), 5.0, "the motors off")
        b, l, r = arm.physical_angles()
        arm.move_by_hand(b + 15.0, l - 10.0, r + 8.0)
        driver.move_to(*TARGETS[0], wait=True)
        assert arm.true_tool_point() == pytest.approx(aimed_tool_point(arm, version, TARGETS[0]), abs=SYNC_MM)


@pytest.mark.parametrize("version", FIRMWARES)
def test_a_board_that_restarts_on_its_own_gets_its_settings_back_and_the_next_move_lands(tmp_path, version):
    with on_the_firmware(tmp_path, version) as (arm, port, link, driver):
        driver.move_to(*TARGETS[0], wait=True)
        resets = link.stats.board_resets  # the open's boot is one
        port.reset_board()  # a brown-out: the firmware boots again with the port still open
        wait_for(lambda: link.stats.board_resets > resets, 30.0, "the start banner")
        reports = link.stats.reports
        wait_for(lambda: driver.ready, 60.0, "the settings restored")
        wait_for(lambda: link.stats.reports >= reports + 5, 10.0, "position reports again (asked for again)")
        driver.move_to(*TARGETS[2], wait=True)
        assert arm.true_tool_point() == pytest.approx(aimed_tool_point(arm, version, TARGETS[2]), abs=SYNC_MM)


@pytest.mark.parametrize("version", FIRMWARES)
def test_a_calibrated_model_puts_the_tool_on_target_through_the_firmware_itself(tmp_path, version):
    truth = perturbed_geometry(7)
    model = ArmModel.from_file(Mode.NORMAL, truth.save(tmp_path / "cal.yaml"))
    with on_the_firmware(tmp_path, version, SimulatedArm(truth), model) as (arm, _, _, driver):
        for target in TARGETS:
            driver.move_to(*target, wait=True)
            assert np.linalg.norm(arm.true_tool_point() - target) < SYNC_MM


@pytest.mark.parametrize("version", FIRMWARES)
def test_a_probe_closes_the_tip_switch_on_the_block_and_ends_at_its_start(tmp_path, version):
    scene = Scene()
    with on_the_firmware(tmp_path, version, SimulatedArm(scene=scene)) as (arm, _, _, driver):
        probed = driver.probe(215.0, 40.0, -60.0)  # the block, 9.5 mm below
        joints = np.array(probed.angles_deg)
        height = scene.height_above_surface(vector_loop.tool_point(arm.geometry, *joints)[0])
        # the switch's depth, within a sensor count at the tool and one fine step
        assert height == pytest.approx(-scene.spring_travel_mm, abs=0.3)
        assert not arm.tip_switch and not arm.is_moving()
        assert arm.true_tool_point()[2] == pytest.approx(aimed_tool_point(arm, version, (215.0, 40.0, -60.0))[2],
                                                         abs=1.5)


def quarter_arc(radius: float = 60.0, speed: float = 30.0) -> tuple[np.ndarray, np.ndarray]:
    """Points and times of a quarter circle round (200, 0, 100) at ``speed`` mm/s: 3 s, 60 moves."""
    angle = np.linspace(0.0, np.pi / 2, 60)
    points = np.stack([200.0 + radius * np.cos(angle), radius * np.sin(angle), np.full_like(angle, 100.0)], axis=1)
    return points, angle * radius / speed


@pytest.mark.parametrize("version", FIRMWARES)
def test_an_arc_is_followed_to_its_end_close_to_its_path_and_the_next_commands_are_answered_at_once(tmp_path,
                                                                                                  version):
    # 60 moves without a halt: more G/M lines than 4.x's 20 reply slots (reply_slots.py).
    with on_the_firmware(tmp_path, version) as (_, _, _, driver):
        points, times = quarter_arc()
        driver.move_to(*points[0], wait=True)
        job = Follower(driver).follow(cartesian_path(driver.model, points, times, points[0]))
        assert job.wait(times[-1] + 30.0) is Outcome.SUCCEEDED, job.message
        moving = [p for p in job.samples if 0.3 < p.elapsed_s < times[-1]]
        assert len(moving) >= 3
        # the reports' angles through 12-bit sensors, against the path
        assert np.sqrt(np.mean([p.path_deviation_mm ** 2 for p in moving])) < 1.0
        assert driver.reached_point() == pytest.approx(points[-1], abs=0.5)
        # Both run moves slower than their F says (4.x: its sensor reads starve the steppers; 3.2.0:
        # its G0 law and its reports): the follower makes up what the reports show late. Without
        # that, the largest lateness here was 0.5 s (the measure's limit) on 3.2.0, 0.3 s on 4.10.0.
        assert max(p.lateness_s for p in moving) < {"3.2.0": 0.4, "4.10.0": 0.22}[version]
        for on in (True, False):
            assert driver.set_pump(on).wait(3.0) is not None


@pytest.mark.parametrize("version", FIRMWARES)
def test_a_move_after_a_stop_mid_path_is_answered_and_lands_where_sent(tmp_path, version):
    with on_the_firmware(tmp_path, version) as (arm, _, _, driver):
        points, times = quarter_arc()
        driver.move_to(*points[0], wait=True)
        job = Follower(driver).follow(cartesian_path(driver.model, points, times, points[0]))
        wait_for(lambda: len(job.samples) > 0 and job.samples[-1].elapsed_s > 1.5, 10.0, "1.5 s of the path")
        driver.stop().wait(5.0)
        assert job.wait(5.0) is Outcome.STOPPED
        target = TARGETS[0]
        driver.move_to(*target, wait=True)
        assert driver.set_pump(True).wait(3.0) is not None
        assert arm.true_tool_point() == pytest.approx(aimed_tool_point(arm, version, target), abs=SYNC_MM)
