"""The named parameters of the Swift Pro's real mechanism (the vector-loop model's dimensions).

Every value is in the unit its name ends with (``_mm`` or ``_deg``). ``docs/kinematics.md`` shows
where each one is on the mechanism and which vector of the thesis it is.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

from swiftpro_ros.errors import GeometryFileError
from swiftpro_ros.files import write_atomic
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Mode


@dataclass(frozen=True)
class Parameter:
    name: str
    thesis: str  # the thesis's symbol for it (ch. 5), or what the thesis left out
    description: str


# Nominal choices where the firmware says nothing (it assumes ideal parallelograms, whose link sizes
# it never needs); any ideal parallelograms reproduce the firmware's FK exactly. The directions are
# chosen so that no parallelogram comes within 19 degrees of its singular (collinear) shape anywhere
# in the firmware's joint range (0 <= L <= 135.6, 0 <= R <= 119.9, 29 <= L + R <= 170):
# crank vs lower arm: 190 - (L + R) in 20..161; ground link (158 deg) vs lower arm: 22..158;
# elbow plate's front arm (30 deg) vs upper arm (-R): 30..150.
CRANK_ZERO_DEG = 190.0  # crank direction at R = 0 (fixes the meaning of right_offset_deg)
NOMINAL_LEVER_BEND_DEG = 10.0
NOMINAL_CRANK_MM = 35.0
NOMINAL_GROUND_LINK = (-37.0, 15.0)  # shoulder -> rear levelling rod pivot, mm (forward, up)
NOMINAL_PLATE_FRONT_MM = 40.0
NOMINAL_PLATE_FRONT_DIRECTION_DEG = 30.0

PARAMETERS: tuple[Parameter, ...] = (
    # Loops 1-2: positioning of the wrist point P.
    Parameter("shoulder_forward_mm", "x0", "shoulder axis ahead of the base axis"),
    Parameter("shoulder_height_mm", "y0", "shoulder axis above the firmware's z = 0 (plus the tool drop)"),
    Parameter("lower_arm_mm", "b4", "shoulder axis to elbow axis"),
    Parameter("upper_arm_mm", "b3", "elbow axis to wrist axis P"),
    Parameter("left_offset_deg", "phi10", "left motor: lower-arm angle minus the reported L"),
    Parameter("right_offset_deg", "phi20", "right motor: crank angle error against the reported R"),
    Parameter("crank_mm", "b7", "right motor crank"),
    Parameter("connecting_rod_mm", "b6", "rod from the crank to the upper arm's lever"),
    Parameter("lever_mm", "b5", "upper arm's lever behind the elbow"),
    Parameter("lever_bend_deg", "delta", "bend of the lever against the upper arm's line"),
    Parameter("right_axis_forward_mm", "b8", "right motor axis ahead of the shoulder axis"),
    Parameter("right_axis_up_mm", "b9", "right motor axis above the shoulder axis"),
    # Loops 3-4: the parallelograms that keep the effector level.
    Parameter("ground_link_forward_mm", "b17", "shoulder axis to the rear levelling rod's base pivot, forward"),
    Parameter("ground_link_up_mm", "b18", "shoulder axis to the rear levelling rod's base pivot, up"),
    Parameter("rear_rod_mm", "b16", "rear levelling rod (along the lower arm)"),
    Parameter("plate_rear_mm", "b15", "elbow plate: elbow axis to the rear rod's pivot"),
    Parameter("plate_angle_deg", "alpha", "elbow plate: angle from its rear arm to its front arm"),
    Parameter("plate_front_mm", "b10", "elbow plate: elbow axis to the front rod's pivot"),
    Parameter("front_rod_mm", "b11", "front levelling rod (along the upper arm)"),
    Parameter("effector_forward_mm", "b12", "effector: wrist axis to the front rod's pivot, forward"),
    Parameter("effector_up_mm", "b13", "effector: wrist axis to the front rod's pivot, up"),
    # The tool point on the effector, and the base rotation (not in the thesis).
    Parameter("tool_forward_mm", "-", "tool point ahead of the wrist axis (effector frame)"),
    Parameter("tool_down_mm", "-", "tool point below the wrist axis (effector frame)"),
    Parameter("base_offset_deg", "-", "base angle minus the reported B"),
)
NAMES: tuple[str, ...] = tuple(p.name for p in PARAMETERS)
INDEX: dict[str, int] = {name: i for i, name in enumerate(NAMES)}


def kind_of(name: str) -> str:
    """What a parameter is, for how far a real arm's may stray: ``angle`` (deg), ``tool`` (the
    effector's tool offsets, mm), ``axis`` (where a motor axis or pivot sits, mm) or ``length`` (mm)."""
    if name.endswith("_deg"):
        return "angle"
    if name.startswith("tool_"):
        return "tool"
    if name.startswith(("right_axis", "ground_link", "shoulder")):
        return "axis"
    return "length"
Array = NDArray[np.float64]


def nominal_values(mode: Mode = Mode.NORMAL) -> dict[str, float]:
    """The nominal geometry: reduces exactly to the firmware's FK for this mode."""
    gx, gz = NOMINAL_GROUND_LINK
    plate_rear_deg = math.degrees(math.atan2(gz, gx))
    front = math.radians(NOMINAL_PLATE_FRONT_DIRECTION_DEG)
    tool = firmware.MODE_OFFSETS[Mode(mode)]
    return {
        "shoulder_forward_mm": firmware.SHOULDER_FORWARD_MM,
        "shoulder_height_mm": firmware.SHOULDER_HEIGHT_MM,
        "lower_arm_mm": firmware.LOWER_ARM_MM,
        "upper_arm_mm": firmware.UPPER_ARM_MM,
        "left_offset_deg": 0.0,
        "right_offset_deg": 0.0,
        "crank_mm": NOMINAL_CRANK_MM,
        "connecting_rod_mm": firmware.LOWER_ARM_MM,
        "lever_mm": NOMINAL_CRANK_MM,
        "lever_bend_deg": NOMINAL_LEVER_BEND_DEG,
        "right_axis_forward_mm": 0.0,
        "right_axis_up_mm": 0.0,
        "ground_link_forward_mm": gx,
        "ground_link_up_mm": gz,
        "rear_rod_mm": firmware.LOWER_ARM_MM,
        "plate_rear_mm": math.hypot(gx, gz),
        "plate_angle_deg": NOMINAL_PLATE_FRONT_DIRECTION_DEG - plate_rear_deg,
        "plate_front_mm": NOMINAL_PLATE_FRONT_MM,
        "front_rod_mm": firmware.UPPER_ARM_MM,
        "effector_forward_mm": NOMINAL_PLATE_FRONT_MM * math.cos(front),
        "effector_up_mm": NOMINAL_PLATE_FRONT_MM * math.sin(front),
        "tool_forward_mm": tool.front_mm,
        "tool_down_mm": tool.height_mm,
        "base_offset_deg": 0.0,
    }


@dataclass(frozen=True)
class Geometry:
    """One arm's mechanism: a value for every parameter in ``NAMES``, in the units of the names."""

    values: Array

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype=np.float64)
        if values.shape != (len(NAMES),) or not np.all(np.isfinite(values)):
            raise GeometryFileError(f"a geometry needs {len(NAMES)} finite values, got {values.shape}")
        values.setflags(write=False)
        object.__setattr__(self, "values", values)

    @classmethod
    def nominal(cls, mode: Mode = Mode.NORMAL) -> Geometry:
        nominal = nominal_values(mode)
        return cls(np.array([nominal[name] for name in NAMES]))

    @classmethod
    def from_dict(cls, values: dict[str, float], base: Geometry | None = None) -> Geometry:
        """Named values; names not given keep ``base``'s value (nominal by default)."""
        unknown = sorted(set(values) - set(NAMES))
        if unknown:
            raise GeometryFileError(f"unknown geometry parameter(s): {', '.join(unknown)}")
        vector = (base if base is not None else cls.nominal()).values.copy()
        for name, value in values.items():
            try:
                vector[INDEX[name]] = float(value)
            except (TypeError, ValueError):
                raise GeometryFileError(f"geometry parameter {name} is not a number: {value!r}") from None
        return cls(vector)

    def as_dict(self) -> dict[str, float]:
        return {name: float(v) for name, v in zip(NAMES, self.values)}

    def __getitem__(self, name: str) -> float:
        return float(self.values[INDEX[name]])

    def with_values(self, **changes: float) -> Geometry:
        return Geometry.from_dict(changes, base=self)

    @classmethod
    def load(cls, path: str | Path) -> Geometry:
        """Read a geometry YAML (``geometry:`` mapping of name -> value; missing names are nominal)."""
        path = Path(path)
        try:
            document = yaml.safe_load(path.read_text())
        except OSError as error:
            raise GeometryFileError(f"cannot read geometry file {path}: {error.strerror}") from None
        except yaml.YAMLError as error:
            raise GeometryFileError(f"geometry file {path} is not valid YAML: {error}") from None
        if not isinstance(document, dict) or not isinstance(document.get("geometry"), dict):
            raise GeometryFileError(f"geometry file {path} has no 'geometry:' mapping of parameters")
        mode = Mode(int(document.get("mode", Mode.NORMAL)))
        try:
            return cls.from_dict(document["geometry"], base=cls.nominal(mode))
        except GeometryFileError as error:
            raise GeometryFileError(f"{path}: {error}") from None

    def save(self, path: str | Path, comment: str = "", extra: dict | None = None) -> Path:
        """Write atomically as YAML, in the form ``load`` reads."""
        document = {"geometry": self.as_dict(), **(extra or {})}
        header = "".join(f"# {line}\n" for line in comment.splitlines())
        return write_atomic(path, header + yaml.safe_dump(document, sort_keys=False))
