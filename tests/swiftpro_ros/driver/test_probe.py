"""The probing move: down in short steps until the tip switch closes, on both firmwares, against a
simulated arm in a scene (an imperfect arm with its unmodelled errors over a tilted table and a block)."""
import contextlib

import numpy as np
import pytest

from swiftpro_ros.driver.core import SwiftproDriver
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.errors import ProbeError, UnreachableError
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import SimulatedPort
from swiftpro_ros.sim.scene import Scene
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import drawn

SCENE = Scene()
FIRMWARES = ["3.2.0", "4.10.0"]


@contextlib.contextmanager
def probing(tmp_path, firmware: str):
    arm = SimulatedArm(perturbed_geometry(7), time_scale=10.0, errors=drawn(7), scene=SCENE)
    with SimulatedPort(arm, tmp_path / "tty", firmware=firmware) as port:
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        driver = SwiftproDriver(link, ArmModel(Mode.NORMAL), report_rate_hz=20.0)
        link.open(wait_s=3.0)
        try:
            driver.wait_ready(10.0)
            yield arm, driver
        finally:
            link.close()


def height_above_surface(arm: SimulatedArm, readings: tuple[float, float, float]) -> float:
    """Where the true tool was at these readings, above the surface under it (mm)."""
    joints = arm.errors.joint_from_reading(np.array(readings))
    return SCENE.height_above_surface(arm.errors.tool_points(arm.geometry, joints)[0])


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_a_probe_returns_the_angles_where_the_cup_gave_its_spring_travel_and_ends_at_its_start(tmp_path, firmware):
    with probing(tmp_path, firmware) as (arm, driver):
        for x, y in ((215.0, 40.0), (170.0, -130.0)):  # the block, the table
            probed = driver.probe(x, y, -60.0)
            # the switch's depth, within the 12-bit readings' step at the tool and one fine step
            assert height_above_surface(arm, probed.angles_deg) == pytest.approx(-SCENE.spring_travel_mm, abs=0.25)
            assert not arm.is_moving() and not arm.tip_switch
            assert driver.reached_point()[2] == pytest.approx(-60.0, abs=1.5)  # back up at the start


def test_a_probe_deeper_than_the_arm_reaches_goes_as_deep_as_it_can_and_says_so(tmp_path):
    with probing(tmp_path, "3.2.0") as (arm, driver):
        probed = driver.probe(170.0, -130.0, -80.0, max_depth_mm=100.0)  # the table is within reach below
        assert height_above_surface(arm, probed.angles_deg) == pytest.approx(-SCENE.spring_travel_mm, abs=0.25)
        arm.scene = Scene(table=type(SCENE.table)(-200.0))  # no table within reach at all
        with pytest.raises(ProbeError, match="as deep as the arm reaches there"):
            driver.probe(170.0, -130.0, -80.0, max_depth_mm=100.0)


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_nothing_within_the_depth_is_refused_and_the_arm_is_back_at_its_start(tmp_path, firmware):
    with probing(tmp_path, firmware) as (arm, driver):
        with pytest.raises(ProbeError, match="nothing touched within 8 mm"):
            driver.probe(215.0, 40.0, -60.0, max_depth_mm=8.0)
        assert driver.reached_point()[2] == pytest.approx(-60.0, abs=1.5) and not arm.tip_switch


def test_a_probe_that_starts_pressed_or_would_leave_the_reach_is_refused_before_it_descends(tmp_path):
    with probing(tmp_path, "3.2.0") as (arm, driver):
        with pytest.raises(UnreachableError, match="start is unreachable"):
            driver.probe(215.0, 40.0, -160.0)  # below what the firmware reaches
        arm.tip_switch = True  # held down by hand
        with pytest.raises(ProbeError, match="closed already"):
            driver.probe(215.0, 40.0, -60.0)


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_a_stop_ends_a_probe_where_the_arm_is(tmp_path, firmware):
    import threading
    import time

    with probing(tmp_path, firmware) as (arm, driver):
        outcome: list[Exception] = []

        def probe() -> None:
            try:
                driver.probe(215.0, 40.0, -20.0, speed_mm_min=200.0)  # 50 mm to come down, slowly
            except Exception as error:  # noqa: BLE001 - the outcome is the test's
                outcome.append(error)
        worker = threading.Thread(target=probe)
        worker.start()
        time.sleep(1.0)
        driver.stop().wait(5)
        worker.join(timeout=30)
        assert not worker.is_alive()
        assert len(outcome) == 1 and isinstance(outcome[0], ProbeError) and "stopped" in str(outcome[0])
        assert not arm.tip_switch  # it did not go on down to the block
