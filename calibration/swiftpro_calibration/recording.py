"""rosbag2 (MCAP) recordings of the arm's state and the tracker's points, read and written with rosbags,
and ``load_poses``: pose data from a recording or a CSV."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from swiftpro_calibration.data import PoseData, read_csv
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.pairing import Samples, pair

STATE_TOPIC = "/SwiftproState_topic"
TRACKER_TOPIC = "/tracker/point"
STATE_TYPE = "swiftpro_msgs/msg/SwiftproState"
POINT_TYPE = "geometry_msgs/msg/PointStamped"
STATE_DEFINITION = """float64 motor_angle1
float64 motor_angle2
float64 motor_angle3
float64 motor_angle4
float64 x
float64 y
float64 z
uint8 pump
uint8 swiftpro_status
uint8 gripper
"""


def typestore():
    # rosbags is imported where a recording is read or written: a CSV fit does without its 50 ms.
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(STATE_DEFINITION, STATE_TYPE))
    return store


class RecordingWriter:
    """Writes state and tracker messages (as received, with receive stamps) to an MCAP rosbag2."""

    def __init__(self, path: str | Path) -> None:
        self.store = typestore()
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.writer = Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.state = self.writer.add_connection(STATE_TOPIC, STATE_TYPE, typestore=self.store)
        self.point = self.writer.add_connection(TRACKER_TOPIC, POINT_TYPE, typestore=self.store)

    def write_state(self, stamp_ns: int, angles_deg: tuple[float, float, float, float],
                    xyz_mm: tuple[float, float, float]) -> None:
        cls = self.store.types[STATE_TYPE]
        msg = cls(*angles_deg, *xyz_mm, 0, 1, 0)
        self.writer.write(self.state, stamp_ns, self.store.serialize_cdr(msg, STATE_TYPE))

    def write_point(self, stamp_ns: int, xyz_m: tuple[float, float, float], frame_id: str = "tracker") -> None:
        types = self.store.types
        header = types["std_msgs/msg/Header"](types["builtin_interfaces/msg/Time"](stamp_ns // 10**9, stamp_ns % 10**9),
                                              frame_id)
        msg = types[POINT_TYPE](header, types["geometry_msgs/msg/Point"](*xyz_m))
        self.writer.write(self.point, stamp_ns, self.store.serialize_cdr(msg, POINT_TYPE))

    def close(self) -> None:
        self.writer.close()


def read_samples(path: str | Path) -> Samples:
    """Angle and tracker samples of a recording (times in seconds from the bag's stamps)."""
    path = Path(path)
    store = typestore()
    angles, points = [], []
    try:
        from rosbags.rosbag2 import Reader

        with Reader(path) as reader:
            wanted = [c for c in reader.connections if c.topic in (STATE_TOPIC, TRACKER_TOPIC)]
            if not wanted:
                raise CalibrationError(f"{path} has neither {STATE_TOPIC} nor {TRACKER_TOPIC}")
            for connection, stamp, raw in reader.messages(connections=wanted):
                msg = store.deserialize_cdr(raw, connection.msgtype)
                t = stamp * 1e-9
                if connection.topic == STATE_TOPIC:
                    angles.append((t, msg.motor_angle1, msg.motor_angle2, msg.motor_angle3))
                else:
                    p = msg.point
                    points.append((t, p.x * 1000.0, p.y * 1000.0, p.z * 1000.0))
    except CalibrationError:
        raise
    except Exception as error:  # rosbags raises several kinds for unreadable bags
        raise CalibrationError(f"cannot read the recording {path}: {error}") from None
    return Samples(np.array(angles).reshape(-1, 4), np.array(points).reshape(-1, 4))


def load_poses(path: str | Path, need_points: bool = True) -> PoseData:
    """CSV pose data, a folder holding one as ``poses.csv`` (the recorder's output_dir, a ``swiftpro
    collect`` folder), or a rosbag2 recording (folder or .mcap) of the recorder."""
    p = Path(path)
    if p.is_dir() and (p / "poses.csv").is_file():
        return read_csv(p / "poses.csv", need_points=need_points)
    if p.is_dir() or p.suffix == ".mcap":
        if not p.exists():
            raise CalibrationError(f"no recording at {p}")
        return pair(read_samples(p))
    return read_csv(p, need_points=need_points)
