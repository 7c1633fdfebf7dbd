"""Held-out validation: fit on some poses, measure the position error on the others."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.problem import Problem
from swiftpro_calibration.solver import FitOptions, FitResult, fit
from swiftpro_ros.kinematics.corrections import NONE, Corrections
from swiftpro_ros.kinematics.geometry import Geometry


@dataclass(frozen=True)
class Validation:
    folds: int
    rms_before_mm: float  # held-out error of the nominal (firmware) model
    max_before_mm: float
    rms_after_mm: float  # held-out error of the calibrated model
    max_after_mm: float
    unconverged_folds: int = 0  # folds whose refit did not reach its minimum

    def line(self) -> str:
        text = (f"held-out ({self.folds}-fold) position error: before RMS {self.rms_before_mm:.3f} mm, "
                f"max {self.max_before_mm:.3f} mm; after RMS {self.rms_after_mm:.3f} mm, "
                f"max {self.max_after_mm:.3f} mm ({self.rms_before_mm / self.rms_after_mm:.0f}x lower)")
        if self.unconverged_folds:
            text += (f"; {self.unconverged_folds} of {self.folds} folds did not converge: the figure is "
                     f"not to be trusted")
        return text


def held_out_errors(result: FitResult, train: PoseData, test: PoseData, options: FitOptions) -> tuple[np.ndarray, np.ndarray]:
    """Per-pose error norms on ``test``: the nominal model (tracker frame, surfaces and placements fitted
    to it on ``train``) and the calibrated one. A contact's error is its height off its surface."""
    nominal = Problem(train, options.identify_tracker, setups=options.setups, prior=options.prior).initial_estimate()
    test_problem = Problem(test, options.identify_tracker, setups=options.setups, prior=options.prior)
    missing = [name for name in test_problem.setup_names if name not in result.estimate.setup]
    if missing:
        raise CalibrationError(f"too few poses of {missing[0].rsplit('_', 1)[0]} to hold some out: a fold without "
                               "them cannot predict them (record more, or fewer folds)")
    before = test_problem.residuals(nominal)[0][:len(test)]
    after = test_problem.residuals(result.estimate)[0][:len(test)]
    return np.linalg.norm(before, axis=1), np.linalg.norm(after, axis=1)


def cross_validate(data: PoseData, options: FitOptions, folds: int = 5, seed: int = 0,
                   free: list[str] | None = None, start: Geometry | None = None,
                   start_corrections: Corrections = NONE) -> Validation:
    """k-fold: every pose is predicted once by a fit that did not see it. Each fold is a full refit
    to its own minimum; ``start`` (the whole data's solution) only saves its iterations from nominal."""
    if folds < 2:
        raise CalibrationError("cross-validation needs at least 2 folds")
    if len(data) < 2 * folds:
        raise CalibrationError(f"{len(data)} poses are too few for {folds}-fold validation")
    order = np.random.default_rng(seed).permutation(len(data))
    before, after = np.empty(len(data)), np.empty(len(data))
    fold_options = replace(options, analyse=False) if free is None else replace(options, free=tuple(free), analyse=False)
    unconverged = 0
    for k in range(folds):
        test_index = order[k::folds]
        train_index = np.setdiff1d(order, test_index)
        train, test = data.subset(train_index), data.subset(test_index)
        if free is not None:  # a surface or placement this fold never saw is no unknown of its fit
            names = Problem(train, options.identify_tracker, options.terms, options.setups, options.prior).names
            fold_options = replace(fold_options, free=tuple(n for n in free if n in names))
        result = fit(train, fold_options, start=start, start_corrections=start_corrections)
        unconverged += not result.converged
        before[test_index], after[test_index] = held_out_errors(result, train, test, options)
    return Validation(folds, float(np.sqrt(np.mean(before ** 2))), float(before.max()),
                      float(np.sqrt(np.mean(after ** 2))), float(after.max()), unconverged)
