"""Finding the tool's printed marker in the simulated camera's real pictures (OpenCV's detector on
rendered images, not synthetic corners): its corners, its pose, and how sure one view is of it."""
import numpy as np
import pytest

from swiftpro_ros.camera.detection import detect
from swiftpro_ros.camera.marker import MarkerSpec
from swiftpro_ros.camera.pinhole import inverse, looking_at, rotation_from_vector, transform
from swiftpro_ros.errors import SwiftproError
from swiftpro_ros.sim.camera import Imaging, SimulatedCamera
from swiftpro_ros.sim.camera_scene import WEBCAM

CAMERA_TO_BASE = looking_at(np.array([250.0, -450.0, 250.0]), np.array([230.0, 0.0, 60.0]))


def facing_the_camera(point: np.ndarray, tilt: np.ndarray | None = None) -> np.ndarray:
    """The marker's frame to the base frame: at ``point``, its face turned to the camera, then tilted."""
    z = CAMERA_TO_BASE[:3, 3] - point
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    rotation = np.column_stack([x, np.cross(z, x), z])
    return transform(rotation_from_vector(np.zeros(3) if tilt is None else tilt) @ rotation, point)


def views(count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [facing_the_camera(np.array([rng.uniform(160, 300), rng.uniform(-80, 150), rng.uniform(30, 150)]),
                              rng.normal(0.0, 0.35, 3)) for _ in range(count)]


@pytest.fixture(scope="module")
def camera() -> SimulatedCamera:
    return SimulatedCamera(WEBCAM, CAMERA_TO_BASE, MarkerSpec(side_mm=35.0), Imaging(seed=5))


def test_a_rendered_marker_is_found_with_its_corners_within_a_tenth_of_a_pixel_and_no_bias(camera):
    errors, outwards = [], []
    for pose in views(25, seed=1):
        found = detect(camera.render(pose), WEBCAM, camera.spec)
        assert found is not None and found.marker_id == camera.spec.marker_id
        truth = camera.corners_px(pose)
        errors.append(found.corners_px - truth)
        radial = (truth - truth.mean(axis=0)) / np.linalg.norm(truth - truth.mean(axis=0), axis=1)[:, None]
        outwards.append(np.sum((found.corners_px - truth) * radial, axis=1))
    assert np.sqrt(np.mean(np.square(errors))) < 0.1
    assert abs(np.mean(outwards)) < 0.05  # OpenCV's own sub-pixel refinement: 0.2 px inwards


def test_the_stated_uncertainty_covers_the_truth_and_says_depth_is_the_least_certain(camera):
    scores = []
    for pose in views(25, seed=2):
        found = detect(camera.render(pose), WEBCAM, camera.spec)
        assert found is not None
        truth = (inverse(CAMERA_TO_BASE) @ pose)[:3, 3]
        scores.append((found.marker_in_camera[:3, 3] - truth) / found.sigma_mm)
        assert found.sigma_mm[2] > 3 * max(found.sigma_mm[:2])  # one view: depth from the marker's size
    assert np.all(np.sqrt(np.mean(np.square(scores), axis=0)) < 1.5)


def test_a_marker_out_of_the_scene_out_of_the_picture_or_facing_away_is_not_found(camera):
    assert detect(camera.render(None), WEBCAM, camera.spec) is None
    assert detect(camera.render(facing_the_camera(np.array([900.0, 300.0, 60.0]))), WEBCAM, camera.spec) is None
    back = facing_the_camera(np.array([230.0, 0.0, 80.0])) @ transform(np.diag([-1.0, 1.0, -1.0]), np.zeros(3))
    assert detect(camera.render(back), WEBCAM, camera.spec) is None


def test_another_marker_is_not_taken_for_the_tools(camera):
    other = SimulatedCamera(WEBCAM, CAMERA_TO_BASE, MarkerSpec(marker_id=3), Imaging(seed=5))
    picture = other.render(facing_the_camera(np.array([230.0, 0.0, 80.0])))
    assert detect(picture, WEBCAM, MarkerSpec(marker_id=3)) is not None
    assert detect(picture, WEBCAM, camera.spec) is None


def test_a_marker_spec_that_opencv_cannot_draw_is_refused_in_words():
    with pytest.raises(SwiftproError, match="no ArUco dictionary"):
        MarkerSpec(dictionary="DICT_9X9_7")
    with pytest.raises(SwiftproError, match="positive"):
        MarkerSpec(side_mm=0.0)


@pytest.mark.parametrize("motion_px, defocus_px, is_blurred", [(0.0, 0.6, False), (3.0, 0.6, False),
                                                               (6.0, 0.6, True), (0.0, 2.0, True)])
def test_a_blurred_frame_is_told_from_a_sharp_one_by_its_edges(motion_px, defocus_px, is_blurred):
    from swiftpro_ros.camera.detection import BLURRED_EDGE_PX, blurred

    camera = SimulatedCamera(WEBCAM, CAMERA_TO_BASE, MarkerSpec(side_mm=35.0), Imaging(defocus_px=defocus_px, seed=6))
    for pose in views(5, seed=4):
        found = detect(camera.render(pose, motion_px=motion_px), WEBCAM, camera.spec)
        assert found is not None
        assert bool(blurred(found)) == is_blurred, found.edge_width_px
        assert (found.edge_width_px > BLURRED_EDGE_PX) == is_blurred
    if is_blurred:
        assert "not settled, or the lens is out of focus" in blurred(found)


def test_views_with_a_blurred_frame_are_refused_naming_it():
    from swiftpro_calibration.camera_views import views_data
    from swiftpro_calibration.errors import CalibrationError

    sharp = SimulatedCamera(WEBCAM, CAMERA_TO_BASE, MarkerSpec(side_mm=35.0), Imaging(seed=6))
    found = [detect(sharp.render(pose, motion_px=8.0 if k == 2 else 0.0), WEBCAM, sharp.spec)
             for k, pose in enumerate(views(4, seed=4))]
    with pytest.raises(CalibrationError, match="view 3 is blurred"):
        views_data(np.zeros((4, 3)), np.full(4, 90.0), found)
