"""The simulated arm's webcam: a 1280x720 camera standing 0.47 m in front of the arm, looking down
at its working volume, and the marker on a holder on the suction cup. Its pose and the holder's
are the truth the fit is held to: nothing outside the simulator is told them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swiftpro_ros.camera.hand_eye import tool_frame
from swiftpro_ros.camera.intrinsics import BoardSpec
from swiftpro_ros.camera.pinhole import Intrinsics, about_z, looking_at, rotation_from_vector, transform
from swiftpro_ros.camera.planning import HEIGHTS_MM, view_targets
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim.camera import Imaging, Sheet, SimulatedCamera
from swiftpro_ros.sim.unmodelled import NONE, UnmodelledErrors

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


@dataclass(frozen=True)
class WristServo:
    """Where a hobby servo really turns the suction cup for an angle sent (90: straight ahead):
    its horn a little off, its travel a little short or long."""

    offset_deg: float = 0.0
    gain: float = 1.0

    @classmethod
    def drawn(cls, seed: int) -> WristServo:
        rng = np.random.default_rng(70_000 + seed)
        return cls(float(rng.normal(0.0, 1.0)), float(1.0 + rng.normal(0.0, 0.02)))

    def turn_rad(self, sent_deg: np.ndarray) -> np.ndarray:
        return np.radians(self.offset_deg + self.gain * (np.asarray(sent_deg, dtype=float) - 90.0))


def true_marker_poses(truth: Geometry, joints_deg: np.ndarray, errors: UnmodelledErrors = NONE,
                      wrist_deg: np.ndarray | None = None, servo: WristServo = WristServo(),
                      marker_on_tool: np.ndarray = MARKER_ON_TOOL) -> np.ndarray:
    """(N, 4, 4) where the marker truly is (its frame to the base frame, mm) with the joints at
    ``joints_deg`` and the wrist sent to ``wrist_deg`` (None: 90): on the effector, which tilts out
    of level as the real arm's does, turned by the wrist's servo about the tool point."""
    frames = errors.tool_frames(truth, joints_deg)
    turns = servo.turn_rad(np.full(len(frames), 90.0) if wrist_deg is None else wrist_deg)
    return frames @ np.stack([transform(about_z(t), np.zeros(3)) for t in turns]) @ marker_on_tool


LOOKED_AT_MM = np.array([230.0, 0.0, 40.0])  # the middle of the volume the views fill


def camera_pose(seed: int) -> np.ndarray:
    """Another webcam's stand: 0.42-0.58 m from the working volume, in front of the arm within 25 deg,
    looking down at it from 25-40 deg above; the truth only the simulated camera knows."""
    rng = np.random.default_rng(80_000 + seed)
    distance, azimuth, elevation = rng.uniform(420.0, 580.0), rng.uniform(-25.0, 25.0), rng.uniform(25.0, 40.0)
    a, e = np.radians(azimuth), np.radians(elevation)
    eye = LOOKED_AT_MM + distance * np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    return looking_at(eye, LOOKED_AT_MM + rng.normal(0.0, 15.0, 3))


def knock(mm: float, deg: float, seed: int) -> np.ndarray:
    """A knock to the camera's stand: a rigid move in the camera's own frame (4x4, to multiply its
    pose on the right), ``mm`` and ``deg`` in directions drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    step = np.eye(4)
    turn, shift = rng.normal(size=3), rng.normal(size=3)
    step[:3, :3] = rotation_from_vector(np.radians(deg) * turn / np.linalg.norm(turn))
    step[:3, 3] = mm * shift / np.linalg.norm(shift)
    return step


def views_in_view(count: int, seed: int, heading_deg: float = 60.0, camera_to_base: np.ndarray = CAMERA_TO_BASE,
                  heights_mm: tuple[float, float] = HEIGHTS_MM,
                  spread_deg: float = 35.0) -> tuple[np.ndarray, np.ndarray]:
    """(count, 3) joints the firmware drives to and (count,) wrist angles for views of the marker
    (``camera.planning.view_targets``, the camera where it truly stands)."""
    points, wrist = view_targets(count, seed, camera_to_base[:3, 3], heading_deg, heights_mm, spread_deg)
    return np.column_stack(firmware.ik(points[:, 0], points[:, 1], points[:, 2])), wrist


def joints_in_view(count: int, seed: int) -> np.ndarray:
    """(count, 3) joints the firmware drives to for tool points in front of the camera
    (``tool_points_in_view``), the points it refuses to reach left out."""
    points = np.array([p for p, _ in tool_points_in_view(3 * count, seed)])
    ok = firmware.reach(points[:, 0], points[:, 1], points[:, 2]) == firmware.Reach.OK
    return np.column_stack(firmware.ik(points[ok, 0], points[ok, 1], points[ok, 2]))[:count]


BOARD = BoardSpec()  # the board an owner prints (camera/intrinsics.py)


def board_pictures(count: int, seed: int, board: BoardSpec = BOARD, lens: Intrinsics = WEBCAM,
                   motion_px: float = 0.0) -> list[np.ndarray]:
    """What an owner's pictures of the printed ChArUco board are (for the camera's intrinsics): the
    board held 0.3-0.5 m from the camera, tilted every way, over the whole picture."""
    camera = SimulatedCamera(lens, np.eye(4), imaging=Imaging(seed=seed))  # poses in the camera's frame
    sheet = Sheet(board.picture(), board.width_mm)
    rng = np.random.default_rng(seed)
    pictures = []
    for _ in range(count):
        depth = rng.uniform(300.0, 500.0)
        spot = np.array([rng.uniform(-0.45, 0.45) * depth, rng.uniform(-0.25, 0.25) * depth, depth])
        facing = np.diag([1.0, -1.0, -1.0])  # the sheet's face to the camera, its top up the picture
        in_camera = transform(rotation_from_vector(rng.normal(0.0, 0.4, 3)) @ facing, spot)
        pictures.append(camera.render(in_camera, motion_px=motion_px, sheet=sheet))
    return pictures
