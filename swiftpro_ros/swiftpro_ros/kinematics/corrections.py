"""Non-geometric corrections on top of the vector-loop geometry: what a real arm does that no
rigid-link dimension holds, in a form the calibration can identify and the driver can apply.

Terms (each optional; a calibration keeps only those its held-out error says help):
- ``encoder_<joint>`` (base, left, right): a magnetic encoder's once-per-revolution error (a magnet
  off its axis): the joint's true angle is the reading plus ``c cos(reading) + s sin(reading)`` deg;
- ``encoder2_<joint>``: its twice-per-revolution error (a tilted magnet, the sensor's own
  non-linearity): ``c2 cos(2 reading) + s2 sin(2 reading)``;
- ``compliance``: the upper arm's weight bending the shoulder: the lower arm's true angle is less by
  ``k cos(R)``. A two-link arm's gravity moments are linear in the cosines of its links' angles
  (any mass distribution): about the shoulder ``a cos(L) + b cos(R)``, about the elbow
  ``c cos(R)`` (plus constants, which the angle offsets hold); ``a`` and ``c`` have the shape of the
  encoders' first harmonics and are held by them, ``b`` is this term;
- ``tilt``: the base axis leans by small angles about x and y (a table not quite level; the
  tracker-frame option holds the same, so the two are never identified together).

Units are in the names (deg). All zero (``NONE``) is the rigid model.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from swiftpro_ros.errors import GeometryFileError

Array = NDArray[np.float64]
JOINTS = ("base", "left", "right")
TERMS: dict[str, tuple[str, ...]] = {
    **{f"encoder_{joint}": (f"{joint}_encoder_cos_deg", f"{joint}_encoder_sin_deg") for joint in JOINTS},
    **{f"encoder2_{joint}": (f"{joint}_encoder_cos2_deg", f"{joint}_encoder_sin2_deg") for joint in JOINTS},
    "compliance": ("shoulder_compliance_deg",),
    "tilt": ("tilt_x_deg", "tilt_y_deg"),
}
CORRECTION_NAMES: tuple[str, ...] = tuple(name for names in TERMS.values() for name in names)
BODY_NAMES = TERMS["tilt"]  # the rest act on the joint angles


def term_of(name: str) -> str:
    return next(term for term, names in TERMS.items() if name in names)


def _rotation_x(angle_rad: float) -> Array:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rotation_y(angle_rad: float) -> Array:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class Corrections:
    """A value per name of ``CORRECTION_NAMES`` (missing: 0)."""

    values: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.values) - set(CORRECTION_NAMES))
        if unknown:
            raise GeometryFileError(f"unknown correction(s): {', '.join(unknown)}")
        try:
            clean = {name: float(value) for name, value in self.values.items()}
        except (TypeError, ValueError):
            raise GeometryFileError(f"corrections must be numbers: {self.values}") from None
        if not all(np.isfinite(v) for v in clean.values()):
            raise GeometryFileError(f"corrections must be finite: {clean}")
        object.__setattr__(self, "values", clean)

    def __getitem__(self, name: str) -> float:
        return self.values.get(name, 0.0)

    @property
    def any(self) -> bool:
        return any(v != 0.0 for v in self.values.values())

    def with_values(self, **changes: float) -> Corrections:
        return Corrections({**self.values, **changes})

    # ---- the joints ----
    def _coefficients(self, suffix: str) -> Array:
        return np.array([self[f"{joint}_encoder_{suffix}_deg"] for joint in JOINTS])

    def joints(self, readings_deg: ArrayLike) -> Array:
        """True joint angles (..., 3) for encoder readings (B, L, R), degrees."""
        reading = np.asarray(readings_deg, dtype=float)
        rad = np.radians(reading)
        out = (reading + self._coefficients("cos") * np.cos(rad) + self._coefficients("sin") * np.sin(rad)
               + self._coefficients("cos2") * np.cos(2 * rad) + self._coefficients("sin2") * np.sin(2 * rad))
        out[..., 1] -= self["shoulder_compliance_deg"] * np.cos(rad[..., 2])
        return out

    def joint_columns(self, readings_deg: Array) -> dict[str, tuple[int, Array]]:
        """For each joint term's name: the joint (0 B, 1 L, 2 R) it changes and d joint / d value per pose."""
        rad = np.radians(readings_deg)
        columns: dict[str, tuple[int, Array]] = {}
        for j, joint in enumerate(JOINTS):
            columns[f"{joint}_encoder_cos_deg"] = (j, np.cos(rad[:, j]))
            columns[f"{joint}_encoder_sin_deg"] = (j, np.sin(rad[:, j]))
            columns[f"{joint}_encoder_cos2_deg"] = (j, np.cos(2 * rad[:, j]))
            columns[f"{joint}_encoder_sin2_deg"] = (j, np.sin(2 * rad[:, j]))
        columns["shoulder_compliance_deg"] = (1, -np.cos(rad[:, 2]))
        return columns

    def readings(self, joints_deg: ArrayLike) -> Array:
        """The encoder readings of true joint angles: ``joints`` inverted (fixed point; the
        correction's slope is ~1e-2 at most, so a few steps reach rounding)."""
        joints = np.asarray(joints_deg, dtype=float)
        reading = joints.copy()
        for _ in range(8):
            reading = reading - (self.joints(reading) - joints)
        return reading

    # ---- the body ----
    def tilt_rotation(self) -> Array:
        return _rotation_y(np.radians(self["tilt_y_deg"])) @ _rotation_x(np.radians(self["tilt_x_deg"]))

    @property
    def tilted(self) -> bool:
        return self["tilt_x_deg"] != 0.0 or self["tilt_y_deg"] != 0.0

    def deform(self, points_mm: ArrayLike) -> Array:
        """Where the tool is, from where the rigid mechanism on a level base puts it (N, 3)."""
        return np.asarray(points_mm, dtype=float) @ self.tilt_rotation().T

    def undeform(self, points_mm: ArrayLike) -> Array:
        """The rigid mechanism's point that ``deform`` takes to ``points_mm``."""
        return np.asarray(points_mm, dtype=float) @ self.tilt_rotation()

    def body_columns(self, rigid_mm: Array) -> dict[str, Array]:
        """d deformed / d each body term's value (N, 3), mm per unit of the name, at rigid points."""
        ax, ay = np.radians(self["tilt_x_deg"]), np.radians(self["tilt_y_deg"])
        dx = np.array([[0.0, 0.0, 0.0], [0.0, -np.sin(ax), -np.cos(ax)], [0.0, np.cos(ax), -np.sin(ax)]])
        dy = np.array([[-np.sin(ay), 0.0, np.cos(ay)], [0.0, 0.0, 0.0], [-np.cos(ay), 0.0, -np.sin(ay)]])
        deg = np.pi / 180.0
        return {"tilt_x_deg": rigid_mm @ (_rotation_y(ay) @ dx).T * deg,
                "tilt_y_deg": rigid_mm @ (dy @ _rotation_x(ax)).T * deg}

    # ---- files ----
    def as_dict(self) -> dict[str, float]:
        return {name: self.values[name] for name in CORRECTION_NAMES if self.values.get(name, 0.0) != 0.0}

    @classmethod
    def load(cls, path: str | Path) -> Corrections:
        """The ``corrections:`` mapping of a calibration YAML (none: ``NONE``); the file was read
        as a geometry already, so only its own mistakes are reported here."""
        try:
            document = yaml.safe_load(Path(path).read_text())
        except (OSError, yaml.YAMLError) as error:
            raise GeometryFileError(f"cannot read corrections from {path}: {error}") from None
        try:
            return cls.from_dict(document.get("corrections") if isinstance(document, dict) else None)
        except GeometryFileError as error:
            raise GeometryFileError(f"{path}: {error}") from None

    @classmethod
    def from_dict(cls, values: object) -> Corrections:
        if values is None:
            return NONE
        if not isinstance(values, dict):
            raise GeometryFileError(f"'corrections:' must be a mapping of name -> value, got {values!r}")
        return cls(dict(values))


NONE = Corrections()
