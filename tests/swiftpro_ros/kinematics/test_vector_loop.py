import numpy as np
import pytest

from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.geometry import CRANK_ZERO_DEG, INDEX, NAMES, Geometry


@pytest.mark.parametrize("mode", list(Mode))
def test_nominal_model_equals_firmware_fk_to_1e9_mm_over_the_workspace(reachable_angles, mode):
    base, left, right = reachable_angles
    solution = vector_loop.solve(Geometry.nominal(mode), base, left, right)
    assert np.abs(solution.tool - np.array(firmware.fk(base, left, right, mode)).T).max() < 1e-9
    assert np.abs(solution.effector_tilt_deg).max() < 1e-9


def test_every_loop_closes_for_a_perturbed_geometry(perturbed_geometry, reachable_angles):
    base, left, right = (a[:2000] for a in reachable_angles)
    g = perturbed_geometry
    sol = vector_loop.solve(g, base, left, right)
    d = sol.dependent
    unit = lambda a: np.stack([np.cos(a), np.sin(a)], axis=1)  # noqa: E731
    deg = np.pi / 180
    shoulder = np.array([g["shoulder_forward_mm"], g["shoulder_height_mm"]])
    elbow = shoulder + g["lower_arm_mm"] * unit((left + g["left_offset_deg"]) * deg)
    crank = (shoulder + [g["right_axis_forward_mm"], g["right_axis_up_mm"]]
             + g["crank_mm"] * unit((CRANK_ZERO_DEG - right - g["right_offset_deg"]) * deg))
    lever_end = elbow - g["lever_mm"] * unit(d["upper_arm"] + g["lever_bend_deg"] * deg)
    assert np.abs(crank + g["connecting_rod_mm"] * unit(d["connecting_rod"]) - lever_end).max() < 1e-9
    rear_end = shoulder + [g["ground_link_forward_mm"], g["ground_link_up_mm"]] + g["rear_rod_mm"] * unit(d["rear_rod"])
    assert np.abs(rear_end - elbow - g["plate_rear_mm"] * unit(d["plate"])).max() < 1e-9
    wrist = elbow + g["upper_arm_mm"] * unit(d["upper_arm"])
    assert np.allclose(wrist, sol.wrist, atol=1e-12)
    front_end = elbow + g["plate_front_mm"] * unit(d["plate"] + g["plate_angle_deg"] * deg) \
        + g["front_rod_mm"] * unit(d["front_rod"])
    eff = g["effector_forward_mm"] * unit(d["effector_tilt"]) \
        + g["effector_up_mm"] * unit(d["effector_tilt"] + np.pi / 2)
    assert np.abs(front_end - wrist - eff).max() < 1e-9


def test_imperfect_levelling_parallelogram_tilts_the_effector_and_moves_the_tool():
    nominal = Geometry.nominal()
    bent = nominal.with_values(rear_rod_mm=nominal["rear_rod_mm"] + 0.5)
    angles = (90.0, np.array([20.0, 60.0, 100.0]), np.array([30.0, 40.0, 50.0]))
    tilted = vector_loop.solve(bent, *angles)
    assert np.all(np.abs(tilted.effector_tilt_deg) > 0.05)
    moved = np.linalg.norm(tilted.tool - vector_loop.solve(nominal, *angles).tool, axis=1)
    assert np.all(moved > 0.05)


def test_parameter_derivatives_match_central_finite_differences(perturbed_geometry):
    base, left, right = np.array([20.0, 90.0, 160.0]), np.array([15.0, 60.0, 110.0]), np.array([10.0, 45.0, 55.0])
    g = perturbed_geometry
    analytic = vector_loop.solve(g, base, left, right, derivatives=True)
    h = 1e-6
    for name, k in INDEX.items():
        up, down = g.values.copy(), g.values.copy()
        up[k] += h
        down[k] -= h
        numeric = (vector_loop.tool_point(Geometry(up), base, left, right)
                   - vector_loop.tool_point(Geometry(down), base, left, right)) / (2 * h)
        assert np.abs(numeric - analytic.d_tool_d_params[:, :, k]).max() < 1e-5, name


def test_joint_derivatives_match_central_finite_differences(perturbed_geometry):
    base, left, right = np.array([30.0, 120.0]), np.array([25.0, 80.0]), np.array([15.0, 35.0])
    analytic = vector_loop.solve(perturbed_geometry, base, left, right, derivatives=True).d_tool_d_joints
    h = 1e-6
    for k in range(3):
        step = np.zeros(3)
        step[k] = h
        plus = vector_loop.tool_point(perturbed_geometry, base + step[0], left + step[1], right + step[2])
        minus = vector_loop.tool_point(perturbed_geometry, base - step[0], left - step[1], right - step[2])
        numeric = (plus - minus) / (2 * h)
        assert np.abs(numeric - analytic[:, :, k]).max() < 1e-5


def test_drive_angles_for_reach_the_target_on_the_real_mechanism(perturbed_geometry, reachable_angles):
    base, left, right = (a[:500] for a in reachable_angles)
    targets = np.array(firmware.fk(base, left, right)).T
    angles = vector_loop.drive_angles_for(perturbed_geometry, targets)
    assert np.abs(vector_loop.tool_point(perturbed_geometry, *angles.T) - targets).max() < 1e-9
    # The firmware's IK would have missed: that is the error calibration removes.
    assert np.abs(vector_loop.tool_point(perturbed_geometry, base, left, right) - targets).max() > 0.5


def test_loop_that_cannot_close_names_the_loop_and_the_pose():
    short_rod = Geometry.nominal().with_values(connecting_rod_mm=60.0)
    with pytest.raises(LoopClosureError, match=r"loop 'crank-rod-lever' cannot close .* pose 0") as info:
        vector_loop.solve(short_rod, [90.0, 90.0], [30.0, 40.0], [20.0, 30.0])
    assert info.value.poses == [0, 1]


def test_singular_pose_is_reported_not_returned_as_nan():
    # A lever exactly as long as the crank end's distance to the elbow minus the rod, at the second
    # pose (L = 30, R = 20): there the crank-rod-lever dyad closes only fully stretched (collinear
    # links, 0.5 nm inside the closing tolerance); at the first pose it closes normally.
    g = Geometry.nominal()
    left, right = np.array([40.0, 30.0]), np.array([30.0, 20.0])
    shoulder = complex(g["shoulder_forward_mm"], g["shoulder_height_mm"])
    elbow = shoulder + g["lower_arm_mm"] * np.exp(1j * np.radians(left[1] + g["left_offset_deg"]))
    crank_end = shoulder + complex(g["right_axis_forward_mm"], g["right_axis_up_mm"]) \
        + g["crank_mm"] * np.exp(1j * np.radians(CRANK_ZERO_DEG - right[1] - g["right_offset_deg"]))
    stretched = g.with_values(lever_mm=abs(crank_end - elbow) - g["connecting_rod_mm"] - 5e-10)
    assert np.all(np.isfinite(vector_loop.solve(stretched, 90.0, left[0], right[0], derivatives=True).d_tool_by_axis))
    with pytest.raises(LoopClosureError,
                       match=r"loop 'crank-rod-lever' is singular for 1 pose\(s\) \(first: pose 1\)") as info:
        vector_loop.solve(stretched, [90.0, 90.0], left, right, derivatives=True)
    assert info.value.poses == [1]


def test_parameter_table_indexes_the_derivative_columns():
    sol = vector_loop.solve(Geometry.nominal(), 90.0, 50.0, 30.0, derivatives=True)
    assert sol.d_tool_d_params.shape == (1, 3, len(NAMES))
    # At B = 90 the tool's forward direction is +x: tool_forward_mm moves x by exactly 1 mm per mm.
    assert sol.d_tool_d_params[0, :, INDEX["tool_forward_mm"]] == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)


def test_dyad_joint_is_at_both_link_lengths_on_the_left_of_its_pivots():
    rng = np.random.default_rng(2)
    a = rng.normal(0, 50, 100) + 1j * rng.normal(0, 50, 100)
    b = a + 80.0 * np.exp(1j * rng.uniform(-np.pi, np.pi, 100))
    joint, dyad = vector_loop.close_dyad("test", a, b, 60.0, 45.0)
    assert np.abs(np.abs(joint - a) - 60.0).max() < 1e-12
    assert np.abs(np.abs(joint - b) - 45.0).max() < 1e-12
    assert np.all(np.imag(np.conj(b - a) * (joint - a)) > 0)  # left of A -> B
    assert np.allclose(dyad.sine, np.imag(np.conj(dyad.from_a) * dyad.from_b))


def test_fully_stretched_dyad_is_reported_singular():
    with pytest.raises(LoopClosureError, match=r"loop 'test' is singular .* collinear") as info:
        vector_loop.close_dyad("test", np.array([0.0 + 0j, 0.0 + 0j]), np.array([100.0 + 0j, 90.0 + 0j]), 60.0, 40.0)
    assert info.value.poses == [0]


def test_pivots_a_little_past_the_toggle_put_the_links_straight_when_a_slack_is_given():
    a, b = np.array([0.0 + 0j, 0.0 + 0j]), np.array([100.1 + 0j, 100.3 + 0j])  # 0.1 and 0.3 mm past 60 + 40
    with pytest.raises(LoopClosureError, match="cannot close for 2 pose"):
        vector_loop.close_dyad("test", a, b, 60.0, 40.0)
    with pytest.raises(LoopClosureError, match=r"cannot close for 1 pose\(s\) \(first: pose 1\)"):
        vector_loop.close_dyad("test", a, b, 60.0, 40.0, toggle_slack_mm=0.25)
    joint, _ = vector_loop.close_dyad("test", a[:1], b[:1], 60.0, 40.0, toggle_slack_mm=0.25)
    assert joint[0] == pytest.approx(60.0 + 0j)  # straight along A -> B, as far as link A reaches


def test_the_slack_is_for_reporting_poses_never_for_derivatives():
    with pytest.raises(ValueError, match="no derivatives"):
        vector_loop.solve(Geometry.nominal(), 90.0, 40.0, 40.0, derivatives=True, toggle_slack_mm=0.25)


def test_dyad_adjoint_is_the_transpose_of_its_implicit_derivative():
    # dX = M^-1 (d lengths) for fixed pivots: the adjoint must give x_bar . dX for any x_bar.
    a, b = np.array([0.0 + 0j]), np.array([70.0 + 10j])
    joint, dyad = vector_loop.close_dyad("test", a, b, 50.0, 40.0)
    h = 1e-6
    d_joint = [(vector_loop.close_dyad("test", a, b, 50.0 + h, 40.0)[0] - joint) / h,
               (vector_loop.close_dyad("test", a, b, 50.0, 40.0 + h)[0] - joint) / h]
    x_bar = np.array([0.3 - 0.8j])
    length_bars = dyad.adjoint(x_bar)
    for numeric, analytic in zip(d_joint, length_bars):
        assert np.real(np.conj(x_bar) * numeric) == pytest.approx(analytic, abs=1e-5)
