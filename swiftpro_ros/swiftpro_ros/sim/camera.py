"""A webcam beside the simulated arm: real pictures of the marker the tool carries, as the camera at
its true pose (which nobody tells the fit) sees it through its lens: distortion, defocus, uneven
light and sensor noise, and motion blur on request. Rendered by following each pixel's ray to the
printed sheet (so the lens's distortion is exact), the sheet's picture sampled at about one texel
per pixel (so edges are anti-aliased as a sensor's pixels average them)."""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from swiftpro_ros.camera.marker import MASTER_PX, MarkerSpec
from swiftpro_ros.camera.pinhole import Intrinsics, apply, inverse, project

INK, PAPER = 28.0, 225.0  # grey levels of the printed black and white under even light


@dataclass(frozen=True)
class Sheet:
    """A printed sheet: its picture (grey, uint8 or float; its pixels whole cells of what is printed)
    and its width as printed; its height follows from the picture's proportions."""

    picture: np.ndarray
    width_mm: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "picture", np.asarray(self.picture, dtype=np.float32))

    @property
    def height_mm(self) -> float:
        return self.width_mm * self.picture.shape[0] / self.picture.shape[1]


@dataclass(frozen=True)
class Imaging:
    """How the camera spoils its pictures."""

    noise: float = 2.0  # grey levels, standard deviation per pixel
    defocus_px: float = 0.6  # Gaussian blur's sigma
    light: tuple[float, float] = (0.7, 1.05)  # the light's gain from the image's darkest side to its brightest
    seed: int = 0


@dataclass
class SimulatedCamera:
    intrinsics: Intrinsics
    camera_to_base: np.ndarray  # the truth: 4x4, the optical frame to the arm's base frame, mm
    spec: MarkerSpec = field(default_factory=MarkerSpec)
    imaging: Imaging = field(default_factory=Imaging)

    def __post_init__(self) -> None:
        w, h = self.intrinsics.width, self.intrinsics.height
        rng = np.random.default_rng(self.imaging.seed)
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        self._rays = self.intrinsics.undistorted_rays(np.column_stack([u.ravel(), v.ravel()])).reshape(h, w, 3)
        # The table: mid grey with blotches, and the light falling off across the picture.
        blotches = cv2.GaussianBlur(rng.normal(0.0, 40.0, (h, w)), (0, 0), 9.0)
        self._table = np.clip(120.0 + blotches, 40.0, 200.0)
        low, high = self.imaging.light
        angle = rng.uniform(0.0, 2 * np.pi)
        slope = (np.cos(angle) * (u / w - 0.5) + np.sin(angle) * (v / h - 0.5)) / np.sqrt(0.5)
        vignette = 1.0 - 0.15 * (((u - w / 2) / w) ** 2 + ((v - h / 2) / h) ** 2) * 4
        self._gain = (low + (high - low) * (slope + 1.0) / 2.0) * vignette
        self._rng = rng

    def _marker_sheet(self) -> Sheet:
        if not hasattr(self, "_marker"):
            self._marker = Sheet(self.spec.picture(MASTER_PX), self.spec.side_mm * (1 + 2 * self.spec.margin))
        return self._marker

    def corners_px(self, marker_to_base: np.ndarray) -> np.ndarray:
        """Where the marker's corners truly appear (the truth a detection is held to)."""
        return project(self.intrinsics, inverse(self.camera_to_base), apply(marker_to_base, self.spec.corners_mm()))

    def render(self, marker_to_base: np.ndarray | None, motion_px: float = 0.0,
               sheet: Sheet | None = None) -> np.ndarray:
        """A grey picture (uint8, rows by columns) with the marker at ``marker_to_base`` (its frame
        to the base frame, mm; None: not in the scene), smeared ``motion_px`` along the rows;
        ``sheet``: another printed sheet there instead of the marker (a calibration board)."""
        scene = self._table.copy()
        if marker_to_base is not None:
            self._draw_sheet(scene, inverse(self.camera_to_base) @ marker_to_base, sheet or self._marker_sheet())
        scene *= self._gain
        if self.imaging.defocus_px > 0:
            scene = cv2.GaussianBlur(scene, (0, 0), self.imaging.defocus_px)
        if motion_px >= 1.0:
            kernel = np.ones((1, int(round(motion_px)))) / round(motion_px)
            scene = cv2.filter2D(scene, -1, kernel)
        scene += self._rng.normal(0.0, self.imaging.noise, scene.shape)
        return np.clip(np.round(scene), 0, 255).astype(np.uint8)

    def _draw_sheet(self, scene: np.ndarray, sheet_in_camera: np.ndarray, sheet: Sheet) -> None:
        rotation, origin = sheet_in_camera[:3, :3], sheet_in_camera[:3, 3]
        normal = rotation[:, 2]
        if normal @ origin >= 0.0:
            return  # the sheet's back faces the camera: its face is not seen
        half_w, half_h = sheet.width_mm / 2, sheet.height_mm / 2
        outline = np.array([[-half_w, half_h, 0.0], [half_w, half_h, 0.0], [half_w, -half_h, 0.0],
                            [-half_w, -half_h, 0.0]])
        edge = project(self.intrinsics, np.eye(4), apply(sheet_in_camera, outline))
        if np.isnan(edge).any():
            return
        h, w = scene.shape
        u0, v0 = np.maximum(np.floor(edge.min(axis=0)).astype(int) - 2, 0)
        u1, v1 = np.minimum(np.ceil(edge.max(axis=0)).astype(int) + 3, (w, h))
        if u0 >= u1 or v0 >= v1:
            return
        rays = self._rays[v0:v1, u0:u1]
        with np.errstate(divide="ignore", invalid="ignore"):
            reach = (normal @ origin) / (rays @ normal)
        local = (rays * reach[..., None] - origin) @ rotation[:, :2]  # mm on the sheet: right, up
        # The sheet's picture at about one texel per pixel of its image: a sensor's pixels average.
        across = float(np.max(np.linalg.norm(edge - np.roll(edge, 1, axis=0), axis=1)))
        rows, columns = sheet.picture.shape
        scale = min(across / max(rows, columns), 1.0)
        size = (max(int(round(columns * scale)), 4), max(int(round(rows * scale)), 4))
        picture = cv2.resize(sheet.picture, size, interpolation=cv2.INTER_AREA)  # averaged, as pixels do
        map_x = ((local[..., 0] / sheet.width_mm + 0.5) * size[0] - 0.5).astype(np.float32)
        map_y = ((0.5 - local[..., 1] / sheet.height_mm) * size[1] - 0.5).astype(np.float32)
        sampled = cv2.remap(picture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        on_sheet = (np.abs(local[..., 0]) <= half_w) & (np.abs(local[..., 1]) <= half_h) & (reach > 0)
        shade = INK + (PAPER - INK) * sampled / 255.0
        window = scene[v0:v1, u0:u1]
        window[on_sheet] = shade[on_sheet]
