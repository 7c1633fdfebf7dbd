"""Calibration on data recorded from the simulated arm as a user would get it: angles as the
firmware reports them (P2200: 12-bit encoders, 2 decimals) and tracker points (0.02 mm noise)."""
import numpy as np
import pytest

from helpers.calibration import refit_from_off_the_truth
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.planning import candidate_poses
from swiftpro_calibration.solver import fit
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.protocol.messages import parse_command, parse_reply_line
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.firmware_v3 import Firmware3
from swiftpro_ros.sim.tracker import LaserTracker
from swiftpro_ros.sim.truth import perturbed_geometry


class FakeClock:
    t = 0.0

    def __call__(self) -> float:
        return self.t


def record(seed: int, poses: int = 300) -> PoseData:
    clock = FakeClock()
    arm = SimulatedArm(perturbed_geometry(seed), clock=clock)
    fw = Firmware3(arm)
    tracker = LaserTracker(arm, noise_mm=0.02, seed=seed)
    angles, points = [], []
    for i, pose in enumerate(candidate_poses(poses, seed=100 + seed)):
        x, y, z = (float(v) for v in firmware.fk(*pose))
        fw.execute(parse_command(f"#{i} G0 X{x:.4f} Y{y:.4f} Z{z:.4f} F6000"))
        clock.t += 30.0  # the move is over
        reported = parse_reply_line(fw.execute(parse_command("#1 P2200")).reply).values()
        angles.append([reported["B"], reported["L"], reported["R"]])
        points.append(np.mean([tracker.measure().point_mm for _ in range(10)], axis=0))
    return PoseData(np.array(angles), np.array(points))


@pytest.mark.parametrize("seed", [3, 7])
def test_fit_on_recorded_data_recovers_the_geometry_within_3_sigma(seed):
    data = record(seed)
    truth = perturbed_geometry(seed)
    result = fit(data)
    assert result.rms_after_mm < result.rms_before_mm / 5
    start, refit = refit_from_off_the_truth(data, truth)
    assert min(abs(z) for z in start.values()) > 3.0  # a fit that barely moved would fail
    assert max(abs(z) for z in refit.values()) < 3.0, refit
