"""The camera's own numbers from rendered pictures of a ChArUco board, and the camera_info file."""
import numpy as np
import pytest

from swiftpro_ros.camera.intrinsics import (
    BoardSpec,
    IntrinsicsError,
    calibrate_intrinsics,
    read_camera_info,
    write_camera_info,
)
from swiftpro_ros.camera.pinhole import Intrinsics
from swiftpro_ros.sim.camera_scene import WEBCAM, board_pictures

BOARD = BoardSpec()


def test_the_lens_and_its_distortion_come_back_from_pictures_of_the_board():
    fit = calibrate_intrinsics(board_pictures(24, seed=1), BOARD)
    found, true = fit.intrinsics, WEBCAM
    assert fit.rms_px < 0.2 and fit.views_used >= 20
    assert found.fx == pytest.approx(true.fx, rel=0.005) and found.fy == pytest.approx(true.fy, rel=0.005)
    assert abs(found.cx - true.cx) < 3.0 and abs(found.cy - true.cy) < 3.0
    # each pixel's ray against the true lens's, once turned as a whole (a principal point a pixel off
    # is a camera turned a little: the hand-eye fit takes it up), in pixels; the picture's far
    # corners, where a held board is seldom seen, within a pixel
    u, v = np.meshgrid(np.linspace(20.0, 1260.0, 32), np.linspace(20.0, 700.0, 18))
    grid = np.column_stack([u.ravel(), v.ravel()])
    a, b = (r / np.linalg.norm(r, axis=1)[:, None] for r in (found.undistorted_rays(grid), true.undistorted_rays(grid)))
    left, _, right = np.linalg.svd(a.T @ b)
    turned = a @ (left @ right)
    off = np.linalg.norm(turned - b, axis=1) * true.fx
    central = (np.abs(grid[:, 0] - 640) < 0.4 * 1280) & (np.abs(grid[:, 1] - 360) < 0.4 * 720)
    assert np.max(off[central]) < 0.3 and np.max(off) < 1.0


def test_too_few_pictures_of_the_board_are_refused_in_one_line():
    with pytest.raises(IntrinsicsError, match="found in 3 of 3 pictures"):
        calibrate_intrinsics(board_pictures(3, seed=2), BOARD)


def test_a_camera_info_file_reads_back_what_was_written_and_a_bad_one_is_refused(tmp_path):
    path = write_camera_info(tmp_path / "webcam.yaml", WEBCAM)
    assert read_camera_info(path) == WEBCAM
    (tmp_path / "bad.yaml").write_text("image_width: 640\n")
    with pytest.raises(IntrinsicsError, match="bad.yaml: not a camera_info YAML"):
        read_camera_info(tmp_path / "bad.yaml")
    with pytest.raises(IntrinsicsError, match="cannot be read"):
        read_camera_info(tmp_path / "missing.yaml")


def test_pictures_of_other_sizes_are_refused():
    small = Intrinsics(640, 360, 500.0, 500.0, 320.0, 180.0)
    with pytest.raises(IntrinsicsError, match="differ in size"):
        calibrate_intrinsics([np.zeros((720, 1280), np.uint8), np.zeros((small.height, small.width), np.uint8)], BOARD)
