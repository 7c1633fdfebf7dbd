"""The simulated webcam's pictures: its size, its light, its noise, its blur, and the same picture
from the same seed."""
import numpy as np

from swiftpro_ros.camera.marker import MarkerSpec
from swiftpro_ros.camera.pinhole import looking_at, transform
from swiftpro_ros.sim.camera import Imaging, SimulatedCamera
from swiftpro_ros.sim.camera_scene import WEBCAM

EYE = np.array([230.0, -450.0, 200.0])
CAMERA_TO_BASE = looking_at(EYE, np.array([230.0, 0.0, 80.0]))


def marker_at(point: np.ndarray) -> np.ndarray:
    z = (EYE - point) / np.linalg.norm(EYE - point)
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    return transform(np.column_stack([x, np.cross(z, x), z]), point)


def test_a_picture_has_the_cameras_size_its_noise_and_light_falling_off_across_it():
    camera = SimulatedCamera(WEBCAM, CAMERA_TO_BASE, imaging=Imaging(noise=2.0, light=(0.6, 1.0), seed=1))
    first, second = camera.render(None).astype(float), camera.render(None).astype(float)
    assert first.shape == (720, 1280)
    assert 1.5 < np.std(first - second) / np.sqrt(2) < 2.5  # the sensor's noise, fresh in each picture
    means = [first[:, :320].mean(), first[:, -320:].mean(), first[:180].mean(), first[-180:].mean()]
    assert max(means) / min(means) > 1.1  # uneven light


def test_the_marker_is_drawn_where_its_corners_project_ink_inside_paper_round_it():
    camera = SimulatedCamera(WEBCAM, CAMERA_TO_BASE, MarkerSpec(side_mm=40.0), Imaging(noise=0.0, seed=2))
    pose = marker_at(np.array([230.0, 0.0, 80.0]))
    picture = camera.render(pose).astype(float)
    corners = camera.corners_px(pose)
    centre = corners.mean(axis=0)
    inner = np.round(centre + 0.9 * (corners - centre)).astype(int)  # just inside the black border
    outer = np.round(centre + 1.15 * (corners - centre)).astype(int)  # on the white margin
    assert all(picture[v, u] < 60 for u, v in inner)
    assert all(picture[v, u] > 140 for u, v in outer)


def test_motion_smears_the_marker_along_the_rows():
    camera = SimulatedCamera(WEBCAM, CAMERA_TO_BASE, imaging=Imaging(noise=0.0, seed=3))
    pose = marker_at(np.array([230.0, 0.0, 80.0]))
    sharp, smeared = camera.render(pose).astype(float), camera.render(pose, motion_px=9).astype(float)
    assert np.abs(np.diff(smeared, axis=1)).max() < 0.5 * np.abs(np.diff(sharp, axis=1)).max()


def test_the_same_seed_gives_the_same_pictures():
    pose = marker_at(np.array([200.0, 30.0, 60.0]))
    a, b = (SimulatedCamera(WEBCAM, CAMERA_TO_BASE, imaging=Imaging(seed=9)).render(pose) for _ in range(2))
    assert np.array_equal(a, b)
