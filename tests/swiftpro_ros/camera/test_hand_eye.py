"""The camera's pose in the arm's frame and the marker's on the tool, fitted from rendered views of
the marker at known tool points (OpenCV's detection on real pictures), against the truth only the
simulated camera knows; what a pixel of the table then is; and the views that cannot give them."""
import numpy as np
import pytest

from swiftpro_ros.camera.detection import detect
from swiftpro_ros.camera.hand_eye import HandEyeError, View, fit_hand_eye
from swiftpro_ros.camera.marker import MarkerSpec
from swiftpro_ros.camera.pinhole import about_z, angle_between_deg, inverse, pixel_on_plane, project, transform
from swiftpro_ros.sim.camera import Imaging, SimulatedCamera
from swiftpro_ros.sim.camera_scene import (
    CAMERA_TO_BASE,
    MARKER_HEIGHT_MM,
    MARKER_ON_TOOL,
    WEBCAM,
    marker_to_base,
    tool_points_in_view,
)

HEIGHT = MARKER_HEIGHT_MM  # measured, as an owner would: not something views can give


def views_from(camera: SimulatedCamera, points: list[tuple[np.ndarray, float]]) -> list[View]:
    views = []
    for tool, heading in points:
        views.append(View(tool, heading, detect(camera.render(marker_to_base(tool, heading)), WEBCAM, camera.spec)))
    return views


@pytest.fixture(scope="module")
def camera() -> SimulatedCamera:
    return SimulatedCamera(WEBCAM, CAMERA_TO_BASE, MarkerSpec(side_mm=35.0), Imaging(seed=4))


@pytest.fixture(scope="module")
def views(camera) -> list[View]:
    return views_from(camera, tool_points_in_view(24, seed=8))


def test_the_fit_finds_the_camera_within_half_a_millimetre_and_a_tenth_of_a_degree_and_says_how_sure(views):
    assert sum(v.detection is not None for v in views) >= 20
    fit = fit_hand_eye(views, WEBCAM, MarkerSpec(side_mm=35.0), HEIGHT)
    error = fit.camera_to_base[:3, 3] - CAMERA_TO_BASE[:3, 3]
    assert np.linalg.norm(error) < 0.5
    assert angle_between_deg(fit.camera_to_base, CAMERA_TO_BASE) < 0.1
    assert np.all(np.abs(error) < 3 * fit.camera_sigma_mm)  # the stated uncertainty covers the truth
    assert np.linalg.norm(fit.marker_on_tool[:3, 3] - MARKER_ON_TOOL[:3, 3]) < 0.5
    assert angle_between_deg(fit.marker_on_tool, MARKER_ON_TOOL) < 0.2
    assert fit.residual_px < 0.2


def test_a_pixel_of_the_table_lands_within_a_millimetre_of_where_it_is(views):
    fit = fit_hand_eye(views, WEBCAM, MarkerSpec(side_mm=35.0), HEIGHT)
    u, v = np.meshgrid(np.linspace(120.0, 380.0, 8), np.linspace(-160.0, 160.0, 8))
    table = np.column_stack([u.ravel(), v.ravel(), np.zeros(u.size)])
    pixels = project(WEBCAM, inverse(CAMERA_TO_BASE), table)  # where the true camera sees them
    seen = pixel_on_plane(WEBCAM, fit.camera_to_base, pixels, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    assert np.max(np.linalg.norm(seen - table, axis=1)) < 1.0


def test_the_views_order_does_not_change_the_answer(views):
    first = fit_hand_eye(views, WEBCAM, MarkerSpec(side_mm=35.0), HEIGHT)
    shuffled = [views[k] for k in np.random.default_rng(1).permutation(len(views))]
    second = fit_hand_eye(shuffled, WEBCAM, MarkerSpec(side_mm=35.0), HEIGHT)
    assert np.max(np.abs(first.camera_to_base - second.camera_to_base)) < 1e-6


def test_a_marker_never_seen_is_refused_in_one_line(camera):
    nothing = [View(tool, heading, None) for tool, heading in tool_points_in_view(10, seed=2)]
    with pytest.raises(HandEyeError, match="found in none of the 10 pictures"):
        fit_hand_eye(nothing, WEBCAM, camera.spec, HEIGHT)


def test_raising_marker_and_camera_together_changes_no_picture_so_the_height_is_given(views):
    # The height taken 2 mm wrong: the views still fit as well, the camera comes out 2 mm off in height.
    fit = fit_hand_eye(views, WEBCAM, MarkerSpec(side_mm=35.0), HEIGHT + 2.0)
    assert fit.residual_px < 0.2
    assert fit.camera_to_base[2, 3] - CAMERA_TO_BASE[2, 3] == pytest.approx(2.0, abs=0.3)


def test_too_few_views_are_refused_in_one_line(views):
    with pytest.raises(HandEyeError, match="found in 4 of 4 pictures: at least 6"):
        fit_hand_eye([v for v in views if v.detection is not None][:4], WEBCAM, MarkerSpec(side_mm=35.0), HEIGHT)


def test_a_camera_that_moved_between_views_is_refused(camera, views):
    nudged = transform(about_z(np.radians(0.5)) @ CAMERA_TO_BASE[:3, :3], CAMERA_TO_BASE[:3, 3] + [3.0, 0.0, 0.0])
    moved = SimulatedCamera(WEBCAM, nudged, camera.spec, Imaging(seed=6))
    later = views_from(moved, tool_points_in_view(12, seed=9))
    with pytest.raises(HandEyeError, match="Did the camera move"):
        fit_hand_eye(views[:12] + later, WEBCAM, camera.spec, HEIGHT)
