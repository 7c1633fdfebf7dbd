"""The calibration report (text) and the calibration file the driver loads (YAML, written atomically)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from swiftpro_calibration.accuracy import Accuracy
from swiftpro_calibration.camera_views import CAMERA_NAMES, FRAME_NAMES, FRAME_UNSEEN, camera_document, camera_lines
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.problem import prior_alone_std, rotation_to_vector
from swiftpro_calibration.setups import unseen_lines
from swiftpro_calibration.solver import FitResult
from swiftpro_calibration.terms import TermChoice
from swiftpro_calibration.validation import Validation
from swiftpro_ros.files import write_atomic
from swiftpro_ros.kinematics import plausibility
from swiftpro_ros.kinematics.corrections import TERMS
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.geometry import NAMES


def validation_fields(validation: Validation) -> dict:
    """What the calibration file keeps of a validation: not the per-pose errors, nor a 3D figure
    that no pose measured, nor the error of extrapolations there were none of."""
    skipped = {"held_out_mm"} \
        | ({"tool_point_rms_mm", "tool_point_se_mm"} if not validation.tool_point_poses else set()) \
        | ({"extrapolated_rms_mm"} if not validation.extrapolated_share else set())
    return {k: v for k, v in validation.__dict__.items() if k not in skipped}


def report_lines(result: FitResult, validation: Validation | None = None,
                 accuracy: Accuracy | None = None, terms: TermChoice | None = None) -> list[str]:
    lines = [f"calibration of {len(result.residual_norms_after)} poses: {result.iterations} iterations, "
             f"{'converged' if result.converged else 'NOT converged'}, {result.seconds:.2f} s",
             f"RMS position residual: {result.rms_before_mm:.4f} mm before, {result.rms_after_mm:.4f} mm after; "
             f"sigma per coordinate {result.sigma_mm:.4f} mm"]
    if terms is not None:
        lines += terms.lines()
    elif result.terms:
        lines.append(f"non-geometric terms (as asked): {', '.join(result.terms)}")
    if validation is not None:
        lines.append(validation.line())
    if accuracy is not None:
        lines += accuracy.lines()
    lines.append("")
    lines.append(f"{'parameter':26s} {'value':>12s} {'std dev':>10s}")
    for name in result.free:
        lines.append(f"{name:26s} {result.values[name]:12.4f} {result.std[name]:10.4f}")
    lines.append("")
    if result.fixed:
        lines.append("held fixed:")
        lines += [f"  {name}: {why}" for name, why in result.fixed.items()]
    held = held_by_prior(result)
    if held:
        lines.append(f"held near nominal by the prior (the data see them little: known to over {PRIOR_HELD_SHARE:g} "
                     "of what the prior alone knows):")
        lines += [f"  {name}: std {result.std[name]:.3g}, the prior alone {prior:.3g}" for name, prior in held.items()]
    setup_fit = any(name.endswith(("_height_mm", "_yaw_deg")) for name in result.names[len(NAMES):])
    unseen = unseen_lines(result.fixed, held) if setup_fit else []
    if unseen:
        lines.append("what these surfaces and templates cannot see (no external frame), and what would show it:")
        lines += unseen
    if CAMERA_NAMES[0] in result.free and result.covariance is not None:
        lines += camera_lines(result.estimate.setup, result.free, result.covariance)
        frame = [n for n in FRAME_NAMES if n in result.fixed or n in held]
        if frame:
            lines.append("what a camera cannot see (its pose is fitted with the arm's), and what would show it:")
            lines += [f"  {n} ({'held fixed' if n in result.fixed else 'held by the prior'}): {FRAME_UNSEEN[n]}"
                      for n in frame]
    lines.append("")
    assert result.start is not None and result.final is not None  # a fit with its analyses (FitOptions.analyse)
    lines.append("identifiability at the start (nominal geometry, every parameter):")
    lines += ["  " + line for line in result.start.lines()]
    lines.append("identifiability of the estimate at the solution (the data with the prior):")
    lines += ["  " + line for line in result.final.lines()]
    if result.correlations:
        lines.append("correlations above 0.9:")
        lines += [f"  {a} ~ {b}: {rho:+.3f}" for a, b, rho in result.correlations]
    if result.outliers:
        lines.append(f"outlier poses (data rows): {', '.join(str(i + 2) for i in result.outliers)}")
    return lines


PRIOR_HELD_SHARE = 0.5  # a parameter known to over this share of the prior's own std is the prior's


def held_by_prior(result: FitResult) -> dict[str, float]:
    """The free parameters the data barely see, each with what the prior alone knows of it."""
    held = {}
    for name in result.free:
        prior = prior_alone_std(name, result.sigma_mm)
        if prior is not None and result.std[name] > PRIOR_HELD_SHARE * prior:
            held[name] = prior
    return held


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values ** 2)))


# A fit that leaves more than this (RMS of the residuals' norms) has data no measuring setup of this
# arm makes (docs/calibration.md): the readings' 12-bit steps leave 0.1-0.2 mm, a tip switch or a hole
# a few tenths; mm-scale unmodelled errors were fitted to under 0.3 mm. What lies beyond is units,
# columns or frames wrong, or rows mixed up (radians in degree columns: hundreds of mm; a tracker
# 3 deg and 20 mm off its frame: 14 mm).
MAX_RESIDUAL_RMS_MM = 1.0


def check_plausible(result: FitResult, mode: Mode = Mode.NORMAL) -> None:
    """``CalibrationError`` with ``refusal``'s reason when the fit cannot be this arm."""
    reason = refusal(result, mode)
    if reason:
        raise CalibrationError(reason)


def refusal(result: FitResult, mode: Mode = Mode.NORMAL) -> str:
    """Why the fit cannot be this arm (empty: it can): its residual beyond any measuring setup's
    noise, or its geometry out of the arm's tolerances (or its loops unable to close where the
    firmware lets it go): the driver could not use it."""
    if not result.rms_after_mm <= MAX_RESIDUAL_RMS_MM:
        return (f"the fit cannot be this arm, nothing written: it leaves an RMS residual of "
                f"{result.rms_after_mm:.3g} mm (before the fit {result.rms_before_mm:.3g} mm), beyond any measuring "
                f"setup's noise (at most {MAX_RESIDUAL_RMS_MM:g} mm); are the data's units right (degrees, mm), its "
                "columns in their order, the tracker's points in the robot's frame (else --tracker-frame), and each "
                "row's angles and point from the same pose?")
    found = plausibility.problems(result.estimate.geometry, mode, result.estimate.corrections)
    if not found:
        return ""
    # The prior holds what the data do not see near nominal: a parameter this far off is where
    # the data themselves put it, and how firmly says they do.
    name = found[0].split(" = ")[0]
    held = f" (the data put it there to +-{result.std[name]:.2g})" if name in result.std else ""
    return (f"the fit cannot be this arm, nothing written: {found[0]}{held}"
            + (f" (and {len(found) - 1} more)" if len(found) > 1 else "")
            + "; are the data's units right (degrees, mm), and the tracker's points in the robot's frame (else "
            "--tracker-frame)?")


def write_calibration(path: str | Path, result: FitResult, mode: Mode = Mode.NORMAL,
                      validation: Validation | None = None, source: str = "", accuracy: Accuracy | None = None,
                      terms: TermChoice | None = None) -> Path:
    """The calibrated geometry in the driver's geometry format, with the fit's statistics beside it;
    refused (``CalibrationError``, nothing written) when it cannot be this arm."""
    check_plausible(result, mode)
    assert result.final is not None  # a fit with its analyses (FitOptions.analyse)
    document: dict[str, Any] = {
        "mode": int(mode),
        "geometry": result.estimate.geometry.as_dict(),
        # The non-geometric terms the model has (kinematics/corrections.py); the driver applies them.
        "corrections": {name: float(result.estimate.corrections[name]) for t in result.terms for name in TERMS[t]},
        "calibration": {
            "source": source,
            "poses": int(len(result.residual_norms_after)),
            "identified": {name: {"value": result.values[name], "std": result.std[name]} for name in result.free},
            "held_fixed": dict(result.fixed),
            # mostly the prior's (the data see them little): name -> what the prior alone knows (1 sigma)
            "held_by_prior": held_by_prior(result),
            "calibrability_scaled": result.final.calibrability_scaled,
            "rms_before_mm": result.rms_before_mm,
            "rms_after_mm": result.rms_after_mm,
            "sigma_mm": result.sigma_mm,
        },
    }
    if validation is not None:
        document["calibration"]["validation"] = validation_fields(validation)
    if terms is not None:
        document["calibration"]["terms"] = {
            v.term: {"kept": v.kept, "held_out_rms_with_mm": v.with_mm, "held_out_rms_without_mm": v.without_mm,
                     "standard_errors": v.standard_errors} for v in terms.verdicts}
    if accuracy is not None:
        document["calibration"]["predicted_accuracy_mm"] = {
            "recorded_poses_rms": _rms(accuracy.recorded_mm), "workspace_rms": _rms(accuracy.workspace_mm),
            "workspace_max": float(accuracy.workspace_mm.max()),
            "workspace_share_extrapolated": float(np.mean(accuracy.outside)),
            "up_to_rigid_motion": accuracy.rigid_motion_removed}
        # where the held-out figure holds (``kinematics/region.py``): the driver says when a move leaves it
        document["calibration"]["sampled_region"] = accuracy.region.to_dict()
    if result.estimate.setup:  # the surfaces and template placements, in the model's frame
        document["setup"] = {name: float(v) for name, v in result.estimate.setup.items()}
    if CAMERA_NAMES[0] in result.free and result.covariance is not None:
        document["camera"] = camera_document(result.estimate.setup, result.free, result.covariance)
    if "tracker_x_mm" in result.names:
        document["tracker_frame"] = {
            "translation_mm": [float(v) for v in result.estimate.tracker_translation_mm],
            "rotation_vector_deg": [float(v) for v in np.degrees(rotation_to_vector(result.estimate.tracker_rotation))],
        }
    header = "# Calibrated geometry of a uArm Swift Pro (swiftpro_calibrate fit); units in the names.\n"
    return write_atomic(path, header + yaml.safe_dump(document, sort_keys=False))
