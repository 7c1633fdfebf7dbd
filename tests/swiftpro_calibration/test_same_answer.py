"""A calibration gives the same answer on every machine and in any row order: the same data
shuffled, or perturbed at rounding level (1e-12 relative), give the same decisions (terms kept,
parameters free, refused or not) and parameters within 1e-3 of their standard deviations. No
decision may sit on a knife-edge that rounding (another BLAS kernel) can cross."""
import numpy as np
import pytest

from helpers.calibration import SETUPS, tracker_free_session
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.pipeline import fit_choosing_terms
from swiftpro_calibration.planning import candidate_poses
from swiftpro_calibration.report import refusal
from swiftpro_calibration.solver import FitOptions
from swiftpro_ros.kinematics import plausibility
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.tracker import TrackerPose
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import drawn


def tracked(seed: int, scale: float, poses: int, tracker: TrackerPose | None = None) -> PoseData:
    truth = perturbed_geometry(seed, scale=scale)
    angles = candidate_poses(poses, seed=seed + 30)
    return PoseData(angles, measured_points(truth, angles, 0.02, seed=seed, errors=drawn(seed), tracker=tracker))


def benchmark_set(seed: int, poses: int) -> PoseData:
    """One of bench_calibration.py's near-arm sets: there, stopping a step early moved parameters 0.13 sigma."""
    truth = perturbed_geometry(seed)
    angles = candidate_poses(poses + 2000, seed=100 + seed + poses)[:poses]
    return PoseData(angles, measured_points(truth, angles, 0.02, seed=200 + seed + poses, errors=drawn(seed)))


CASES = {
    "near arm, 150 poses": (lambda: tracked(3, 1.0, 150), FitOptions()),
    "near arm, 2000 poses (the benchmark's)": (lambda: benchmark_set(3, 2000), FitOptions()),
    "5x as far off, 40 poses": (lambda: tracked(8, 5.0, 40), FitOptions()),
    "3x as far off, 600 poses, tracker frame": (
        lambda: tracked(5, 3.0, 600, TrackerPose.from_xyz_rpy((500.0, 200.0, -30.0), (0.01, 0.02, -1.2))),
        FitOptions(identify_tracker=True)),
    "tracker-free, contacts and holes": (lambda: tracker_free_session(perturbed_geometry(4, scale=2.0), seed=4),
                                         FitOptions(setups=SETUPS)),
}


def decided(data: PoseData, options: FitOptions):
    result, _ = fit_choosing_terms(data, options, None)
    return result, (result.terms, tuple(result.free), bool(refusal(result)))


def shuffled(data: PoseData, seed: int) -> PoseData:
    return data.subset(np.random.default_rng(seed).permutation(len(data)))


def rounded(data: PoseData, seed: int) -> PoseData:
    rng = np.random.default_rng(seed)
    points = None if data.points_mm is None \
        else data.points_mm * (1 + 1e-12 * rng.standard_normal(data.points_mm.shape))
    angles = data.angles_deg * (1 + 1e-12 * rng.standard_normal(data.angles_deg.shape))
    return PoseData(angles, points, data.surface, data.grid_mm, data.template)


@pytest.mark.parametrize("case", CASES)
def test_the_same_data_in_another_order_or_rounded_give_the_same_calibration(case):
    make, options = CASES[case]
    data = make()
    first, decisions = decided(data, options)
    assert not decisions[2], "an ordinary arm must calibrate"
    for variant in (shuffled(data, 1), shuffled(data, 2), rounded(data, 3)):
        again, again_decisions = decided(variant, options)
        assert again_decisions == decisions
        moved = {n: abs(again.values[n] - first.values[n]) / first.std[n] for n in first.free}
        assert max(moved.values()) < 1e-3, max(moved.items(), key=lambda item: item[1])


@pytest.mark.parametrize("scale", [1.0, 3.0, 5.0])
def test_ordinary_arms_near_and_far_are_calibrated_on_few_poses_not_refused(scale):
    # Seeds no other test draws; 40 poses, where the data see least and the prior holds most.
    # (a drawn arm whose own loops would jam somewhere in the workspace is no arm: left out)
    seeds = [seed for seed in range(21, 40) if not plausibility.problems(perturbed_geometry(seed, scale=scale),
                                                                          toggle_slack_mm=0.0)][:4]
    refused = {}
    for seed in seeds:
        result, decisions = decided(tracked(seed, scale, 40), FitOptions())
        if decisions[2]:
            refused[seed] = result.estimate.geometry
    assert not refused
