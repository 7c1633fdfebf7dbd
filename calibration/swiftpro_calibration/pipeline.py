"""The one calibration pipeline: fit, validate, check, plot, write. The command line and the
calibration node both run ``calibrate``, so a file means the same whichever wrote it."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from swiftpro_calibration.accuracy import Accuracy, predicted_accuracy
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.report import check_plausible, write_calibration
from swiftpro_calibration.solver import FitOptions, FitResult, fit
from swiftpro_calibration.validation import Validation, cross_validate
from swiftpro_ros.kinematics.firmware import Mode

Progress = Callable[[str], None]


@dataclass(frozen=True)
class Calibration:
    result: FitResult
    validation: Validation | None
    accuracy: Accuracy  # predicted from the parameters' covariance, over the workspace
    path: Path  # the calibration file written
    plots: list[Path]


def calibrate(data: PoseData, options: FitOptions, out: str | Path, mode: Mode = Mode.NORMAL, folds: int = 5,
              plots_dir: str | Path | None = None, source: str = "", progress: Progress | None = None) -> Calibration:
    """Fit, refuse a geometry no arm can be (``CalibrationError``, nothing written), validate on
    ``folds`` held-out folds (0: none; skipped when there are too few poses), predict the accuracy
    over the workspace, draw the figures, write the file atomically."""
    say = progress or (lambda _line: None)
    result = fit(data, options, progress=progress)
    check_plausible(result, mode)  # before anything else: nothing to validate or write
    validation = None
    if folds and len(data) >= 2 * folds:
        say(f"validating: {folds}-fold cross-validation")
        validation = cross_validate(data, options, folds, free=result.free, start=result.estimate.geometry)
    accuracy = predicted_accuracy(result, data.angles_deg)
    plots: list[Path] = []
    if plots_dir:
        from swiftpro_calibration.plots import accuracy_plot, parameter_plot, residual_plot

        folder = Path(plots_dir)
        plots = [residual_plot(result, folder / "residuals.png"), parameter_plot(result, folder / "parameters.png"),
                 accuracy_plot(accuracy, data.angles_deg, folder / "accuracy.png")]
    path = write_calibration(out, result, mode, validation, source=source, accuracy=accuracy)
    return Calibration(result, validation, accuracy, path, plots)
