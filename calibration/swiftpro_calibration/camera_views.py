"""A camera's views of the marker on the tool as calibration data: the camera's pose and the marker's
holder are the setup's unknowns, fitted with the arm, as a tracker-free setup's surfaces are.

A view is the marker's centre in the camera's optical frame and its covariance (``camera.detection``:
across the image a few hundredths of a millimetre, along the line of sight ten times more). The
holder is fixed to the suction cup, so it moves with the effector, tilt and all: the model's marker
point is the tool point plus the holder's offset in the effector's frame (ahead along the effector,
to its left, up), seen from the camera:

    view = R^T (tool + f ahead + a left + height up - t),  (f, a) = turn(wrist) (forward, aside)

The wrist servo turns the suction cup, and the holder with it, about the tool point: views at a few
wrist angles circle the marker about the tool point, and so tell the holder's offset from the
arm's own reach (at one wrist angle the camera sees only their sum). A hobby servo goes only
roughly where it is sent, so each wrist angle other than the one nearest 90 has its turn fitted,
``wrist_<angle>_turn_deg`` (from the holder's frame at the reference angle), not assumed.

``ahead`` is the model's own effector direction at the pose (the tool point's derivative by
``tool_forward_mm``: ``problem.Problem`` gives it); without it, the tool's heading, level.

Unknowns: ``camera_x_mm``, ``_y_mm``, ``_z_mm`` (the optical centre in the model's frame) and
``camera_rx_deg``, ``_ry_deg``, ``_rz_deg`` (the optical frame's rotation to the model's, as a
rotation vector: smooth through any pose a camera stands in), ``holder_forward_mm`` and
``holder_aside_mm`` (at the reference wrist angle), and the other wrist angles' turns. The holder's
height is measured and given (``camera: {marker_height_mm: h}`` in the surfaces file): raising the
marker and the camera together changes no picture.

Each view's residual is whitened by its covariance and scaled by the views' median across-sight
standard deviation: it reads in millimetres across the line of sight, depth weighed by its noise.
The covariance is the camera's plus the tool point's own scatter from the 12-bit readings
(``problem.PRIOR_SCALE_MM`` in every direction): the camera is not the only noise in a view.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from swiftpro_calibration.data import PoseData, covariance_from_upper, upper_of
from swiftpro_calibration.errors import CalibrationError

if TYPE_CHECKING:  # (OpenCV is not loaded for a calibration without a camera)
    from swiftpro_ros.camera.detection import Detection

CAMERA_NAMES = ("camera_x_mm", "camera_y_mm", "camera_z_mm", "camera_rx_deg", "camera_ry_deg", "camera_rz_deg")
HOLDER_NAMES = ("holder_forward_mm", "holder_aside_mm")
VIEW_NAMES = CAMERA_NAMES + HOLDER_NAMES
DEG = np.pi / 180.0
MIN_VIEWS = 6  # 8 unknowns of the camera and the holder, besides the arm's
REFERENCE_WRIST_DEG = 90.0
WRIST_DECIMALS = 3  # angles as sent are whole or tenths of degrees: this groups them, never splits one


def wrist_angles(data: PoseData) -> tuple[float, tuple[float, ...]]:
    """The views' reference wrist angle (nearest 90; of two, the smaller) and the others, ascending."""
    assert data.wrist_deg is not None  # views have it
    angles = sorted({float(a) for a in np.round(data.wrist_deg[data.is_view], WRIST_DECIMALS)})
    reference = min(angles, key=lambda a: (abs(a - REFERENCE_WRIST_DEG), a))
    return reference, tuple(a for a in angles if a != reference)


def turn_name(angle_deg: float) -> str:
    return f"wrist_{angle_deg:g}_turn_deg"


def view_names(data: PoseData) -> tuple[str, ...]:
    """The unknowns a data set's views bring, in a fixed order."""
    return VIEW_NAMES + tuple(turn_name(a) for a in wrist_angles(data)[1])


def rotation_from_vector_deg(vector_deg: np.ndarray) -> np.ndarray:
    from swiftpro_calibration.problem import rotation_from_vector

    return rotation_from_vector(np.asarray(vector_deg, dtype=float) * DEG)


def camera_to_base(values: dict[str, float]) -> np.ndarray:
    """4x4, the camera's optical frame to the model's frame (mm), from the unknowns' values."""
    out = np.eye(4)
    out[:3, :3] = rotation_from_vector_deg(np.array([values[n] for n in CAMERA_NAMES[3:]]))
    out[:3, 3] = [values[n] for n in CAMERA_NAMES[:3]]
    return out


def view_of(detection: Detection) -> tuple[np.ndarray, np.ndarray]:
    """A detection's marker centre (3,) in the camera's frame and its covariance's upper triangle (6,)."""
    return detection.marker_in_camera[:3, 3].copy(), upper_of(detection.covariance[None, :3, :3])[0]


def views_data(angles_deg: np.ndarray, wrist_deg: np.ndarray, detections: list[Detection | None],
               stamps_s: np.ndarray | None = None) -> PoseData:
    """Calibration data of the views whose marker was found (the others are dropped): the drive
    angles as read, the wrist's as sent, when each picture was taken (``stamps_s``, s; None: not
    said), and what the camera saw, each view's covariance for the
    corner noise all the views' residuals show together (``detection.pooled_noise_px``: one view's
    own floor is a guess for any camera; on rendered views the pooled figure halved the arm's error)."""
    from swiftpro_ros.camera.detection import blurred, pooled_noise_px

    kept = [k for k, d in enumerate(detections) if d is not None]
    if not kept:
        raise CalibrationError("the marker was found in none of the views: is it in the picture, and lit?")
    for k in kept:
        why = blurred(detections[k])  # type: ignore[arg-type]  # kept: found
        if why:
            raise CalibrationError(f"view {k + 1} is blurred: {why}; take it again")
    found = [d for d in detections if d is not None]
    noise = pooled_noise_px(found)
    centres, uppers = zip(*(view_of(d.with_noise(noise)) for d in found))
    n = len(kept)
    return PoseData(np.asarray(angles_deg, dtype=float)[kept], None, ("",) * n, np.full((n, 2), np.nan), ("",) * n,
                    np.array(centres), np.array(uppers), np.asarray(wrist_deg, dtype=float)[kept],
                    None if stamps_s is None else np.asarray(stamps_s, dtype=float)[kept])


class ViewModel:
    """The views' residuals and their derivatives, for the model's tool points at the views."""

    def __init__(self, data: PoseData, marker_height_mm: float | None) -> None:
        self.rows = np.flatnonzero(data.is_view)
        if marker_height_mm is None:
            raise CalibrationError("a camera's views need the marker's height above the tool point, measured "
                                   "(the surfaces file's camera: {marker_height_mm: h}): the views cannot give it")
        if len(self.rows) < MIN_VIEWS:
            raise CalibrationError(f"{len(self.rows)} camera views: at least {MIN_VIEWS} are needed for the camera's "
                                   "pose and the marker's holder")
        assert data.view_mm is not None and data.view_covariance_mm2 is not None  # is_view found some
        assert data.wrist_deg is not None  # is_view found some
        self.height_mm = float(marker_height_mm)
        self.measured = data.view_mm[self.rows]
        reference, others = wrist_angles(data)
        wrist = np.round(data.wrist_deg[self.rows], WRIST_DECIMALS)
        self.turns = {turn_name(a): np.flatnonzero(wrist == a) for a in others}  # name: its views
        self.sent_turn_deg = wrist - reference
        from swiftpro_calibration.problem import PRIOR_SCALE_MM

        camera = covariance_from_upper(data.view_covariance_mm2[self.rows])
        if np.any(np.linalg.eigvalsh(camera)[:, 0] <= 0.0):
            raise CalibrationError("a camera view's covariance is not positive definite")
        eigenvalues, vectors = np.linalg.eigh(camera + PRIOR_SCALE_MM ** 2 * np.eye(3))
        # Whitening by the symmetric inverse square root keeps each axis where it was.
        self.scale_mm = float(np.median(np.sqrt(eigenvalues[:, 0])))
        self.whitening = self.scale_mm * np.einsum("nij,nj,nkj->nik", vectors, 1.0 / np.sqrt(eigenvalues), vectors)

    def _offsets(self, tool: np.ndarray, values: dict[str, float],
                 ahead: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """The holder's offset in the model's frame (M, 3), and its derivative by the tool point
        (M, 3, 3) with ``ahead`` held (through the heading, which turns the effector's left and up;
        without ``ahead``, the level heading's direction turns too)."""
        turn = np.zeros(len(tool))
        for name, rows in self.turns.items():
            turn[rows] = values[name] * DEG
        forward = np.cos(turn) * values["holder_forward_mm"] - np.sin(turn) * values["holder_aside_mm"]
        aside = np.sin(turn) * values["holder_forward_mm"] + np.cos(turn) * values["holder_aside_mm"]
        radius2 = np.maximum(tool[:, 0] ** 2 + tool[:, 1] ** 2, 1e-9)
        heading = np.arctan2(tool[:, 1], tool[:, 0])
        c, s, zero = np.cos(heading), np.sin(heading), np.zeros(len(tool))
        level_heading = ahead is None
        if ahead is None:
            ahead = np.column_stack([c, s, zero])
        rise = ahead[:, 2]  # sin of the effector's tilt
        level = np.sqrt(np.maximum(1.0 - rise ** 2, 0.0))
        left = np.column_stack([-s, c, zero])
        up = np.column_stack([-rise * c, -rise * s, level])
        offset = forward[:, None] * ahead + aside[:, None] * left + self.height_mm * up
        by_heading = aside[:, None] * np.column_stack([-c, -s, zero]) \
            + self.height_mm * np.column_stack([rise * s, -rise * c, zero])
        if level_heading:
            by_heading += forward[:, None] * np.column_stack([-s, c, zero])
        heading_by_tool = np.column_stack([-tool[:, 1] / radius2, tool[:, 0] / radius2, zero])
        return offset, by_heading[:, :, None] * heading_by_tool[:, None, :]

    def predicted(self, tool: np.ndarray, values: dict[str, float], ahead: np.ndarray | None = None) -> np.ndarray:
        """(M, 3) the marker's centre in the camera's frame, mm, for the tool points at the views."""
        pose = camera_to_base(values)
        offset, _ = self._offsets(tool, values, ahead)
        return (tool + offset - pose[:3, 3]) @ pose[:3, :3]

    def residuals(self, tool: np.ndarray, values: dict[str, float],
                  ahead: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Whitened residuals (M, 3) and their derivative by the tool point (M, 3, 3), ``ahead`` held
        (``d_ahead`` gives the rest)."""
        rotation = camera_to_base(values)[:3, :3]
        _, offset_by_tool = self._offsets(tool, values, ahead)
        error = self.predicted(tool, values, ahead) - self.measured
        d_tool = self.whitening @ (rotation.T[None] @ (np.eye(3) + offset_by_tool))
        return np.einsum("nij,nj->ni", self.whitening, error), d_tool

    def d_ahead(self, tool: np.ndarray, values: dict[str, float], ahead: np.ndarray) -> np.ndarray:
        """(M, 3, 3): the whitened residuals by the effector's direction ``ahead``, the tool point
        held (the arm's unknowns turn and tilt the effector, and the holder with it)."""
        rotation = camera_to_base(values)[:3, :3]
        turn = np.zeros(len(tool))
        for name, rows in self.turns.items():
            turn[rows] = values[name] * DEG
        forward = np.cos(turn) * values["holder_forward_mm"] - np.sin(turn) * values["holder_aside_mm"]
        heading = np.arctan2(tool[:, 1], tool[:, 0])
        rise = ahead[:, 2]
        level = np.sqrt(np.maximum(1.0 - rise ** 2, 1e-12))
        by_ahead = forward[:, None, None] * np.eye(3)  # forward * ahead
        # height * up, up = (-rise cos h, -rise sin h, level): by ahead's z alone
        by_ahead[:, :, 2] += self.height_mm * np.column_stack([-np.cos(heading), -np.sin(heading), -rise / level])
        return self.whitening @ (rotation.T[None] @ by_ahead)

    def initial_values(self, tool: np.ndarray) -> dict[str, float]:
        """The camera and the holder that best fit the given model's tool points: the camera by
        Kabsch of the seen centres to the marker points, the holder and the camera's position then
        linear; twice, the second time from the first's holder."""
        from swiftpro_calibration.problem import kabsch, rotation_to_vector

        values = {name: 0.0 for name in VIEW_NAMES}
        for name, rows in self.turns.items():  # as sent, to begin with
            values[name] = float(self.sent_turn_deg[rows[0]])
        for _round in range(3):
            offset, _ = self._offsets(tool, values, None)
            rotation, _ = kabsch(self.measured, tool + offset)
            values.update(zip(CAMERA_NAMES[3:], (float(v) for v in np.degrees(rotation_to_vector(rotation)))))
            # rotation @ measured = tool + heading-turned holder - t  ->  linear in (holder, t)
            heading = np.arctan2(tool[:, 1], tool[:, 0])
            for name, rows in self.turns.items():
                heading[rows] += values[name] * DEG
            c, s = np.cos(heading), np.sin(heading)
            design = np.zeros((len(tool), 3, 5))
            design[:, 0, 0], design[:, 0, 1], design[:, 1, 0], design[:, 1, 1] = c, -s, s, c
            design[:, :, 2:] = -np.eye(3)
            target = self.measured @ rotation.T - tool - [0.0, 0.0, self.height_mm]
            solution, *_ = np.linalg.lstsq(design.reshape(-1, 5), target.reshape(-1), rcond=None)
            values["holder_forward_mm"], values["holder_aside_mm"] = float(solution[0]), float(solution[1])
            values.update(zip(CAMERA_NAMES[:3], (float(v) for v in solution[2:])))
        return values


# The model's frame itself: what a camera fitted with the arm turns and rises with (its pose is
# said relative to them, as the fit holds them).
FRAME_NAMES = ("base_offset_deg", "shoulder_height_mm", "tool_down_mm")
FRAME_UNSEEN = {
    "base_offset_deg": "the base's zero turn: the camera's pose is fitted and turns with it; a tracker, or holes at "
                       "known angles about the base, show it",
    "shoulder_height_mm": "the model's height: the camera's height is fitted and rises with it; a tip switch on a "
                          "surface of known height above the base plate shows it",
    "tool_down_mm": "the tool's drop: the marker's height above the tool point is measured, not seen; as "
                    "shoulder_height_mm",
}


def camera_pose_covariance(names: list[str], covariance: np.ndarray, values: dict[str, float]) -> np.ndarray:
    """6x6 over the camera's position (x, y, z mm) and a small turn of it about the model's x, y, z
    (deg): how well the views fix the camera relative to the arm's model as fitted, from the fit's
    covariance over ``names`` (its free unknowns). Given the model, not marginal: combinations of
    the arm's parameters that move every tool point alike (a rise, a turn about the base) move the
    fitted camera with them, millimetres of marginal spread that change no pixel's point on the
    table nor where the arm goes for it (the pose's covariance given every other unknown: the
    inverse of its block of the information)."""
    from swiftpro_calibration.problem import rotation_to_vector

    camera = [names.index(n) for n in CAMERA_NAMES]
    given_the_rest = np.linalg.inv(np.linalg.inv(covariance)[np.ix_(camera, camera)])
    # The rotation's unknowns are a rotation vector: their spread as turns about the model's axes.
    vector = np.array([values[n] for n in CAMERA_NAMES[3:]])
    rotation = rotation_from_vector_deg(vector)
    turns = np.zeros((3, 3))
    for k in range(3):
        step = np.zeros(3)
        step[k] = 1e-4
        turns[:, k] = np.degrees(rotation_to_vector(rotation_from_vector_deg(vector + step) @ rotation.T)) / 1e-4
    change = np.eye(6)
    change[3:, 3:] = turns
    return change @ given_the_rest @ change.T


def camera_document(values: dict[str, float], names: list[str], covariance: np.ndarray) -> dict:
    """The calibration file's ``camera`` block: the optical frame to the model's (REP 103's pose
    in metres is the node's; here mm and deg, as the rest of the file) and its 1-sigma spread."""
    pose = camera_to_base(values)
    sigma = np.sqrt(np.maximum(np.diag(camera_pose_covariance(names, covariance, values)), 0.0))
    return {"camera_to_base_mm": [[float(v) for v in row] for row in pose],
            "sigma_position_mm": [float(v) for v in sigma[:3]], "sigma_rotation_deg": [float(v) for v in sigma[3:]],
            "holder_mm": [values["holder_forward_mm"], values["holder_aside_mm"]]}


def camera_lines(values: dict[str, float], names: list[str], covariance: np.ndarray) -> list[str]:
    """What the report says of the camera: where it stands, how well the views fix that, the holder."""
    block = camera_document(values, names, covariance)
    x, y, z = block["camera_to_base_mm"][0][3], block["camera_to_base_mm"][1][3], block["camera_to_base_mm"][2][3]
    axis = camera_to_base(values)[:3, 2]
    sx, sy, sz = block["sigma_position_mm"]
    rx, ry, rz = block["sigma_rotation_deg"]
    return [f"the camera (model frame): at x {x:.2f} y {y:.2f} z {z:.2f} mm (1 sigma {sx:.3f} {sy:.3f} {sz:.3f} mm), "
            f"looking along ({axis[0]:+.3f}, {axis[1]:+.3f}, {axis[2]:+.3f}), turned within {rx:.4f} {ry:.4f} "
            f"{rz:.4f} deg about x y z; relative to the model as fitted",
            f"the marker's holder: {values['holder_forward_mm']:.2f} mm ahead of the tool point, "
            f"{values['holder_aside_mm']:.2f} mm to its left (at the reference wrist angle); a view's residual reads "
            "in mm across the line of sight, its depth weighed by its own noise"]
