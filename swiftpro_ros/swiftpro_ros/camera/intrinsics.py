"""The camera's own numbers (focal lengths, centre, lens distortion) from pictures of a printed
ChArUco board held at several angles, and the standard ``camera_info`` YAML that ROS's camera
drivers read (camera_calibration_parsers' format), written and read."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from swiftpro_ros.camera.pinhole import Intrinsics
from swiftpro_ros.errors import SwiftproError
from swiftpro_ros.files import write_atomic

MIN_BOARD_VIEWS = 8
MIN_CORNERS = 8  # of a view's chessboard corners, for it to count
GOOD_RMS_PX = 0.5  # a fit's corners beyond this: blurred views, a board not flat, or a lens the model misses


class IntrinsicsError(SwiftproError, ValueError):
    """The pictures or the file cannot give the camera's numbers (the message says why)."""


@dataclass(frozen=True)
class BoardSpec:
    """The printed board: ``columns`` x ``rows`` squares of ``square_mm`` (measure the print), ArUco
    markers of ``marker_mm`` in the white ones, a white margin round it."""

    columns: int = 7
    rows: int = 5
    square_mm: float = 30.0
    marker_mm: float = 22.0
    dictionary: str = "DICT_4X4_50"
    margin_mm: float = 10.0

    def board(self) -> cv2.aruco.CharucoBoard:
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard((self.columns, self.rows), self.square_mm, self.marker_mm, dictionary)

    @property
    def width_mm(self) -> float:
        return self.columns * self.square_mm + 2 * self.margin_mm

    def picture(self, px_per_mm: float = 10.0) -> np.ndarray:
        """The sheet to print (or to draw): grey, ``px_per_mm`` pixels per millimetre."""
        size = (int(round(self.width_mm * px_per_mm)), int(round((self.rows * self.square_mm + 2 * self.margin_mm)
                                                                 * px_per_mm)))
        return self.board().generateImage(size, marginSize=int(round(self.margin_mm * px_per_mm)))


@dataclass(frozen=True)
class IntrinsicsFit:
    intrinsics: Intrinsics
    rms_px: float  # the board's corners against the fitted camera
    views_used: int


def calibrate_intrinsics(pictures: list[np.ndarray], spec: BoardSpec) -> IntrinsicsFit:
    """The camera's numbers from pictures of the board (grey or BGR, all one size); refused in
    words when too few show enough of it or the fit is poor."""
    if not pictures:
        raise IntrinsicsError("no pictures of the board")
    board = spec.board()
    detector = cv2.aruco.CharucoDetector(board)
    height, width = pictures[0].shape[:2]
    objects, images = [], []
    for picture in pictures:
        if picture.shape[:2] != (height, width):
            raise IntrinsicsError(f"the pictures differ in size ({picture.shape[1]}x{picture.shape[0]} against "
                                  f"{width}x{height}): one camera, one resolution")
        grey = picture if picture.ndim == 2 else cv2.cvtColor(picture, cv2.COLOR_BGR2GRAY)
        corners, ids, _, _ = detector.detectBoard(grey)
        if ids is None or len(ids) < MIN_CORNERS:
            continue
        points, pixels = board.matchImagePoints(corners, ids)  # type: ignore[call-overload]  # stubs: markers only
        objects.append(points.astype(np.float32))
        images.append(pixels.astype(np.float32))
    if len(objects) < MIN_BOARD_VIEWS:
        raise IntrinsicsError(f"the board was found in {len(objects)} of {len(pictures)} pictures (with at least "
                              f"{MIN_CORNERS} corners): {MIN_BOARD_VIEWS} are needed, the board tilted every way "
                              "and near the picture's corners")
    # k3 held at 0: a webcam's lens needs two radial terms, and a free third trades against them
    # where the board was seldom seen (the picture's corners), measured a pixel off there.
    rms, matrix, dist, _, _ = cv2.calibrateCamera(objects, images, (width, height), None, None,
                                                  flags=cv2.CALIB_FIX_K3)
    if rms > GOOD_RMS_PX:
        raise IntrinsicsError(f"the board's corners are {rms:.2f} px rms off the fitted camera (good: under "
                              f"{GOOD_RMS_PX}): blurred pictures, a board not flat, or squares not {spec.square_mm} mm")
    d = np.ravel(dist)
    intrinsics = Intrinsics(width, height, float(matrix[0, 0]), float(matrix[1, 1]), float(matrix[0, 2]),
                            float(matrix[1, 2]), tuple(float(x) for x in d[:5]))
    return IntrinsicsFit(intrinsics, float(rms), len(objects))


def camera_info_yaml(intrinsics: Intrinsics, camera_name: str) -> str:
    """camera_calibration_parsers' YAML: what ``camera_info_url`` of a ROS camera driver reads."""
    k = intrinsics.matrix
    projection = np.hstack([k, np.zeros((3, 1))])
    document = {
        "image_width": intrinsics.width, "image_height": intrinsics.height, "camera_name": camera_name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": [float(x) for x in k.ravel()]},
        "distortion_model": "plumb_bob",
        "distortion_coefficients": {"rows": 1, "cols": 5, "data": [float(x) for x in intrinsics.distortion]},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(x) for x in np.eye(3).ravel()]},
        "projection_matrix": {"rows": 3, "cols": 4, "data": [float(x) for x in projection.ravel()]},
    }
    return yaml.safe_dump(document, sort_keys=False)


def write_camera_info(path: str | Path, intrinsics: Intrinsics, camera_name: str = "webcam") -> Path:
    return write_atomic(path, camera_info_yaml(intrinsics, camera_name))


def intrinsics_of(width: int, height: int, k: list[float] | np.ndarray, d: list[float] | np.ndarray,
                  model: str, source: str) -> Intrinsics:
    """A camera_info's numbers (the YAML's or a ``sensor_msgs/CameraInfo``'s: K row by row, D) as
    ``Intrinsics``; ``IntrinsicsError`` for a model other than plumb_bob or a camera not calibrated
    (K all zero, as drivers send it then)."""
    if model not in ("plumb_bob", ""):
        raise IntrinsicsError(f"{source}: distortion model {model!r}: only plumb_bob (k1 k2 p1 p2 k3) is known")
    matrix = np.asarray(k, dtype=float).reshape(3, 3)
    if not matrix[0, 0] > 0 or not matrix[1, 1] > 0 or width <= 0 or height <= 0:
        raise IntrinsicsError(f"{source}: the camera is not calibrated (no focal length, or no image size): "
                              "calibrate it (swiftpro_calibrate intrinsics) or give its camera_info file")
    dist = [float(x) for x in d]
    return Intrinsics(int(width), int(height), float(matrix[0, 0]), float(matrix[1, 1]), float(matrix[0, 2]),
                      float(matrix[1, 2]), tuple((dist + [0.0] * 5)[:5]))


def read_camera_info(path: str | Path) -> Intrinsics:
    """``IntrinsicsError`` naming the file and what is wrong in it."""
    try:
        document = yaml.safe_load(Path(path).read_text())
        return intrinsics_of(int(document["image_width"]), int(document["image_height"]),
                             document["camera_matrix"]["data"], document["distortion_coefficients"]["data"],
                             document.get("distortion_model", "plumb_bob"), str(path))
    except IntrinsicsError:
        raise
    except OSError as error:
        raise IntrinsicsError(f"{path}: cannot be read ({error.strerror or error})") from None
    except (yaml.YAMLError, KeyError, TypeError, ValueError) as error:
        raise IntrinsicsError(f"{path}: not a camera_info YAML ({type(error).__name__}: {error})") from None
