import numpy as np

from swiftpro_ros.kinematics.geometry import INDEX, Geometry
from swiftpro_ros.sim.truth import SIGMAS, perturbed_geometry


def test_perturbation_is_reproducible_per_seed_and_differs_between_seeds():
    assert np.array_equal(perturbed_geometry(7).values, perturbed_geometry(7).values)
    assert not np.array_equal(perturbed_geometry(7).values, perturbed_geometry(8).values)


def test_deviations_are_realistic_tenths_of_a_mm_and_degree():
    deviations = np.array([perturbed_geometry(s).values - Geometry.nominal().values for s in range(200)])
    assert np.all(np.abs(deviations) <= 3 * SIGMAS + 1e-12)
    length = INDEX["lower_arm_mm"]
    assert 0.1 < deviations[:, length].std() < 0.4
    assert 0.1 < deviations[:, INDEX["left_offset_deg"]].std() < 0.5


def test_four_bars_are_no_longer_parallelograms():
    g = perturbed_geometry(7)
    assert g["connecting_rod_mm"] != g["lower_arm_mm"]
    assert g["crank_mm"] != g["lever_mm"]
    assert g["front_rod_mm"] != g["upper_arm_mm"]
