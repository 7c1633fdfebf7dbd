"""Where to hold the tool for a camera's views of its marker: over the working volume, each pose at
the wrist angles that turn the marker's face toward the camera (about where it stands: a tape
measure's figure is enough)."""
from __future__ import annotations

import numpy as np

from swiftpro_ros.kinematics import firmware

WRIST_ANGLES_DEG = (30.0, 60.0, 90.0, 120.0, 150.0)  # a few angles: each one's turn is fitted
HEIGHTS_MM = (-60.0, 160.0)  # the views' tool heights, firmware frame (the marker hangs below the tip)
REACH_MM = (170.0, 290.0)


def facing_wrists(tool_mm: np.ndarray, camera_mm: np.ndarray, spread_deg: float = 35.0) -> list[list[float]]:
    """For tool points (N, 3): the angles of ``WRIST_ANGLES_DEG`` that turn the marker's face (ahead
    of the tool at 90) within ``spread_deg`` of the camera at ``camera_mm`` (the nearest one at
    least). A pose seen at two turns tells the servo's turn from the arm's error there: both views
    share the arm's."""
    heading = np.degrees(np.arctan2(tool_mm[:, 1], tool_mm[:, 0]))
    to_camera = np.degrees(np.arctan2(camera_mm[1] - tool_mm[:, 1], camera_mm[0] - tool_mm[:, 0]))
    out = []
    for k in range(len(tool_mm)):
        off = np.array([(heading[k] + a - 90.0 - to_camera[k] + 180.0) % 360.0 - 180.0 for a in WRIST_ANGLES_DEG])
        near = np.flatnonzero(np.abs(off) <= spread_deg)
        out.append([WRIST_ANGLES_DEG[int(j)] for j in (near if len(near) else [np.argmin(np.abs(off))])])
    return out


def view_targets(count: int, seed: int, camera_mm: np.ndarray, heading_deg: float = 60.0,
                 heights_mm: tuple[float, float] = HEIGHTS_MM,
                 spread_deg: float = 35.0) -> tuple[np.ndarray, np.ndarray]:
    """(count, 3) tool points (mm, firmware frame) the firmware reaches and (count,) wrist angles:
    headings within ``heading_deg`` of straight ahead, each pose at every wrist angle that faces the
    camera, one after the other."""
    rng = np.random.default_rng(seed)
    heading = rng.uniform(-np.radians(heading_deg), np.radians(heading_deg), 3 * count)
    reach, z = rng.uniform(*REACH_MM, len(heading)), rng.uniform(*heights_mm, len(heading))
    points = np.column_stack([reach * np.cos(heading), reach * np.sin(heading), z])
    points = points[firmware.reach(points[:, 0], points[:, 1], points[:, 2]) == firmware.Reach.OK]
    wrists = facing_wrists(points, np.asarray(camera_mm, dtype=float), spread_deg)
    rows = [(k, a) for k in range(len(points)) for a in wrists[k]][:count]
    return points[[k for k, _ in rows]], np.array([a for _, a in rows])
