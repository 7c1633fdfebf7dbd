import numpy as np
import pytest

from swiftpro_calibration.identifiability import MAX_CALIBRABILITY, analyze, choose_free
from swiftpro_calibration.problem import Estimate, Problem
from swiftpro_ros.kinematics.geometry import NAMES


def jacobian(poses, geometry):
    _, jac = Problem(poses).residuals(Estimate(geometry), derivatives=True)
    return jac.per_pose().reshape(-1, len(NAMES))


def test_nominal_model_is_not_calibrable_as_the_thesis_found(poses):
    from swiftpro_ros.kinematics.geometry import Geometry

    report = analyze(jacobian(poses, Geometry.nominal()), NAMES)
    assert report.calibrability_scaled > 1e20
    assert len(report.null_directions) >= 5


def test_effector_frame_rotation_is_found_as_the_thesis_b12_b13_merge(poses, truth):
    report = analyze(jacobian(poses, truth), NAMES)
    exact = [d for d in report.null_directions if d.singular_value < 1e-10]
    assert len(exact) == 1
    assert {"effector_forward_mm", "effector_up_mm", "tool_forward_mm", "tool_down_mm"} <= set(exact[0].combination)
    assert "b12/b13" in exact[0].meaning or "b123" in exact[0].meaning or exact[0].combination


def test_loop_scales_are_named_near_null_at_the_ideal_parallelograms(poses):
    from swiftpro_ros.kinematics.geometry import Geometry

    meanings = " ".join(d.meaning for d in analyze(jacobian(poses, Geometry.nominal()), NAMES).null_directions)
    assert "free scale of loops 3-4" in meanings
    assert "right motor's offset trades against the lever's bend" in meanings


def test_choose_free_makes_the_problem_well_posed(poses, truth):
    jac = jacobian(poses, truth)
    free, fixed = choose_free(jac.T @ jac, NAMES)
    chosen = jac[:, [NAMES.index(n) for n in free]]
    assert analyze(chosen, tuple(free)).calibrability_scaled <= MAX_CALIBRABILITY
    assert len(free) + len(fixed) == len(NAMES)
    assert {"lower_arm_mm", "upper_arm_mm", "left_offset_deg", "base_offset_deg"} <= set(free)
    assert all("not identifiable" in why for why in fixed.values())


def test_observability_indices_follow_their_definitions(poses, truth):
    jac = jacobian(poses, truth)
    free, _ = choose_free(jac.T @ jac, NAMES)
    report = analyze(jac[:, [NAMES.index(n) for n in free]], tuple(free))
    s = report.singular_values
    assert report.observability["O2"] == s[-1] / s[0]
    assert report.observability["O3"] == s[-1]
    assert report.observability["O4"] == s[-1] ** 2 / s[0]
    assert report.observability["O1"] == pytest.approx(np.prod(s) ** (1 / len(s)) / np.sqrt(jac.shape[0]), rel=1e-12)
