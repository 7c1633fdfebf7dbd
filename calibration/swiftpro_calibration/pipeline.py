"""The one calibration pipeline: fit, validate, check, plot, write. The command line and the
calibration node both run ``calibrate``, so a file means the same whichever wrote it."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from swiftpro_calibration.accuracy import Accuracy, predicted_accuracy
from swiftpro_calibration.camera_moved import check_camera_still
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.problem import Estimate, Problem
from swiftpro_calibration.report import check_plausible, report_lines, write_calibration
from swiftpro_calibration.solver import FitOptions, FitResult, FitStage, fit
from swiftpro_calibration.terms import TermChoice, select_terms, start_of
from swiftpro_calibration.validation import Validation, cross_validate, default_folds
from swiftpro_ros.kinematics.firmware import Mode

Progress = Callable[[str], None]


def fit_choosing_terms(data: PoseData, options: FitOptions, terms: tuple[str, ...] | None,
                       progress: Progress | None = None) -> tuple[FitResult, TermChoice | None]:
    """The fit, with the terms chosen by held-out error (``terms`` None) or exactly ``terms``."""
    if terms is not None:
        return fit(data, replace(options, terms=tuple(terms)), progress=progress), None
    choice, full = select_terms(data, options, progress=progress)
    options = replace(options, terms=choice.chosen)
    if set(choice.chosen) == set(full.terms):
        return full, choice  # every term kept: the full fit is the fit
    # What the full fit made of the parameters, with terms it had and this fit has not, is no start
    # for this one: from where the full fit started (the geometry alone, briefly), with the chosen
    # terms' values.
    result = fit(data, options, start=choice.start, start_corrections=start_of(full, choice.chosen), progress=progress)
    # One fit in runs: "before" is the nominal model's, the cost both runs'.
    stages = (FitStage("every candidate term", full.names, full.history),
              FitStage("the chosen terms", result.names, result.history))
    return replace(result, rms_before_mm=full.rms_before_mm, residual_norms_before=full.residual_norms_before,
                   iterations=full.iterations + result.iterations, seconds=full.seconds + result.seconds,
                   start=full.start, stages=stages), choice


@dataclass(frozen=True)
class Calibration:
    result: FitResult
    validation: Validation | None
    accuracy: Accuracy  # predicted from the parameters' covariance, over the workspace
    path: Path  # the calibration file written
    plots: list[Path]
    terms: TermChoice | None = None  # how the non-geometric terms were chosen (None: as asked)
    covered: str = ""  # for contact and hole data: the volume the data cover, where the calibration holds
    camera_still: str = ""  # for a camera's views: whether the camera stood still through them (``camera_moved``)

    def report(self) -> list[str]:
        lines = report_lines(self.result, self.validation, self.accuracy, self.terms)
        extra = [line for line in (self.covered, self.camera_still) if line]
        return lines[:2] + extra + lines[2:]


RADIUS_BAND_MM = 50.0  # the held-out error of contact and hole data is said per band of this width
# Holes that reach this close to the data's edges (heading, radius) measured the horizontal error
# over the whole covered volume.
SPAN_MARGIN_DEG = 5.0
SPAN_MARGIN_MM = 10.0


# A hole's held-out error is relative to its placement, fitted to the other holes of it: errors
# smooth over a placement are taken up by where it is fitted. With a 12 x 12 template (88 mm) in two
# corners of a 400 mm volume the 3D figure was 0.4-0.7 of the true error where the holes were, with a
# baseplate under the reach 0.75-1.1 (benchmarks/bench_tracker_free.py).
SMALL_PLACEMENT_SHARE = 0.5  # a largest placement spanning less than this share of the data is small


def placement_extent(data: PoseData, tool: np.ndarray) -> str:
    """A warning when every template placement spans a small part of the data (empty otherwise, and
    with tracker points, whose own held-out error needs no placement)."""
    holes = data.is_hole
    if not holes.any() or data.is_point.any():
        return ""

    def extent(xy: np.ndarray) -> float:
        return float(np.hypot(*(xy.max(axis=0) - xy.min(axis=0))))
    assert data.grid_mm is not None  # there are holes
    templates = np.array(data.template, dtype=object)
    largest = max(extent(data.grid_mm[holes & (templates == name)]) for name in set(templates[holes]))
    whole = extent(tool[:, :2])
    if largest >= SMALL_PLACEMENT_SHARE * whole:
        return ""
    return (f"; the largest template placement spans {largest:.0f} mm of the {whole:.0f} mm the data span: errors "
            "smooth over a placement are taken up by where it is fitted, so the holes' 3D figure can be half the "
            "true error; a template under the whole reach gives one to trust")


def covered_volume(result: FitResult, data: PoseData, validation: Validation | None = None) -> str:
    """Where contact and hole data were taken (the model's frame): heights and radii, the volume the
    calibration is for; outside it the model extrapolates from a slab of poses. With a validation,
    the held-out error per surface and per band of radius: where in that volume it holds."""
    if not data.has_setups:
        return ""
    tool, _ = Problem(PoseData(data.angles_deg, np.zeros_like(data.angles_deg))).predict(
        Estimate(result.estimate.geometry, corrections=result.estimate.corrections))
    radius = np.hypot(tool[:, 0], tool[:, 1])
    heading = np.degrees(np.arctan2(tool[:, 1], tool[:, 0]))
    text = (f"the data cover heights {tool[:, 2].min():.0f}..{tool[:, 2].max():.0f} mm, radii {radius.min():.0f}.."
            f"{radius.max():.0f} mm and headings {heading.min():.0f}..{heading.max():.0f} deg (model frame): the "
            "calibration is for that volume; above or beyond it the model extrapolates from a slab of poses, and the "
            "predicted uncertainty over the workspace does not say so")
    whole = data.is_hole | data.is_point | data.is_view
    if whole.any() and not whole.all():
        # Contacts see heights alone: where no hole was seated the horizontal error went unmeasured
        # (on the simulated arms it was 3x the holes' figure there).
        short = max(heading[whole].min() - heading.min(), heading.max() - heading[whole].max()) > SPAN_MARGIN_DEG \
            or max(radius[whole].min() - radius.min(), radius.max() - radius[whole].max()) > SPAN_MARGIN_MM
        text += (f"; the tool's horizontal error was measured (holes, points, views) within headings "
                 f"{heading[whole].min():.0f}..{heading[whole].max():.0f} deg and radii "
                 f"{radius[whole].min():.0f}..{radius[whole].max():.0f} mm"
                 + (" only: elsewhere only heights were" if short else ""))
    text += placement_extent(data, tool)
    if validation is None or len(validation.held_out_mm) != len(data):
        return text
    held = np.array(validation.held_out_mm)

    def rms(mask: np.ndarray) -> str:
        mask = mask & np.isfinite(held)  # a pose never held out in its fold's sampled region has no figure
        return f"{np.sqrt(np.mean(held[mask] ** 2)):.3f} mm ({int(mask.sum())})" if mask.any() else "no figure (0)"

    surfaces = np.array(data.surface, dtype=object)
    names = sorted({str(n) for n in surfaces if n})
    parts = [f"on {name} " + rms(surfaces == name) for name in names]
    if data.is_point.any():
        parts.append("tracker points " + rms(data.is_point))
    if data.is_view.any():
        parts.append("camera views " + rms(data.is_view))
    edges = np.arange(np.floor(radius.min() / RADIUS_BAND_MM),
                      np.ceil(radius.max() / RADIUS_BAND_MM) + 1) * RADIUS_BAND_MM
    within = [(low, high, (radius >= low) & (radius < high)) for low, high in zip(edges[:-1], edges[1:])]
    bands = [f"{low:.0f}..{high:.0f} mm " + rms(mask) for low, high, mask in within if mask.any()]
    return (text + "\n  held-out error (a contact's height, a hole's distance, a view's across the line of sight; "
            "poses in brackets) by surface: "
            + ", ".join(parts) + "; by radius: " + ", ".join(bands))


def calibrate(data: PoseData, options: FitOptions, out: str | Path, mode: Mode = Mode.NORMAL, folds: int | None = None,
              plots_dir: str | Path | None = None, source: str = "", progress: Progress | None = None,
              terms: tuple[str, ...] | None = None) -> Calibration:
    """Choose the non-geometric terms by held-out error (``terms`` None; else exactly those), fit,
    refuse a geometry no arm can be (``CalibrationError``, nothing written), validate on ``folds``
    held-out folds (None: ``default_folds``; 0: none; skipped when there are too few poses), repeated on
    small data sets (``validation.repeats_for``), predict the accuracy over the
    workspace, draw the figures, write the file atomically."""
    say = progress or (lambda _line: None)
    result, choice = fit_choosing_terms(data, options, terms, progress)
    if choice is not None:
        say(choice.lines()[0])
    options = replace(options, terms=result.terms)
    check_plausible(result, mode)  # before anything else: nothing to validate or write
    still = check_camera_still(data, options, result)  # likewise: a moved camera's fit is no calibration
    validation = None
    folds = default_folds(len(data)) if folds is None else folds
    if folds and len(data) >= 2 * folds:
        say(f"validating: {folds}-fold cross-validation")
        # Each fold refits the chosen model (terms, free set) from the whole data's solution, to
        # its own minimum. Making the choices again per fold was tried: on 40 poses the folds'
        # 32-pose choices were worse than the whole data's, and the figure 2-5x too high.
        try:
            validation = cross_validate(data, options, folds, free=result.free, start=result.estimate.geometry,
                                        start_corrections=result.estimate.corrections)
        except CalibrationError as error:  # the fit stands; only its verdict cannot be had
            say(f"no {folds}-fold validation: {error}")
    # Points from a tracker fix the frame; contacts and holes alone do not (nor does the prior, really).
    accuracy = predicted_accuracy(result, data.angles_deg, rigid_motion_removed=not data.is_point.any())
    plots: list[Path] = []
    if plots_dir:
        from swiftpro_calibration.plots import accuracy_plot, parameter_plot, residual_plot

        folder = Path(plots_dir)
        held_out = validation.rms_after_mm if validation is not None else None
        plots = [residual_plot(result, folder / "residuals.png"),
                 parameter_plot(result, folder / "parameters.png", mode),
                 accuracy_plot(accuracy, data.angles_deg, folder / "accuracy.png", held_out)]
    path = write_calibration(out, result, mode, validation, source=source, accuracy=accuracy, terms=choice)
    return Calibration(result, validation, accuracy, path, plots, choice, covered_volume(result, data, validation),
                       still)
