import numpy as np
import pytest

from swiftpro_calibration import problem as problem_module
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.planning import candidate_poses
from swiftpro_calibration.problem import (
    MAX_BLOCK_POSES,
    MIN_BLOCK_POSES,
    TRACKER_NAMES,
    WORKERS,
    Estimate,
    Problem,
    block_size,
)
from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.sim.dataset import measured_points


@pytest.fixture(scope="module")
def many_poses(truth) -> PoseData:
    angles = candidate_poses(5000, seed=4)
    return PoseData(angles, measured_points(truth, angles, 0.02, seed=6))


@pytest.mark.parametrize("poses", [1, 100, 2047, 5000, 10_000, 16_385, 1_000_000])
def test_blocks_are_equal_and_bounded(poses):
    size = block_size(poses)
    blocks = -(-poses // size)
    assert size <= max(MAX_BLOCK_POSES, 1)
    assert size * blocks - poses < blocks  # equal up to the remainder
    if poses >= WORKERS * MIN_BLOCK_POSES:
        assert blocks >= WORKERS  # every core gets a block


def test_jacobian_blocks_give_the_dense_normal_matrix_gradient_and_r_factor(many_poses, truth, monkeypatch):
    # Blocks of at most 1500 poses: several blocks on any machine, whatever its number of cores.
    monkeypatch.setattr(problem_module, "MAX_BLOCK_POSES", 1500)
    problem = Problem(many_poses, prior=False)  # the data's blocks alone
    residual, jac = problem.residuals(Estimate(truth), derivatives=True)
    assert len(jac.blocks) == 4  # 5000 poses in blocks of 1250
    dense = vector_loop.solve(truth, *many_poses.angles_deg.T,
                              derivatives=True).d_tool_d_params.reshape(-1, jac.n_unknowns)
    weights = np.random.default_rng(1).uniform(0.5, 1.5, len(many_poses))
    row_weights = np.repeat(weights, 3)
    assert np.allclose(jac.normal(), dense.T @ dense, rtol=1e-12, atol=1e-9)
    assert np.allclose(jac.normal(weights), dense.T @ (row_weights[:, None] * dense), rtol=1e-12, atol=1e-9)
    assert np.allclose(jac.gradient(weights, residual), dense.T @ (row_weights * residual.ravel()),
                       rtol=1e-10, atol=1e-9)
    r = jac.triangle()
    assert np.allclose(r.T @ r, dense.T @ dense, rtol=1e-10, atol=1e-7)
    assert np.allclose(jac.per_pose().reshape(-1, jac.n_unknowns), dense)


def test_tracker_columns_are_the_derivatives_of_the_measured_point(many_poses, truth):
    problem = Problem(many_poses.subset(np.arange(300)), identify_tracker=True)
    estimate = problem.initial_estimate(truth)
    _, jac = problem.residuals(estimate, derivatives=True)
    analytic = jac.per_pose()
    n = len(problem.names) - len(TRACKER_NAMES)
    h = 1e-6
    for k in range(n, len(problem.names)):
        step = np.zeros(len(problem.names))
        step[k] = h
        up, _ = problem.residuals(problem.step(estimate, step))
        down, _ = problem.residuals(problem.step(estimate, -step))
        poses = slice(0, problem.n_poses)  # the data's rows (the prior's follow)
        assert np.abs((up[poses] - down[poses]) / (2 * h) - analytic[:, :, k]).max() < 1e-5, problem.names[k]
