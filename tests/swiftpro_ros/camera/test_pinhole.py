"""The camera's model: a point on the table and its pixel lead to each other through the lens."""
import numpy as np
import pytest

from swiftpro_ros.camera.pinhole import Intrinsics, inverse, looking_at, pixel_on_plane, project
from swiftpro_ros.sim.camera_scene import WEBCAM


def test_looking_at_puts_the_target_on_the_optical_axis_with_rows_pointing_down():
    eye, target = np.array([250.0, -450.0, 250.0]), np.array([230.0, 0.0, 60.0])
    camera_to_base = looking_at(eye, target)
    in_camera = inverse(camera_to_base) @ np.append(target, 1.0)
    assert in_camera[:2] == pytest.approx([0.0, 0.0], abs=1e-9)
    assert in_camera[2] == pytest.approx(np.linalg.norm(target - eye))
    assert camera_to_base[:3, 1] @ [0.0, 0.0, 1.0] < 0  # the image's y runs down the world


def test_a_table_point_and_its_pixel_lead_to_each_other_through_the_distorting_lens():
    camera_to_base = looking_at(np.array([250.0, -450.0, 250.0]), np.array([230.0, 0.0, 60.0]))
    rng = np.random.default_rng(3)
    table = np.column_stack([rng.uniform(100, 330, 50), rng.uniform(-150, 200, 50), np.full(50, -2.0)])
    pixels = project(WEBCAM, inverse(camera_to_base), table)
    assert np.all((pixels >= 0) & (pixels < [WEBCAM.width, WEBCAM.height]))
    back = pixel_on_plane(WEBCAM, camera_to_base, pixels, np.array([0.0, 0.0, -2.0]), np.array([0.0, 0.0, 1.0]))
    assert np.max(np.linalg.norm(back - table, axis=1)) < 1e-6


def test_the_lens_bends_a_point_off_the_centre_away_from_where_a_plain_pinhole_puts_it():
    camera_to_base = looking_at(np.array([0.0, 0.0, 500.0]), np.array([0.0, 0.0, 0.0]), up=np.array([0.0, 1.0, 0.0]))
    corner = np.array([[200.0, 120.0, 0.0]])
    plain = Intrinsics(1280, 720, 1000.0, 1000.0, 645.0, 355.0)
    bent, straight = (project(i, inverse(camera_to_base), corner)[0] for i in (WEBCAM, plain))
    centre = np.array([645.0, 355.0])
    assert np.linalg.norm(bent - centre) < np.linalg.norm(straight - centre) - 5.0  # barrel: k1 < 0


def test_points_behind_the_camera_and_rays_that_never_meet_the_plane_come_out_nan():
    camera_to_base = looking_at(np.array([0.0, -400.0, 100.0]), np.array([0.0, 0.0, 100.0]))
    assert np.isnan(project(WEBCAM, inverse(camera_to_base), np.array([[0.0, -800.0, 100.0]]))).all()
    level = pixel_on_plane(WEBCAM, camera_to_base, np.array([[645.0, 100.0]]), np.array([0.0, 0.0, 0.0]),
                           np.array([0.0, 0.0, 1.0]))  # a ray above the horizon never meets the table
    assert np.isnan(level).all()
