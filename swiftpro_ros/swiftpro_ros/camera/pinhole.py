"""A pinhole camera with lens distortion (OpenCV's model: k1, k2, p1, p2, k3), placed in the arm's
base frame. Lengths in mm, as the rest of the core; angles in radians."""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """What ``sensor_msgs/CameraInfo`` holds for a plain camera: size, K's four numbers, distortion."""

    width: int
    height: int
    fx: float  # px
    fy: float  # px
    cx: float  # px
    cy: float  # px
    distortion: tuple[float, ...] = field(default=(0.0, 0.0, 0.0, 0.0, 0.0))  # k1 k2 p1 p2 k3

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist(self) -> np.ndarray:
        return np.asarray(self.distortion, dtype=float)

    def undistorted_rays(self, pixels: np.ndarray) -> np.ndarray:
        """(n, 3) rays in the camera frame (z = 1) through each pixel (n, 2)."""
        flat = np.ascontiguousarray(np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2))
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
        normal = cv2.undistortPointsIter(flat, self.matrix, self.dist, np.eye(3), np.eye(3), criteria).reshape(-1, 2)
        return np.column_stack([normal, np.ones(len(normal))])


def transform(rotation: np.ndarray, translation_mm: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation_mm
    return out


def rotation_from_vector(vector_rad: np.ndarray) -> np.ndarray:
    """The rotation by ``|v|`` radians about ``v`` (Rodrigues)."""
    rotation, _ = cv2.Rodrigues(np.asarray(vector_rad, dtype=float).reshape(3))
    return rotation


def angle_between_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle of the rotation from pose ``a``'s to pose ``b``'s (either 3x3 or 4x4), degrees."""
    cosine = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))


def about_z(angle_rad: float) -> np.ndarray:
    return rotation_from_vector(np.array([0.0, 0.0, angle_rad]))


def inverse(pose: np.ndarray) -> np.ndarray:
    rotation, translation = pose[:3, :3], pose[:3, 3]
    return transform(rotation.T, -rotation.T @ translation)


def apply(pose: np.ndarray, points_mm: np.ndarray) -> np.ndarray:
    points = np.atleast_2d(points_mm)
    return points @ pose[:3, :3].T + pose[:3, 3]


UP = np.array([0.0, 0.0, 1.0])


def looking_at(eye_mm: np.ndarray, target_mm: np.ndarray, up: np.ndarray = UP) -> np.ndarray:
    """The camera's pose in the base frame (camera to base): at ``eye_mm``, its optical axis (z) on
    ``target_mm``, image rows (y) pointing down, as ROS's optical frames do."""
    z = np.asarray(target_mm, dtype=float) - np.asarray(eye_mm, dtype=float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("the camera looks along 'up': no image rows to choose")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return transform(np.column_stack([x, y, z]), np.asarray(eye_mm, dtype=float))


def project(intrinsics: Intrinsics, base_to_camera: np.ndarray, points_mm: np.ndarray) -> np.ndarray:
    """Pixels (n, 2) where points in the base frame appear (distortion applied); points behind the
    camera come out NaN."""
    in_camera = apply(base_to_camera, points_mm)
    rvec, _ = cv2.Rodrigues(np.eye(3))
    pixels, _ = cv2.projectPoints(in_camera.reshape(-1, 1, 3), rvec, np.zeros(3), intrinsics.matrix, intrinsics.dist)
    pixels = pixels.reshape(-1, 2)
    pixels[in_camera[:, 2] <= 0.0] = np.nan
    return pixels


def pixel_on_plane(intrinsics: Intrinsics, camera_to_base: np.ndarray, pixels: np.ndarray,
                   point_mm: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Where each pixel's ray meets a plane of the base frame (a point on it, its normal): (n, 3) mm;
    NaN where the ray runs parallel to the plane or meets it behind the camera."""
    rays = intrinsics.undistorted_rays(pixels) @ camera_to_base[:3, :3].T
    origin = camera_to_base[:3, 3]
    normal = np.asarray(normal, dtype=float)
    along = rays @ normal
    with np.errstate(divide="ignore", invalid="ignore"):
        distance = ((np.asarray(point_mm, dtype=float) - origin) @ normal) / along
    distance[(np.abs(along) < 1e-12) | (distance <= 0.0)] = np.nan
    return origin + rays * distance[:, None]
