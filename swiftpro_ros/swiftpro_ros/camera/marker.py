"""The printed ArUco marker the tool carries: which one, its size, its picture and its corners."""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from swiftpro_ros.errors import SwiftproError

MASTER_PX = 480  # the marker's picture before it is scaled to what a camera sees of it


@dataclass(frozen=True)
class MarkerSpec:
    """``side_mm``: the black square's outer edge as printed (measure it: printers scale)."""

    side_mm: float = 35.0
    marker_id: int = 7
    dictionary: str = "DICT_4X4_50"
    margin: float = 0.25  # white paper round the square, in sides (detection needs some)

    def __post_init__(self) -> None:
        if not hasattr(cv2.aruco, self.dictionary):
            raise SwiftproError(f"no ArUco dictionary {self.dictionary!r} in OpenCV")
        if self.side_mm <= 0:
            raise SwiftproError(f"a marker's side must be positive, not {self.side_mm} mm")

    @property
    def aruco_dictionary(self) -> cv2.aruco.Dictionary:
        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))

    def corners_mm(self) -> np.ndarray:
        """(4, 3): the square's corners in the marker's frame, in the order OpenCV finds them
        (top left, top right, bottom right, bottom left of the picture); x to the picture's right,
        y to its top, z out of the printed face."""
        h = self.side_mm / 2.0
        return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])

    def picture(self, side_px: int = MASTER_PX) -> np.ndarray:
        """The printed sheet: the square ``side_px`` wide on its white margin (uint8, grey)."""
        square = cv2.aruco.generateImageMarker(self.aruco_dictionary, self.marker_id, side_px)
        pad = int(round(self.margin * side_px))
        return cv2.copyMakeBorder(square, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
