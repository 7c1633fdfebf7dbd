"""Finding the printed marker in an image: its corners to a fraction of a pixel, and its pose in
the camera's frame with a covariance that says how well one view fixes it (depth far less well
than the image plane: the covariance says so, from the corners' geometry)."""
from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from swiftpro_ros.camera.marker import MarkerSpec
from swiftpro_ros.camera.pinhole import Intrinsics, project, transform

# A floor on one corner's error for a view alone: 0.04-0.1 px rms measured on rendered views
# (test_detection); a real lens and print add to it. Many views tell it better (``pooled_noise_px``).
CORNER_NOISE_PX = 0.1
POOLED_FLOOR_PX = 0.01  # below this no sub-pixel corner is measured: a pooled estimate is held here
CORNERS_DOF = 2  # 8 corner coordinates, 6 pose unknowns
_STEP = 1e-6  # mm and rad, for the corners' derivatives by the pose


@dataclass(frozen=True)
class Detection:
    marker_id: int
    corners_px: np.ndarray  # (4, 2) px, in MarkerSpec.corners_mm's order, as the image shows them
    marker_in_camera: np.ndarray  # 4x4: the marker's frame to the camera's optical frame, mm
    # 6x6 over (x, y, z in mm; rotations about the camera's x, y, z at the marker, rad), the order
    # of geometry_msgs/PoseWithCovariance (which wants metres: the node converts)
    covariance: np.ndarray
    residual_px: float  # rms of the corners against the pose's projection
    noise_px: float = CORNER_NOISE_PX  # the corners' noise (rms per coordinate) the covariance assumes
    edge_width_px: float = 0.0  # how wide its black-white edges are smeared (``edge_width_px``): blur

    def with_noise(self, noise_px: float) -> Detection:
        """The same detection, its covariance for corners of another noise."""
        return replace(self, covariance=self.covariance * (noise_px / self.noise_px) ** 2, noise_px=noise_px)

    @property
    def sigma_mm(self) -> np.ndarray:
        """Standard deviations of the marker's position along the camera's x, y, z (z: depth)."""
        return np.sqrt(np.diag(self.covariance)[:3])


def detector(spec: MarkerSpec) -> cv2.aruco.ArucoDetector:
    """OpenCV's detector, for finding the marker; its corners are then refined here (its own
    refinements were biased: ``refined_corners``)."""
    return cv2.aruco.ArucoDetector(spec.aruco_dictionary, cv2.aruco.DetectorParameters())


def detect(image: np.ndarray, intrinsics: Intrinsics, spec: MarkerSpec,
           found_by: cv2.aruco.ArucoDetector | None = None) -> Detection | None:
    """The marker ``spec`` in ``image`` (grey or BGR), or None where it is not seen (or seen twice)."""
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    corners, ids, _ = (found_by or detector(spec)).detectMarkers(grey)
    if ids is None:
        return None
    mine = [c for c, i in zip(corners, ids.ravel()) if i == spec.marker_id]
    if len(mine) != 1:
        return None
    pixels = refined_corners(grey, mine[0].reshape(4, 2).astype(np.float64), intrinsics)
    if pixels is None:
        return None
    found = pose_from_corners(pixels, intrinsics, spec)
    return None if found is None else replace(found, edge_width_px=edge_width_px(grey, pixels))


# Edges wider than this are a blurred frame (the arm still moving, the lens out of focus): on
# rendered views a sharp webcam's were 2.2-2.6 px, 1.5 px of defocus made them 4.3, 3 px of motion
# 3.4, 6 px 5.8 (tests/swiftpro_ros/camera/test_detection.py).
BLURRED_EDGE_PX = 4.0


def blurred(detection: Detection) -> str:
    """Why a detection's frame is too blurred to measure (empty: it is sharp enough)."""
    if detection.edge_width_px <= BLURRED_EDGE_PX:
        return ""
    return (f"the marker's edges are {detection.edge_width_px:.1f} px wide (a sharp frame's are under "
            f"{BLURRED_EDGE_PX:g}): the arm had not settled, or the lens is out of focus")


def edge_width_px(grey: np.ndarray, corners: np.ndarray) -> float:
    """Over the marker's quadrilateral: its black-to-white contrast over its steepest gradients, the
    width (px) a step from black to white is spread over, in the worse of the picture's two
    directions (motion smears one)."""
    low = np.floor(corners.min(axis=0)).astype(int)
    high = np.ceil(corners.max(axis=0)).astype(int) + 1
    window = grey[max(low[1], 0):high[1], max(low[0], 0):high[0]].astype(np.float64)
    if window.shape[0] < 5 or window.shape[1] < 5:
        return float("inf")
    contrast = float(np.percentile(window, 95) - np.percentile(window, 5))
    steepest = min(float(np.percentile(np.abs(g), 99)) for g in np.gradient(window))
    return contrast / steepest if steepest > 0 else float("inf")


def refined_corners(grey: np.ndarray, corners: np.ndarray, intrinsics: Intrinsics) -> np.ndarray | None:
    """The square's corners where its four edges meet. Each edge is found where the grey level
    crosses halfway from the ink to the paper beside it, at points along its middle; the points are
    undistorted (so an edge is straight), a line fitted to each, and neighbouring lines cut. OpenCV's
    refinements measured 0.2 px inwards (sub-pixel, on a square's outer corners) or 0.45 px rms
    (AprilTag's) on rendered views; this, under 0.05 px bias (test_detection). None where an edge
    is not found (the marker at the picture's border, or too small)."""
    lines = []
    centre = corners.mean(axis=0)
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):
        along = b - a
        length = float(np.linalg.norm(along))
        if length < 12.0:
            return None
        normal = np.array([along[1], -along[0]]) / length
        if normal @ (a - centre) < 0:
            normal = -normal  # outwards: from the ink to the paper
        reach = min(4.0, length / 8.0)
        points = []
        for t in np.linspace(0.2, 0.8, 13):
            found = _edge_crossing(grey, a + t * along, normal, reach)
            if found is not None:
                points.append(found)
        if len(points) < 6:
            return None
        lines.append(_line(intrinsics.undistorted_rays(np.array(points))[:, :2]))
    meets = [_meet(lines[k - 1], lines[k]) for k in range(4)]  # corner k: edges k-1 and k
    if any(m is None for m in meets):
        return None
    normal_points = np.array([[m[0], m[1], 1.0] for m in meets if m is not None])
    pixels, _ = cv2.projectPoints(normal_points.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), intrinsics.matrix,
                                  intrinsics.dist)
    return pixels.reshape(4, 2)


def _edge_crossing(grey: np.ndarray, at: np.ndarray, normal: np.ndarray, reach: float) -> np.ndarray | None:
    steps = np.linspace(-reach, reach, int(reach * 8) + 1)
    samples = at + steps[:, None] * normal
    h, w = grey.shape
    if (samples < 1).any() or (samples[:, 0] > w - 2).any() or (samples[:, 1] > h - 2).any():
        return None
    profile = cv2.remap(grey.astype(np.float32), samples[:, 0].astype(np.float32).reshape(1, -1),
                        samples[:, 1].astype(np.float32).reshape(1, -1), cv2.INTER_LINEAR).ravel()
    quarter = max(len(steps) // 5, 2)
    ink, paper = float(np.mean(profile[:quarter])), float(np.mean(profile[-quarter:]))
    if paper - ink < 20.0:
        return None
    above = np.nonzero(profile >= (ink + paper) / 2.0)[0]
    if len(above) == 0 or above[0] == 0:
        return None
    k = above[0]
    fraction = ((ink + paper) / 2.0 - profile[k - 1]) / (profile[k] - profile[k - 1])
    return at + (steps[k - 1] + fraction * (steps[k] - steps[k - 1])) * normal


def _line(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total least squares: (a point on it, its direction)."""
    middle = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - middle)
    return middle, vt[0]


def _meet(first: tuple[np.ndarray, np.ndarray], second: tuple[np.ndarray, np.ndarray]) -> np.ndarray | None:
    (p, d), (q, e) = first, second
    matrix = np.column_stack([d, -e])
    if abs(np.linalg.det(matrix)) < 1e-9:
        return None
    s, _ = np.linalg.solve(matrix, q - p)
    return p + s * d


def pose_from_corners(pixels: np.ndarray, intrinsics: Intrinsics, spec: MarkerSpec) -> Detection | None:
    objects = spec.corners_mm()
    ok, rvec, tvec = cv2.solvePnP(objects, pixels, intrinsics.matrix, intrinsics.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok:
        return None
    rvec, tvec = cv2.solvePnPRefineLM(objects, pixels, intrinsics.matrix, intrinsics.dist, rvec, tvec)
    rotation, _ = cv2.Rodrigues(rvec)
    pose = transform(rotation, tvec.ravel())
    residual = pixels - _corners_at(pose, intrinsics, objects)
    jacobian = _corner_jacobian(pose, intrinsics, objects)
    # One view has 8 numbers for 6 unknowns: the residual alone says little of the noise; the
    # corners' own noise is the floor.
    sigma2 = max(CORNER_NOISE_PX ** 2, float(np.sum(residual ** 2)) / CORNERS_DOF)
    covariance = sigma2 * np.linalg.inv(jacobian.T @ jacobian)
    return Detection(spec.marker_id, pixels, pose, covariance, float(np.sqrt(np.mean(residual ** 2))),
                     float(np.sqrt(sigma2)))


def pooled_noise_px(detections: list[Detection]) -> float:
    """The corners' noise (rms per coordinate, px) that the views' residuals show together: each
    view's 8 coordinates fit by 6 unknowns leave 2 degrees of freedom, too few alone, hundreds
    together (held at ``POOLED_FLOOR_PX`` at least)."""
    squares = sum(8.0 * d.residual_px ** 2 for d in detections)
    return max(POOLED_FLOOR_PX, float(np.sqrt(squares / (CORNERS_DOF * max(len(detections), 1)))))


def _corners_at(pose: np.ndarray, intrinsics: Intrinsics, objects: np.ndarray) -> np.ndarray:
    return project(intrinsics, pose, objects)


def _perturbed(pose: np.ndarray, delta: np.ndarray) -> np.ndarray:
    rotation, _ = cv2.Rodrigues(delta[3:])
    return transform(rotation @ pose[:3, :3], pose[:3, 3] + delta[:3])


def _corner_jacobian(pose: np.ndarray, intrinsics: Intrinsics, objects: np.ndarray) -> np.ndarray:
    """(8, 6): the corners' pixels by the pose's six numbers (covariance order), central differences."""
    columns = []
    for k in range(6):
        delta = np.zeros(6)
        delta[k] = _STEP
        ahead = _corners_at(_perturbed(pose, delta), intrinsics, objects)
        behind = _corners_at(_perturbed(pose, -delta), intrinsics, objects)
        columns.append(((ahead - behind) / (2 * _STEP)).ravel())
    return np.column_stack(columns)
