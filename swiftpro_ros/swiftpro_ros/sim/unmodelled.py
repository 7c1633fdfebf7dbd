"""What a real Swift Pro does that no rigid-link geometry holds: the simulated arm's errors outside
the calibration's 24 parameters. All zero (``NONE``) is the rigid model's world; ``drawn(seed)``
gives a realistic arm, and each error can be left out (``without``).

Written as physics, not as the calibration's terms (``kinematics/corrections.py``): the encoders'
error has two harmonics of its own phase, the compliance bends the arm under the moments of its
links' masses at their centres, the backlash depends on the history of moves. Magnitudes, one sigma
unless said (our reading of the sources; not measured on a Swift Pro):

- ``encoder``: the magnetic encoders' error, a once-per-revolution term of ~0.2 deg (a magnet off
  its axis) and a twice-per-revolution one of ~0.05 deg (a tilted magnet, the sensor's own
  non-linearity); AS5600-class 12-bit sensors state up to about 1 deg uncorrected, a few tenths
  after assembly is usual for small arms that use them;
- ``backlash``: a dead band of ~0.15 deg per drive (belt and gear drives of hobby-grade arms,
  0.1-0.5 deg): the joint lags the motor by half of it, against its last direction of motion. The
  encoders sit on the joints, so they see it: it costs positioning, not calibration;
- ``compliance``: the shoulder and elbow give under the moments of the links' and effector's
  weights (masses below, at the links' middles and the tool), ~0.07 and ~0.2 deg per N m: the tool
  drops ~0.3 mm at full reach. The encoders do not see it (it is in the links' and bearings'
  structure past them). Compliance is the dominant non-geometric error of small arms in the
  non-geometric calibration literature (e.g. Judd and Knasinski 1990; Whitney et al. 1986);
- ``tilt``: the base axis leans ~0.1 deg about x and about y (a table not quite level).
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.geometry import Geometry

KINDS = ("encoder", "backlash", "compliance", "tilt")
GRAVITY = 9.81
# Masses (kg) that load the joints: the lower arm, the upper arm (with the levelling rods), the
# effector with the wrist servo and a suction cup. Estimates for a 2.2 kg arm whose base and
# motors weigh most of it.
LOWER_ARM_KG = 0.10
UPPER_ARM_KG = 0.12
EFFECTOR_KG = 0.15
# The sign that makes each drive's angle droop: L up is the lower arm raised; R up lowers the upper arm.
DROOP_SIGN = np.array([0.0, -1.0, 1.0])


def _rotation(tilt_deg: tuple[float, float]) -> np.ndarray:
    ax, ay = np.radians(tilt_deg)
    rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    return ry @ rx


@dataclass(frozen=True)
class UnmodelledErrors:
    encoder_amplitude_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # once per revolution (B, L, R)
    encoder_phase_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    encoder_amplitude2_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # twice per revolution
    encoder_phase2_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    backlash_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # dead band of each drive
    shoulder_compliance_deg_per_nm: float = 0.0
    elbow_compliance_deg_per_nm: float = 0.0
    payload_kg: float = 0.0  # what the tool carries, beyond the effector
    base_tilt_deg: tuple[float, float] = (0.0, 0.0)  # the base axis' lean about x and y

    def encoder_error_deg(self, joint_deg: np.ndarray) -> np.ndarray:
        """What each encoder adds to the true joint angle (degrees), for angles (..., 3)."""
        joint = np.asarray(joint_deg, dtype=float)
        first = np.asarray(self.encoder_amplitude_deg) * np.sin(np.radians(joint + np.asarray(self.encoder_phase_deg)))
        second = np.asarray(self.encoder_amplitude2_deg) * np.sin(
            np.radians(2.0 * joint + np.asarray(self.encoder_phase2_deg)))
        return first + second

    def joint_from_reading(self, reading_deg: np.ndarray) -> np.ndarray:
        """The true joint angles whose encoder readings are ``reading_deg`` (a few fixed-point steps)."""
        reading = np.asarray(reading_deg, dtype=float)
        joint = reading.copy()
        for _ in range(6):  # the error's slope is ~1e-2 at most: converges at once
            joint = reading - self.encoder_error_deg(joint)
        return joint

    def backlash_lag_deg(self, last_direction: np.ndarray) -> np.ndarray:
        """What the joints lag behind the motors, given the sign of each joint's last move."""
        return -0.5 * np.asarray(self.backlash_deg) * np.sign(last_direction)

    def deflection_deg(self, geometry: Geometry, joint_deg: np.ndarray) -> np.ndarray:
        """(N, 3) what the weights bend each drive's joint by (B: 0), at the rigid poses ``joint_deg``."""
        joint = np.atleast_2d(np.asarray(joint_deg, dtype=float))
        if self.shoulder_compliance_deg_per_nm == 0.0 and self.elbow_compliance_deg_per_nm == 0.0:
            return np.zeros_like(joint)
        rigid = vector_loop.solve(geometry, *joint.T)
        wrist = rigid.wrist_plane.real
        elbow = (rigid.wrist_plane - geometry["upper_arm_mm"] * rigid.directions["upper_arm"]).real
        tool = np.hypot(rigid.tool[:, 0], rigid.tool[:, 1])
        shoulder = geometry["shoulder_forward_mm"]
        effector = EFFECTOR_KG + self.payload_kg
        # Moments of the weights about each axis (N m): horizontal lever arms in metres.
        about_shoulder = GRAVITY * 1e-3 * (LOWER_ARM_KG * (elbow - shoulder) / 2
                                           + UPPER_ARM_KG * ((elbow + wrist) / 2 - shoulder)
                                           + effector * (tool - shoulder))
        about_elbow = GRAVITY * 1e-3 * (UPPER_ARM_KG * (wrist - elbow) / 2 + effector * (tool - elbow))
        out = np.zeros_like(joint)
        out[:, 1] = DROOP_SIGN[1] * self.shoulder_compliance_deg_per_nm * about_shoulder
        out[:, 2] = DROOP_SIGN[2] * self.elbow_compliance_deg_per_nm * about_elbow
        return out

    def tool_points(self, geometry: Geometry, joint_deg: np.ndarray) -> np.ndarray:
        """(N, 3) where the tool really is (mm, robot frame) with the joints at ``joint_deg``: the
        mechanism bent by the weights, on a tilted base."""
        joint = np.atleast_2d(np.asarray(joint_deg, dtype=float))
        points = vector_loop.tool_point(geometry, *(joint + self.deflection_deg(geometry, joint)).T)
        return points @ _rotation(self.base_tilt_deg).T

    def tool_frames(self, geometry: Geometry, joint_deg: np.ndarray) -> np.ndarray:
        """(N, 4, 4) the effector's frame at the tool point (mm, robot frame): x ahead along the
        effector, its tilt out of level included, y to its left, on the tilted base. What a part
        fixed to the suction cup (a camera's marker) moves with."""
        joint = np.atleast_2d(np.asarray(joint_deg, dtype=float))
        solution = vector_loop.solve(geometry, *(joint + self.deflection_deg(geometry, joint)).T)
        heading = np.arctan2(solution.tool[:, 1], solution.tool[:, 0])
        tilt = np.radians(solution.effector_tilt_deg)
        ch, sh, ct, st = np.cos(heading), np.sin(heading), np.cos(tilt), np.sin(tilt)
        ahead = np.column_stack([ch * ct, sh * ct, st])  # raised by the tilt
        left = np.column_stack([-sh, ch, np.zeros(len(ch))])
        frames = np.zeros((len(joint), 4, 4))
        frames[:, :3, :3] = _rotation(self.base_tilt_deg) @ np.stack([ahead, left, np.cross(ahead, left)], axis=2)
        frames[:, :3, 3] = solution.tool @ _rotation(self.base_tilt_deg).T
        frames[:, 3, 3] = 1.0
        return frames

    def without(self, *kinds: str) -> UnmodelledErrors:
        """These errors with the ``kinds`` (of ``KINDS``) left out."""
        unknown = sorted(set(kinds) - set(KINDS))
        if unknown:
            raise ValueError(f"unknown unmodelled error(s): {', '.join(unknown)} (known: {', '.join(KINDS)})")
        changes: dict[str, Any] = {}  # values of each field's own type
        for f in fields(self):
            kind = ("encoder" if f.name.startswith("encoder") else "backlash" if f.name.startswith("backlash")
                    else "tilt" if f.name.startswith("base_tilt") else "compliance")
            if kind in kinds:
                changes[f.name] = getattr(NONE, f.name)
        return replace(self, **changes)

    @property
    def any(self) -> bool:
        return self != NONE

    def describe(self) -> str:
        def three(values: tuple[float, ...]) -> str:
            return "/".join(f"{v:.2f}" for v in values)

        return (f"encoders {three(self.encoder_amplitude_deg)} deg once and {three(self.encoder_amplitude2_deg)} "
                f"deg twice per revolution (B/L/R), backlash {three(self.backlash_deg)} deg, compliance "
                f"{self.shoulder_compliance_deg_per_nm:.3f} (shoulder) {self.elbow_compliance_deg_per_nm:.3f} "
                f"(elbow) deg/N m, payload {self.payload_kg:g} kg, base tilt {three(self.base_tilt_deg)} deg (x/y)")


NONE = UnmodelledErrors()


def drawn(seed: int, scale: float = 1.0) -> UnmodelledErrors:
    """A realistic arm's unmodelled errors (see the module's magnitudes), from a seed."""
    rng = np.random.default_rng(10_000 + seed)
    def three(values: np.ndarray) -> tuple[float, float, float]:
        return float(values[0]), float(values[1]), float(values[2])

    def two(values: np.ndarray) -> tuple[float, float]:
        return float(values[0]), float(values[1])

    return UnmodelledErrors(
        encoder_amplitude_deg=three(np.abs(rng.normal(0.2, 0.07, 3)) * scale),
        encoder_phase_deg=three(rng.uniform(0.0, 360.0, 3)),
        encoder_amplitude2_deg=three(np.abs(rng.normal(0.05, 0.02, 3)) * scale),
        encoder_phase2_deg=three(rng.uniform(0.0, 360.0, 3)),
        backlash_deg=three(np.abs(rng.normal(0.15, 0.05, 3)) * scale),
        shoulder_compliance_deg_per_nm=float(abs(rng.normal(0.07, 0.025)) * scale),
        elbow_compliance_deg_per_nm=float(abs(rng.normal(0.2, 0.07)) * scale),
        base_tilt_deg=two(rng.normal(0.0, 0.1, 2) * scale),
    )
