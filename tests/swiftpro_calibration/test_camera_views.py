"""A webcam's views of the marker on the tool as calibration data: read and written, their
residual's derivatives, the arm and the camera fitted together from rendered views (OpenCV's
detection on real pictures) against the simulator's truth, and the views that cannot calibrate."""
import numpy as np
import pytest

from helpers.calibration import CAMERA_SETUPS, camera_session
from swiftpro_calibration.camera_views import (
    CAMERA_NAMES,
    FRAME_NAMES,
    ViewModel,
    camera_pose_covariance,
    camera_to_base,
    turn_name,
    view_names,
)
from swiftpro_calibration.data import PoseData, read_csv, upper_of
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.problem import Estimate, Problem, kabsch, rotation_to_vector
from swiftpro_calibration.report import report_lines
from swiftpro_calibration.setups import Setups
from swiftpro_calibration.solver import FitOptions, fit
from swiftpro_ros.camera.pinhole import inverse
from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim import camera_scene as cs
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import NONE

# A detection's covariance at 0.5 m (mm^2): 0.04 mm across the image, 0.7 mm along the line of sight.
COVARIANCE = np.diag([0.04 ** 2, 0.04 ** 2, 0.7 ** 2])
SERVO = cs.WristServo(-1.5, 1.01)  # a horn 1.5 deg off, a travel 1 % long


def exact_views(truth: Geometry, count: int, seed: int, wrist: np.ndarray | None = None,
                servo: cs.WristServo = SERVO) -> PoseData:
    """Views whose marker centres are where the true marker is, in the true camera's frame."""
    joints, planned = cs.views_in_view(count, seed)
    wrist = planned if wrist is None else wrist
    centres = np.array([(inverse(cs.CAMERA_TO_BASE) @ m)[:3, 3]
                        for m in cs.true_marker_poses(truth, joints, NONE, wrist, servo)])
    n = len(joints)
    return PoseData(joints, None, ("",) * n, np.full((n, 2), np.nan), ("",) * n, centres,
                    np.repeat(upper_of(COVARIANCE[None]), n, axis=0), wrist)


def aligned_rms(estimate: Estimate, truth: Geometry, joints: np.ndarray) -> float:
    model = vector_loop.tool_point(estimate.geometry, *joints.T)
    true = vector_loop.tool_point(truth, *joints.T)
    rotation, translation = kabsch(model, true)
    return float(np.sqrt(np.mean(np.sum((model @ rotation.T + translation - true) ** 2, axis=1))))


def test_views_are_written_and_read_back_with_their_covariance_and_wrist_angle(tmp_path):
    data = exact_views(perturbed_geometry(2), 12, seed=3)
    path = tmp_path / "views.csv"
    path.write_text(data.to_csv())
    again = read_csv(path)
    assert again.is_view.all()
    np.testing.assert_allclose(again.view_mm, data.view_mm, atol=1e-5)
    np.testing.assert_allclose(again.view_covariance_mm2, data.view_covariance_mm2, rtol=1e-8)
    np.testing.assert_array_equal(again.wrist_deg, data.wrist_deg)


def test_the_views_picture_times_are_written_read_back_and_give_their_order_whatever_the_rows(tmp_path):
    data = exact_views(perturbed_geometry(2), 12, seed=3)
    stamped = PoseData(*(getattr(data, f) for f in ("angles_deg", "points_mm", "surface", "grid_mm", "template",
                                                    "view_mm", "view_covariance_mm2", "wrist_deg")),
                       view_stamp_s=1_800_000_000.0 + np.arange(12.0) * 1.5)
    shuffled = stamped.subset(np.random.default_rng(4).permutation(12))
    path = tmp_path / "views.csv"
    path.write_text(shuffled.to_csv())
    again = read_csv(path)
    np.testing.assert_allclose(again.view_stamp_s, shuffled.view_stamp_s, rtol=0, atol=1e-6)
    # The views in time order are the first data's, in any row order.
    np.testing.assert_allclose(again.view_mm[again.view_order], data.view_mm, atol=1e-5)
    assert data.view_order is None  # no times said: no order
    assert PoseData(data.angles_deg[:1]).view_order is None


VIEW_HEADER = ("base_deg,left_deg,right_deg,x_mm,y_mm,z_mm,surface,grid_x_mm,grid_y_mm,template,marker_x_mm,"
               "marker_y_mm,marker_z_mm,wrist_deg,marker_xx_mm2,marker_xy_mm2,marker_xz_mm2,marker_yy_mm2,"
               "marker_yz_mm2,marker_zz_mm2")


@pytest.mark.parametrize("row, message", [
    ("90,40,40,200,0,50,,,,,500,1,2,90,0.01,0,0,0.01,0,0.5", "a row is a measured point"),  # a view and a point
    ("90,40,40,,,,,,,,500,1,2,90,0.01,0,0,0.01,0,-0.5", "not positive definite"),
    ("90,40,40,,,,,,,,500,1,2,,0.01,0,0,0.01,0,0.5", "not a number"),  # a view without its wrist angle
])
def test_a_view_row_that_cannot_be_one_is_refused_with_its_row(tmp_path, row, message):
    path = tmp_path / "bad.csv"
    path.write_text(f"{VIEW_HEADER}\n{row}\n")
    with pytest.raises(CalibrationError, match=message) as caught:
        read_csv(path)
    assert "row 2" in str(caught.value)


def test_a_views_residual_by_the_tool_point_and_by_the_effectors_direction_are_its_derivatives():
    data = exact_views(perturbed_geometry(2), 10, seed=4)
    model = ViewModel(data, -10.0)
    tool = vector_loop.tool_point(Geometry.nominal(), *data.angles_deg.T)
    values = model.initial_values(tool)
    heading = np.arctan2(tool[:, 1], tool[:, 0])
    ahead = np.column_stack([np.cos(heading) * np.cos(0.01), np.sin(heading) * np.cos(0.01),
                             np.full(len(tool), np.sin(0.01))])  # the effector 0.6 deg out of level
    _, d_tool = model.residuals(tool, values, ahead)
    d_ahead = model.d_ahead(tool, values, ahead)
    for analytic, moved in ((d_tool, lambda step: (tool + step, ahead)), (d_ahead, lambda step: (tool, ahead + step))):
        for k in range(3):
            step = np.zeros(3)
            step[k] = 1e-6
            numeric = (model.residuals(*moved(step)[:1], values, moved(step)[1])[0]
                       - model.residuals(*moved(-step)[:1], values, moved(-step)[1])[0]) / 2e-6
            np.testing.assert_allclose(analytic[:, :, k], numeric, atol=1e-6 * np.abs(numeric).max() + 1e-9)


def test_every_column_of_a_views_jacobian_is_its_residuals_derivative():
    # The effector's tilt turns the holder: the arm's columns must carry that too (without it the fit
    # stopped at 30x the true minimum's cost).
    data = exact_views(perturbed_geometry(2), 30, seed=4)
    problem = Problem(data, setups=Setups(marker_height_mm=-10.0))
    estimate = problem.initial_estimate()
    _, jac = problem.residuals(estimate, derivatives=True)
    analytic = jac.per_pose()
    for k, name in enumerate(problem.names):
        h = 1e-5
        step = np.zeros(len(problem.names))
        step[k] = h
        up, _ = problem.residuals(problem.step(estimate, step))
        down, _ = problem.residuals(problem.step(estimate, -step))
        numeric = (up[:problem.n_poses] - down[:problem.n_poses]) / (2 * h)
        assert np.abs(numeric - analytic[:, :, k]).max() < 1e-4 * max(1.0, np.abs(numeric).max()), name


def test_the_wrist_angles_nearest_ninety_is_the_holders_reference_and_the_others_are_fitted():
    data = exact_views(perturbed_geometry(2), 30, seed=5, wrist=np.tile([60.0, 120.0, 90.0], 10))
    assert view_names(data)[-2:] == (turn_name(60.0), turn_name(120.0))


def test_exact_views_recover_the_arm_the_holder_and_the_servos_turns():
    truth = perturbed_geometry(6)
    data = exact_views(truth, 150, seed=6)
    result = fit(data, FitOptions(setups=Setups(marker_height_mm=-10.0)))
    assert result.converged
    joints, _ = cs.views_in_view(500, seed=60)
    before = aligned_rms(Estimate(Geometry.nominal()), truth, joints)
    after = aligned_rms(result.estimate, truth, joints)
    assert after < 0.01 < before
    values = result.estimate.setup
    holder = cs.MARKER_ON_TOOL[:3, 3]
    servo = SERVO
    turned = np.degrees(servo.turn_rad(np.array([90.0])))[0]
    expected = np.array([[np.cos(np.radians(turned)), -np.sin(np.radians(turned))],
                         [np.sin(np.radians(turned)), np.cos(np.radians(turned))]]) @ holder[:2]
    np.testing.assert_allclose([values["holder_forward_mm"], values["holder_aside_mm"]], expected, atol=0.01)
    for angle in (30.0, 60.0, 120.0, 150.0):  # each relative to 90's, as its servo truly turns
        true_turn = np.degrees(servo.turn_rad(np.array([angle]))[0]) - turned
        assert values[turn_name(angle)] == pytest.approx(true_turn, abs=0.005)
    assert set(FRAME_NAMES) <= set(result.fixed)  # the model's frame: no camera sees it


def test_views_at_one_wrist_angle_leave_the_tool_point_where_the_prior_says_not_where_it_is():
    # The camera sees the marker: at one wrist angle the holder's offset and the arm's reach are one
    # sum. Turning the wrist is what tells them apart.
    truth = perturbed_geometry(6)
    one = exact_views(truth, 150, seed=6, wrist=np.full(150, 90.0))
    several = exact_views(truth, 150, seed=6)
    joints, _ = cs.views_in_view(500, seed=60)
    errors = [aligned_rms(fit(d, FitOptions(setups=Setups(marker_height_mm=-10.0))).estimate, truth, joints)
              for d in (one, several)]
    assert errors[0] > 0.1 > 100 * errors[1]


@pytest.fixture(scope="module")
def rendered():
    truth = perturbed_geometry(9, scale=2.0)
    return truth, camera_session(truth, seed=9, views=120, contacts=20)


def test_rendered_views_calibrate_the_arm_and_place_the_camera(rendered):
    truth, data = rendered
    assert data.is_view.sum() >= 110 and data.is_contact.sum() == 20
    result = fit(data, FitOptions(setups=CAMERA_SETUPS))
    joints, _ = cs.views_in_view(500, seed=90, camera_to_base=cs.camera_pose(9))
    before = aligned_rms(Estimate(Geometry.nominal()), truth, joints)
    after = aligned_rms(result.estimate, truth, joints)
    assert after < before / 5 and after < 0.15
    # The camera, in the model's frame as the arm realizes it (the best rigid alignment at the views).
    views = data.is_view
    model = vector_loop.tool_point(result.estimate.geometry, *data.angles_deg[views].T)
    true = vector_loop.tool_point(truth, *data.angles_deg[views].T)
    rotation, translation = kabsch(true, model)
    truth_camera = cs.camera_pose(9)
    expected = np.eye(4)
    expected[:3, :3], expected[:3, 3] = rotation @ truth_camera[:3, :3], rotation @ truth_camera[:3, 3] + translation
    fitted = camera_to_base(result.estimate.setup)
    assert np.linalg.norm(fitted[:3, 3] - expected[:3, 3]) < 0.5
    assert np.degrees(np.linalg.norm(rotation_to_vector(fitted[:3, :3] @ expected[:3, :3].T))) < 0.1
    sigma = np.sqrt(np.diag(camera_pose_covariance(result.free, result.covariance, result.estimate.setup)))
    assert np.all(sigma[:3] < 0.5) and np.all(sigma[3:] < 0.1) and np.all(sigma > 0)
    lines = "\n".join(report_lines(result))
    assert "the camera (model frame): at x" in lines and "held fixed:" in lines


def test_views_without_the_markers_height_are_refused_with_what_to_measure():
    data = exact_views(perturbed_geometry(2), 20, seed=3)
    with pytest.raises(CalibrationError, match="marker_height_mm"):
        Problem(data, setups=Setups())


def test_too_few_views_are_refused():
    data = exact_views(perturbed_geometry(2), 5, seed=3)
    with pytest.raises(CalibrationError, match="at least 6 are needed"):
        Problem(data, setups=Setups(marker_height_mm=-10.0))


def test_no_marker_found_in_any_view_is_refused():
    from swiftpro_calibration.camera_views import views_data

    with pytest.raises(CalibrationError, match="found in none of the views"):
        views_data(np.zeros((3, 3)), np.full(3, 90.0), [None, None, None])


def test_the_camera_block_is_in_the_calibration_file(rendered, tmp_path):
    import yaml

    from swiftpro_calibration.report import write_calibration

    _, data = rendered
    result = fit(data, FitOptions(setups=CAMERA_SETUPS))
    path = write_calibration(tmp_path / "calibration.yaml", result)
    camera = yaml.safe_load(path.read_text())["camera"]
    np.testing.assert_allclose(camera["camera_to_base_mm"], camera_to_base(result.estimate.setup))
    assert len(camera["sigma_position_mm"]) == 3 and CAMERA_NAMES[0] in result.free
