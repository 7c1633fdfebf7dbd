"""The model the driver trusts: the firmware's nominal kinematics, or a calibrated geometry."""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import yaml

from swiftpro_ros.errors import GeometryFileError, RegionError, UnreachableError
from swiftpro_ros.kinematics import firmware, plausibility, vector_loop
from swiftpro_ros.kinematics.corrections import NONE, Corrections
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.kinematics.region import SampledRegion


class ArmModel:
    """Maps drive angles to the tool point and targets to what the firmware must be sent.

    Without calibration it is the firmware's model (sent = target). With a calibrated geometry it
    solves that geometry for the drive angles that truly reach the target, and sends the firmware
    the point whose firmware IK gives exactly those angles. The calibration's non-geometric
    corrections act on both ways: reported angles are encoder readings (the true joints are the
    readings corrected), and a target's joints become the readings they would give; which command
    gives those readings is the driver's to learn (``driver/stepping.py``).
    """

    def __init__(self, mode: Mode = Mode.NORMAL, calibration: Geometry | None = None,
                 calibration_file: str | None = None, kinematics: ModuleType = firmware,
                 corrections: Corrections = NONE, region: SampledRegion | None = None) -> None:
        self.mode = Mode(mode)
        self.calibration = calibration
        self.corrections = corrections
        # Where the calibration's poses sampled the arm (its file's ``sampled_region``; None: not said)
        self.region = region
        self.calibration_file = calibration_file
        # The firmware generation's own kinematics (kinematics.firmware: 3.x; firmware_v4: 4.x):
        # what its reports mean and where its targets go. The driver sets it from P2203.
        self.kinematics = kinematics

    @classmethod
    def from_file(cls, mode: Mode, calibration_file: str | Path | None) -> ArmModel:
        """The firmware model (no file), or the calibration in the file; ``GeometryFileError`` for a
        file that cannot be this arm (out of its tolerances, or unable to close its loops where the
        firmware lets the arm go): no move could use it."""
        if not calibration_file:
            return cls(mode)
        geometry = Geometry.load(calibration_file)
        corrections = Corrections.load(calibration_file)
        found = plausibility.problems(geometry, mode, corrections)
        if found:
            more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
            raise GeometryFileError(f"{calibration_file} cannot be this arm's calibration: {found[0]}{more}")
        return cls(mode, geometry, str(calibration_file), corrections=corrections, region=_region_in(calibration_file))

    @property
    def calibrated(self) -> bool:
        return self.calibration is not None

    @property
    def geometry(self) -> Geometry:
        """The geometry for joint states and the URDF."""
        return self.calibration if self.calibration is not None else Geometry.nominal(self.mode)

    def joint_angles(self, base_deg: float, left_deg: float, right_deg: float) -> np.ndarray:
        """The true drive joints (B, L, R), degrees, for reported (encoder) angles."""
        return self.corrections.joints(np.array([base_deg, left_deg, right_deg], dtype=float))

    def tool_point(self, base_deg: float, left_deg: float, right_deg: float) -> np.ndarray:
        if self.calibration is None:
            return np.array(self.kinematics.fk(base_deg, left_deg, right_deg, self.mode), dtype=float).ravel()
        base, left, right = self.joint_angles(base_deg, left_deg, right_deg)
        return self.corrections.deform(vector_loop.tool_point(self.calibration, base, left, right,
                                                             toggle_slack_mm=vector_loop.TOGGLE_SLACK_MM))[0]

    def firmware_target(self, x: float, y: float, z: float,
                        command_for: Callable[[np.ndarray], np.ndarray] | None = None,
                        point_rules: bool = True) -> np.ndarray:
        """The point to send in G0 so that the tool lands at (x, y, z); raises for unreachable targets.

        With a calibration: the readings that put the tool there by the calibrated model, and
        ``command_for`` (a ``SteppingRelation``'s) the command that gives those readings; None: the
        readings themselves (the firmware's position is the encoders' reading after it reads them).
        ``point_rules``: the firmware's rules for the point sent too (False: the target's and the
        joints' alone, a first check before the stepping relation says what will be sent)."""
        kin = self.kinematics
        if not np.all(np.isfinite([x, y, z])):
            raise UnreachableError(f"target ({x}, {y}, {z}) mm is not a number: give finite coordinates")
        code = int(kin.reach(x, y, z, self.mode))
        if code != firmware.Reach.OK:
            raise UnreachableError(f"target ({x:.2f}, {y:.2f}, {z:.2f}) mm is unreachable: {kin.describe(code)}")
        if self.calibration is None:
            return np.array([x, y, z], dtype=float)
        readings = self.readings_for(x, y, z)
        angles = readings if command_for is None else command_for(readings)
        rule = int(kin.joint_reach(*angles))
        if rule != firmware.Reach.OK:
            raise UnreachableError(f"target ({x:.2f}, {y:.2f}, {z:.2f}) mm needs drive angles "
                                   f"{np.round(angles, 2).tolist()} deg: {kin.describe(rule)}")
        sent = np.array(kin.fk(*angles, self.mode), dtype=float).ravel()
        # The firmware checks the point it is sent, not the tool's: its Cartesian rules (3.x: the
        # minimum radius, the endstops) can refuse it (E22) where the target itself passed them.
        rule = int(kin.reach(*sent, self.mode)) if point_rules else firmware.Reach.OK
        if rule != firmware.Reach.OK:
            raise UnreachableError(f"target ({x:.2f}, {y:.2f}, {z:.2f}) mm needs drive angles "
                                   f"{np.round(angles, 2).tolist()} deg, the firmware's point "
                                   f"({sent[0]:.2f}, {sent[1]:.2f}, {sent[2]:.2f}) mm: {kin.describe(rule)}")
        return sent

    def readings_for(self, x: float, y: float, z: float) -> np.ndarray:
        """The encoder readings (B, L, R), degrees, with the tool at (x, y, z) by the calibrated model
        (by the firmware's without a calibration)."""
        if self.calibration is None:
            return np.array(self.kinematics.ik(x, y, z, self.mode), dtype=float).ravel()
        rigid = self.corrections.undeform(np.array([[x, y, z]], dtype=float))
        return self.corrections.readings(vector_loop.drive_angles_for(self.calibration, rigid, mode=self.mode)[0])

    def outside_sampled_region(self, x: float, y: float, z: float) -> bool:
        """Whether the tool at (x, y, z) puts the arm outside the region its calibration's poses
        sampled, where the calibration's held-out figure does not hold (False without a calibration
        or a region in its file). Ask of a target ``firmware_target`` accepted."""
        if self.calibration is None or self.region is None:
            return False
        return not bool(self.region.contains(self.readings_for(x, y, z))[0])


def _region_in(calibration_file: str | Path) -> SampledRegion | None:
    """The file's ``calibration: sampled_region:`` (None: an older file without one)."""
    try:
        document = yaml.safe_load(Path(calibration_file).read_text())
        values = document["calibration"]["sampled_region"]
    except (OSError, yaml.YAMLError, TypeError, KeyError):
        return None  # the geometry and corrections were read from it already: their errors were said
    try:
        return SampledRegion.from_dict(values)
    except RegionError as error:
        raise GeometryFileError(f"{calibration_file}: {error}") from None
