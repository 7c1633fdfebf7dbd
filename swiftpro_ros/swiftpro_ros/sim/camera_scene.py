"""The simulated arm's webcam: a 1280x720 camera standing 0.47 m in front of the arm, looking down
at its working volume, and the marker on a holder on the suction cup. Its pose and the holder's
are the truth the fit is held to: nothing outside the simulator is told them."""
from __future__ import annotations

import numpy as np

from swiftpro_ros.camera.hand_eye import tool_frame
from swiftpro_ros.camera.pinhole import Intrinsics, looking_at, rotation_from_vector, transform

# A common 720p webcam's lens: ~65 deg across, barrel distortion.
WEBCAM = Intrinsics(1280, 720, 1000.0, 1000.0, 645.0, 355.0, (-0.12, 0.08, 0.0005, -0.0003, 0.0))
CAMERA_TO_BASE = looking_at(np.array([650.0, 80.0, 280.0]), np.array([230.0, 0.0, 80.0]))
# The holder: the marker's centre 20 mm ahead of the tool point, 5 mm aside, 10 mm below; its face
# ahead and 30 deg up, to the camera in front; glued a little off square (3 deg).
_FACE_UP = np.radians(30.0)
MARKER_ON_TOOL = transform(np.column_stack([[0.0, 1.0, 0.0], [-np.sin(_FACE_UP), 0.0, np.cos(_FACE_UP)],
                                            [np.cos(_FACE_UP), 0.0, np.sin(_FACE_UP)]])
                           @ rotation_from_vector(np.array([0.0, 0.0, 0.05])), np.array([20.0, 5.0, -10.0]))
MARKER_HEIGHT_MM = -10.0  # what a ruler says of the holder: the one number the views cannot give


def marker_to_base(tool_mm: np.ndarray, heading_rad: float, marker_on_tool: np.ndarray = MARKER_ON_TOOL) -> np.ndarray:
    return tool_frame(tool_mm, heading_rad) @ marker_on_tool


def tool_points_in_view(count: int, seed: int) -> list[tuple[np.ndarray, float]]:
    """Tool points (mm) over the working volume in front of the camera, and their headings (rad):
    within 26 deg of straight ahead, so that the holder's marker faces the camera."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        heading, reach = rng.uniform(-0.45, 0.45), rng.uniform(170.0, 290.0)
        out.append((np.array([reach * np.cos(heading), reach * np.sin(heading), rng.uniform(30.0, 160.0)]), heading))
    return out
