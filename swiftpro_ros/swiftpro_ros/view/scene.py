"""One arm's part of the 3D view: its URDF posed by joint states (passive joints included, so the
parallelograms move as on the arm), the tool point, the last targets, the tracker's points, the
calibrated model's tool point beside the firmware's, a calibration's residuals as arrows, and a
webcam's frustum where the calibration puts it with the marker it detects.

Built on viser (a three.js page served from Python, which loads URDFs through yourdfpy, as the
project does); metres throughout, as the URDF and REP 103. Several arms share one server, each
under its own root node (its namespace) and shifted along y so they stand side by side.
"""
from __future__ import annotations

import io
import threading
from collections import deque

import numpy as np
import viser
import yourdfpy
from numpy.typing import ArrayLike
from viser.extras import ViserUrdf

TARGETS_KEPT = 10
TRACKER_POINTS_KEPT = 500
TOOL_COLOUR = (230, 120, 20)
TARGET_COLOUR = (220, 30, 30)
TRACKER_COLOUR = (30, 140, 230)
MODEL_COLOUR = (40, 180, 60)  # the calibrated model's tool point
FIRMWARE_COLOUR = (150, 150, 150)  # the firmware's
RESIDUAL_COLOUR = (200, 0, 160)
CAMERA_COLOUR = (0, 170, 170)  # the webcam's frustum
SEEN_COLOUR = (250, 190, 0)  # the marker where the camera sees it, and the line of sight to it
FRUSTUM_M = 0.06  # how deep the frustum is drawn
DEFAULT_FOV_RAD, DEFAULT_ASPECT = np.radians(40.0), 16.0 / 9.0  # until a camera_info says


class ArmScene:
    """What the view shows of one arm; every setter may be called from any thread."""

    def __init__(self, server: viser.ViserServer, name: str, offset_m: ArrayLike = (0.0, 0.0, 0.0),
                 prefix: str = "") -> None:
        self.server = server
        self.name = name or "arm"
        self.root = "/" + self.name.strip("/").replace("/", "_")
        self.prefix = prefix  # of the URDF's link and joint names (the state node's frame_prefix)
        self._lock = threading.Lock()
        self._frame = server.scene.add_frame(self.root, show_axes=False, position=tuple(np.asarray(offset_m, float)))
        server.scene.add_label(f"{self.root}/label", self.name, position=(0.0, 0.0, 0.32))
        self._robot: yourdfpy.URDF | None = None
        self._urdf: ViserUrdf | None = None
        self._model_node: viser.FrameHandle | None = None
        self._loads = 0
        self._names: list[str] = []
        self.configuration: np.ndarray | None = None  # radians, in the order of the URDF's joints
        self._targets: deque[np.ndarray] = deque(maxlen=TARGETS_KEPT)
        self._tracker: deque[np.ndarray] = deque(maxlen=TRACKER_POINTS_KEPT)
        self.tool_m: np.ndarray | None = None
        self.model_points_m: tuple[np.ndarray, np.ndarray] | None = None  # (calibrated, firmware)
        self.residual_segments_m: np.ndarray | None = None  # (N, 2, 3)
        self.camera_to_base_m: np.ndarray | None = None  # 4x4, the camera's optical frame in the base frame
        self.camera_view: tuple[float, float] = (float(DEFAULT_FOV_RAD), DEFAULT_ASPECT)  # vertical fov (rad), w/h
        self.marker_corners_m: np.ndarray | None = None  # (4, 3): the detected marker's corners, base frame

    # ---- the model ----
    def set_description(self, urdf_xml: str) -> None:
        """Load (or replace) the arm's URDF: a calibration brings a new one."""
        robot = yourdfpy.URDF.load(io.BytesIO(urdf_xml.encode()), build_scene_graph=True, load_meshes=False)
        with self._lock:
            # Each description under a node of its own: removing that node takes the old model's
            # whole tree away at once.
            if self._model_node is not None:
                self._model_node.remove()
            self._loads += 1
            name = f"{self.root}/model{self._loads}"
            self._model_node = self.server.scene.add_frame(name, show_axes=False)
            self._robot = robot
            self._urdf = ViserUrdf(self.server, robot, root_node_name=name)
            self._names = list(self._urdf.get_actuated_joint_names())
            if self.configuration is not None and len(self.configuration) == len(self._names):
                self._pose(self.configuration)

    @property
    def loaded(self) -> bool:
        return self._urdf is not None

    def set_joint_state(self, names: list[str], positions: ArrayLike) -> None:
        """Pose the model; joints not named keep their last value."""
        with self._lock:
            if self._urdf is None:
                return
            values = dict(zip(names, np.asarray(positions, dtype=float)))
            current = self.configuration if self.configuration is not None and \
                len(self.configuration) == len(self._names) else np.zeros(len(self._names))
            self._pose(np.array([values.get(n, current[k]) for k, n in enumerate(self._names)]))

    def _pose(self, configuration: np.ndarray) -> None:
        self.configuration = configuration
        self._urdf.update_cfg(configuration)
        self._robot.update_cfg(configuration)
        tool = self._robot.get_transform(frame_to=f"{self.prefix}tool_point", frame_from=f"{self.prefix}Base")
        self.tool_m = np.asarray(tool[:3, 3], dtype=float)
        self.server.scene.add_icosphere(f"{self.root}/tool", radius=0.006, color=TOOL_COLOUR,
                                        position=tuple(self.tool_m))

    # ---- what happens around it ----
    def add_target(self, point_m: ArrayLike) -> None:
        """A target the arm was sent to (the last few stay shown)."""
        with self._lock:
            self._targets.append(np.asarray(point_m, dtype=float))
            self.server.scene.add_point_cloud(f"{self.root}/targets", np.array(self._targets),
                                              TARGET_COLOUR, point_size=0.008, point_shape="diamond")

    def add_tracker_point(self, point_m: ArrayLike) -> None:
        with self._lock:
            self._tracker.append(np.asarray(point_m, dtype=float))
            self.server.scene.add_point_cloud(f"{self.root}/tracker", np.array(self._tracker),
                                              TRACKER_COLOUR, point_size=0.003, point_shape="circle")

    def set_model_points(self, calibrated_m: ArrayLike, firmware_m: ArrayLike) -> None:
        """The tool point by the calibrated model and by the firmware's, for the same angles."""
        with self._lock:
            self.model_points_m = (np.asarray(calibrated_m, float), np.asarray(firmware_m, float))
            self.server.scene.add_icosphere(f"{self.root}/calibrated", radius=0.004, color=MODEL_COLOUR,
                                            position=tuple(np.asarray(calibrated_m, float)))
            self.server.scene.add_icosphere(f"{self.root}/firmware", radius=0.004, color=FIRMWARE_COLOUR,
                                            position=tuple(np.asarray(firmware_m, float)))

    def set_residuals(self, predicted_m: ArrayLike, measured_m: ArrayLike, scale: float = 20.0) -> None:
        """A calibration's residual per pose: an arrow from the model's point toward the measured
        one, ``scale`` times its length (residuals are tenths of a millimetre)."""
        p = np.asarray(predicted_m, dtype=float).reshape(-1, 3)
        m = np.asarray(measured_m, dtype=float).reshape(-1, 3)
        segments = np.stack([p, p + scale * (m - p)], axis=1)
        with self._lock:
            self.residual_segments_m = segments
            self.server.scene.add_line_segments(f"{self.root}/residuals", segments, RESIDUAL_COLOUR,
                                                thickness=2.0, thickness_units="screen")

    # ---- a webcam beside the arm ----
    def set_camera(self, camera_to_base_m: ArrayLike) -> None:
        """Where the calibration puts the camera: its optical frame (OpenCV's: z ahead, y down,
        viser's frustum convention too) in the arm's base frame, metres."""
        with self._lock:
            self.camera_to_base_m = np.asarray(camera_to_base_m, dtype=float).reshape(4, 4)
            self._draw_camera()

    def set_camera_view(self, fov_y_rad: float, aspect: float) -> None:
        """The camera's vertical field of view and width over height (from its camera_info)."""
        with self._lock:
            self.camera_view = (float(fov_y_rad), float(aspect))
            if self.camera_to_base_m is not None:
                self._draw_camera()

    def _draw_camera(self) -> None:
        from scipy.spatial.transform import Rotation

        pose = self.camera_to_base_m
        x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
        fov, aspect = self.camera_view
        self.server.scene.add_camera_frustum(f"{self.root}/camera", fov=fov, aspect=aspect, scale=FRUSTUM_M,
                                             color=CAMERA_COLOUR, thickness=2.0, thickness_units="screen",
                                             wxyz=(w, x, y, z), position=tuple(pose[:3, 3]))

    def set_marker_seen(self, marker_in_camera_m: ArrayLike, side_m: float) -> None:
        """A detection: the marker's square (``side_m`` wide) where the camera sees it, and the
        line of sight to its centre; drawn once the camera's pose is known."""
        from swiftpro_ros.camera.marker import MarkerSpec
        from swiftpro_ros.camera.pinhole import apply

        square_m = MarkerSpec(side_mm=side_m * 1000.0).corners_mm() / 1000.0
        with self._lock:
            if self.camera_to_base_m is None:
                return
            in_base = self.camera_to_base_m @ np.asarray(marker_in_camera_m, dtype=float).reshape(4, 4)
            corners = apply(in_base, square_m)
            self.marker_corners_m = corners
            edges = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)
            sight = np.array([[self.camera_to_base_m[:3, 3], in_base[:3, 3]]])
            self.server.scene.add_line_segments(f"{self.root}/seen", np.concatenate([edges, sight]), SEEN_COLOUR,
                                                thickness=3.0, thickness_units="screen")


def serve(host: str = "127.0.0.1", port: int = 8080) -> viser.ViserServer:
    """A viser server whose camera looks at a desk-sized scene; a grid on the table's plane."""
    server = viser.ViserServer(host=host, port=port, verbose=False)
    server.initial_camera.position = (0.45, -0.38, 0.3)
    server.initial_camera.look_at = (0.12, 0.0, 0.06)
    server.scene.add_grid("/grid", width=1.0, height=1.0, cell_size=0.05, position=(0.15, 0.0, -0.1))
    # Plain lights instead of the image-based environment: a browser decodes that image when it
    # gets to it, so the same scene would be lit differently from one moment to the next.
    server.scene.configure_environment_map(hdri=None)
    server.scene.add_light_ambient("/light/ambient", intensity=1.2)
    server.scene.add_light_directional("/light/sun", intensity=2.0, position=(0.6, -0.8, 1.2))
    return server
