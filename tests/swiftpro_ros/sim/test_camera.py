"""The simulated webcam's pictures: its size, its light, its noise, its blur, and the same picture
from the same seed."""
import numpy as np
import pytest

from swiftpro_ros.camera.marker import MarkerSpec
from swiftpro_ros.camera.pinhole import looking_at, transform
from swiftpro_ros.sim.camera import Imaging, SimulatedCamera
from swiftpro_ros.sim.camera_scene import WEBCAM, knock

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


def test_the_marker_rides_the_true_effector_its_tilt_and_the_servos_own_turn():
    from swiftpro_ros.kinematics import vector_loop
    from swiftpro_ros.sim.camera_scene import MARKER_ON_TOOL, WristServo, true_marker_poses
    from swiftpro_ros.sim.truth import perturbed_geometry

    truth = perturbed_geometry(4, scale=3.0)
    joints = np.array([[90.0, 60.0, 30.0], [60.0, 80.0, 20.0]])
    servo = WristServo(offset_deg=2.0, gain=1.05)
    at_90 = true_marker_poses(truth, joints, wrist_deg=np.array([90.0, 90.0]), servo=servo)
    at_150 = true_marker_poses(truth, joints, wrist_deg=np.array([150.0, 150.0]), servo=servo)
    solution = vector_loop.solve(truth, *joints.T)
    tool = solution.tool
    offset = np.linalg.norm(MARKER_ON_TOOL[:3, 3])
    for k in range(2):
        # the marker at its holder's distance from the true tool point, whatever the turn
        assert np.linalg.norm(at_90[k][:3, 3] - tool[k]) == pytest.approx(offset, abs=1e-9)
        # the servo turned 60 deg sent by 2 + 1.05 * 60 - 2 = 63 deg about the effector's up
        up = at_90[k][:3, :3] @ np.linalg.inv(MARKER_ON_TOOL[:3, :3])[:, 2]
        turn = at_150[k][:3, :3] @ at_90[k][:3, :3].T
        angle = np.degrees(np.arccos((np.trace(turn) - 1.0) / 2.0))
        assert angle == pytest.approx(63.0, abs=1e-6)
        # the effector's up leans with the true effector's tilt out of level
        assert np.degrees(np.arccos(up[2])) == pytest.approx(abs(solution.effector_tilt_deg[k]), abs=1e-6)


def test_view_targets_are_reachable_and_turn_the_marker_toward_the_camera():
    from swiftpro_ros.camera.planning import view_targets
    from swiftpro_ros.kinematics import firmware

    camera = np.array([650.0, 80.0, 280.0])
    points, wrist = view_targets(60, 3, camera)
    assert len(points) == 60 and np.all(firmware.reach(*points.T) == firmware.Reach.OK)
    facing = np.degrees(np.arctan2(points[:, 1], points[:, 0])) + wrist - 90.0
    to_camera = np.degrees(np.arctan2(camera[1] - points[:, 1], camera[0] - points[:, 0]))
    assert np.all(np.abs((facing - to_camera + 180.0) % 360.0 - 180.0) <= 35.0 + 1e-9)
    assert len(set(wrist)) >= 3  # several turns: they tell the holder from the reach


def test_a_knock_to_the_camera_is_a_rigid_move_of_the_size_asked():
    step = knock(0.5, 0.05, seed=3)
    rotation = step[:3, :3]
    assert np.allclose(rotation @ rotation.T, np.eye(3)) and np.linalg.det(rotation) > 0
    assert np.linalg.norm(step[:3, 3]) == pytest.approx(0.5)
    assert np.degrees(np.arccos((np.trace(rotation) - 1.0) / 2.0)) == pytest.approx(0.05, rel=1e-6)
    assert not np.allclose(knock(0.5, 0.05, seed=4), step)  # another seed, other directions
