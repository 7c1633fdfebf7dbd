"""The driver against both firmware generations the arm ships with (3.2.0 Marlin based, 4.10.0 Grbl
based): it reads the version and speaks that dialect; every behaviour here holds on both."""
from dataclasses import replace

import numpy as np
import pytest

from helpers.waiting import wait_for
from swiftpro_ros.driver.core import SwiftproDriver
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.kinematics import firmware, firmware_v4
from swiftpro_ros.kinematics.firmware import Mode, Reach
from swiftpro_ros.protocol.dialects import GRBL_4, MARLIN_3
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import UnmodelledErrors

FIRMWARES = ["3.2.0", "4.10.0"]
TARGETS = [(220.0, 40.0, 110.0), (180.0, -90.0, 60.0), (260.0, 20.0, 150.0)]


class Rig:
    def __init__(self, tmp_path, version: str, arm: SimulatedArm | None = None, model: ArmModel | None = None,
                 line_timing: bool = False, **link_options) -> None:
        self.arm = arm or SimulatedArm(time_scale=10.0)
        self.port = SimulatedPort(self.arm, tmp_path / f"tty-{version}", line_timing=line_timing, firmware=version)
        self.port.start()
        self.link = SerialLink(str(self.port.link_path), retry_period_s=0.1, **link_options)
        self.driver = SwiftproDriver(self.link, model or ArmModel(Mode.NORMAL), report_rate_hz=50.0)
        try:
            self.link.open(wait_s=3.0)
            self.driver.wait_ready(15.0)
        except BaseException:
            self.close()  # a link left open would retry the pty's path, which a later test reuses
            raise

    def close(self) -> None:
        self.link.close()
        self.port.stop()


@pytest.fixture(params=FIRMWARES)
def rig(request, tmp_path):
    made = Rig(tmp_path, request.param)
    yield made
    made.close()


def test_the_driver_reads_the_version_and_speaks_its_dialect(rig):
    version = rig.port.firmware.VERSION
    assert rig.driver.firmware_version == version
    four = version.startswith("4")
    assert rig.link.dialect == (GRBL_4 if four else MARLIN_3)
    assert rig.driver.model.kinematics is (firmware_v4 if four else firmware)
    # 50 Hz asked; 4.x gets at most 5 (faster reports slow its motion: Dialect.max_report_hz)
    assert rig.port.firmware.state.report_interval_s == pytest.approx(0.2 if four else 0.02, rel=0.1)
    assert rig.driver.reports_hz() == (5.0 if four else 50.0)
    wait_for(lambda: rig.driver.state.valid, 3.0, "position reports")


def test_moves_land_where_sent_in_the_firmware_generation_s_own_coordinates(rig):
    for target in TARGETS:
        rig.driver.move_to(*target, wait=True)
        assert not rig.arm.is_moving()
        assert rig.driver.reached_point() == pytest.approx(target, abs=0.3)
    assert rig.link.stats.failed == 0 and rig.link.stats.rejected == 0


def test_after_a_detach_and_a_hand_move_the_next_move_lands_where_sent(rig):
    rig.driver.move_to(*TARGETS[1], wait=True)
    rig.driver.set_attached(False).wait(5)
    b, l, r = rig.arm.physical_angles()
    rig.arm.move_by_hand(b + 15.0, l - 10.0, r + 8.0)
    rig.driver.move_to(*TARGETS[0], wait=True)
    assert rig.driver.reached_point() == pytest.approx(TARGETS[0], abs=0.3)


def test_after_a_quick_stop_the_next_move_lands_where_sent(rig):
    rig.driver.move_to(200.0, -60.0, 120.0, wait=True)
    rig.driver.move_to(200.0, 60.0, 120.0, speed_mm_min=600.0)
    wait_for(rig.arm.is_moving, 3.0, "the motion")
    rig.driver.stop().wait(5)
    wait_for(lambda: not rig.arm.is_moving(), 15.0, "the stop")
    if rig.link.dialect.realtime_stop is not None:
        assert rig.driver.reached_point()[1] < 50.0  # the reset byte acts at once
    # 3.2.0 reads M2000 only once the running G0 has queued its last segment (the G0 holds the
    # command loop): a single long move is stopped at its very end (docs/firmware.md).
    rig.driver.move_to(*TARGETS[0], wait=True)
    assert rig.driver.reached_point() == pytest.approx(TARGETS[0], abs=0.3)


def test_settings_come_back_after_the_cable_is_pulled(rig):
    rig.port.unplug(for_seconds=0.3)  # the new port's open resets the board
    wait_for(lambda: rig.link.stats.reconnects == 1, 5.0, "the reconnection")
    wait_for(lambda: rig.driver.ready and rig.port.firmware.state.report_interval_s > 0, 15.0, "the settings")
    rig.driver.move_to(*TARGETS[2], wait=True)
    assert rig.driver.reached_point() == pytest.approx(TARGETS[2], abs=0.3)


@pytest.mark.parametrize("version", FIRMWARES)
@pytest.mark.parametrize("in_flight", [1, 2, 3, 4])
def test_no_command_is_lost_at_any_max_in_flight_with_the_real_buffer_sizes(tmp_path, version, in_flight):
    # Every byte takes its line time, so lines arrive while the firmware runs the one before them.
    made = Rig(tmp_path, version, SimulatedArm(time_scale=5.0), line_timing=True, max_in_flight=in_flight)
    try:
        before, link_before = made.port.stats.lines_received, replace(made.link.stats)
        moves = [made.driver.move_to(200.5 + 30 * (i % 2), -10.25 + i, 100.75, speed_mm_min=20000.0)
                 for i in range(12)]
        for move in moves:
            move.wait(30)
        assert made.port.stats.bytes_dropped == 0
        assert made.link.stats.failed == link_before.failed and made.link.stats.resent == link_before.resent
        assert made.port.stats.lines_received - before >= 12
    finally:
        made.close()


@pytest.mark.parametrize("version", FIRMWARES)
def test_a_calibrated_model_puts_the_tool_on_target_on_both(tmp_path, version):
    truth = perturbed_geometry(7)
    calibration_file = truth.save(tmp_path / "cal.yaml")
    made = Rig(tmp_path, version, SimulatedArm(truth, time_scale=10.0),
               ArmModel.from_file(Mode.NORMAL, calibration_file))
    try:
        for target in TARGETS:
            made.driver.move_to(*target, wait=True)
            assert np.linalg.norm(made.arm.true_tool_point() - target) < 0.05
    finally:
        made.close()


@pytest.mark.parametrize("version", FIRMWARES)
def test_with_corrections_the_driver_takes_out_the_encoder_error_at_sync_and_the_backlash(tmp_path, version):
    """The firmware steps open loop from where it last read the encoders; their error there and
    here, and the drives' backlash, ride along. The driver learns what its commands read as
    (approaching every target from the same side): the tool lands where the corrected model says."""
    truth = perturbed_geometry(7)
    amplitude, phase = np.array([0.25, 0.25, 0.25]), np.array([30.0, 200.0, 100.0])
    errors = UnmodelledErrors(encoder_amplitude_deg=tuple(amplitude), encoder_phase_deg=tuple(phase),
                              backlash_deg=(0.3, 0.3, 0.3))
    # joint = reading - a sin(reading + phase), to first order: the model's harmonics.
    cos_deg, sin_deg = -amplitude * np.sin(np.radians(phase)), -amplitude * np.cos(np.radians(phase))
    corrections = {f"{joint}_encoder_{kind}_deg": float(values[k])
                   for k, joint in enumerate(("base", "left", "right"))
                   for kind, values in (("cos", cos_deg), ("sin", sin_deg))}
    path = truth.save(tmp_path / "cal.yaml", extra={"corrections": corrections})
    rng = np.random.default_rng(5)
    targets = [p for p in (np.ravel(firmware.fk(*a)) for a in rng.uniform([20, 20, 15], [160, 110, 95], (40, 3)))
               if firmware.reach(*p) == Reach.OK][:16]
    off = {}
    for name, model in (("corrected", ArmModel.from_file(Mode.NORMAL, path)),
                        ("geometry only", ArmModel.from_file(Mode.NORMAL, truth.save(tmp_path / "rigid.yaml")))):
        folder = tmp_path / name.replace(" ", "_")
        folder.mkdir()
        made = Rig(folder, version, SimulatedArm(truth, time_scale=10.0, errors=errors), model)
        try:
            off[name] = []
            for target in targets:
                made.driver.move_to(*target, wait=True)
                off[name].append(float(np.linalg.norm(made.arm.true_tool_point() - target)))
        finally:
            made.close()
    # Once a few moves have taught it the stepping, within the 12-bit readings' step (~0.2 mm).
    assert np.median(off["corrected"][-8:]) < 0.15 and max(off["corrected"][-8:]) < 0.6
    assert np.mean(off["geometry only"][-8:]) > 2.5 * np.mean(off["corrected"][-8:])


def test_on_4x_a_poll_of_the_angles_at_rest_whose_every_reply_is_lost_is_polled_again_and_the_move_lands(tmp_path):
    # 4.x says a move has ended by the angles read twice alike (P2200): a poll the line lost four
    # times had failed the move (seen once in the soak at 5 %/5 %).
    made = Rig(tmp_path, "4.10.0")
    try:
        made.driver.move_to(*TARGETS[0], wait=True)
        base = made.port.stats.pattern_matches
        made.port.faults = replace(made.port.faults, drop_pattern=r"^\$\d+ ok B", drop_matches=tuple(
            base + k for k in range(1, 5)))  # the first poll's reply, each of its four sends
        made.driver.move_to(*TARGETS[1], wait=True)
        assert made.driver.reached_point() == pytest.approx(TARGETS[1], abs=0.3)
        assert made.port.stats.lines_not_sent == 4
    finally:
        made.close()


def test_on_4x_a_moves_lost_reply_is_taken_as_done_once_the_arm_stands_at_its_end(tmp_path):
    # 4.x holds a G0's reply until the arm is idle, and answers queries at once: no later reply
    # proves a lost one. A move whose reply the cable dropped had waited to its deadline and failed.
    made = Rig(tmp_path, "4.10.0")
    try:
        made.driver.move_to(*TARGETS[0], wait=True)
        made.port.faults = replace(made.port.faults, drop_pattern=r"^\$\d+ ok$")  # every bare ok: the G0s'
        made.driver.move_to(*TARGETS[1], wait=True)
        assert made.driver.reached_point() == pytest.approx(TARGETS[1], abs=0.3)
        assert made.link.stats.presumed >= 1 and made.port.stats.lines_not_sent >= 1
        made.port.faults = replace(made.port.faults, drop_pattern=None)
        made.driver.move_to(*TARGETS[2], wait=True)  # and the next goes as ever
        assert made.driver.reached_point() == pytest.approx(TARGETS[2], abs=0.3)
    finally:
        made.close()
