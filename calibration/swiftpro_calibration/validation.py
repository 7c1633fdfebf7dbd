"""Held-out validation: fit on some poses, measure the position error on the others.

On small data sets one partition into folds is itself a noisy draw: which poses happen to be held
out together moves the figure by tens of percent. So the k-fold is repeated on fresh partitions
until about ``HELD_OUT_PREDICTIONS`` predictions were made (at most ``MAX_REPEATS`` times), and each
pose's squared error is the mean over its repeats.

The figure is of the sampled region (``region.SampledRegion``): a held-out prediction counts where
the pose lies in the region of its fold's poses; the report says how many lay beyond it and their
error. What a calibration does beyond the whole data's region no held-out pose can show (every one
lies where the data are), and on few poses that is most of the error on new poses: on 40 poses of
the simulated arm the arm angles' unreached extremes held errors 2-10x the rest. Measured on
40-pose data sets (153 arms near and far from nominal, benchmarks/bench_calibration.py): the figure
within 25 % of the true error on new poses in the sampled region on 96-97 % of them (sd 9-10 %,
worst 40 %; 23 % on the benchmark's own nine); against the error on all new poses, extrapolations
included, on 78-86 % (worst 73 %). So the report says how much of the workspace lies outside the
region (``accuracy``): there the calibration is not to be trusted.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.problem import Problem
from swiftpro_calibration.solver import FitOptions, FitResult, fit
from swiftpro_ros.kinematics.corrections import NONE, Corrections
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.kinematics.region import SampledRegion

HELD_OUT_PREDICTIONS = 1000
MAX_REPEATS = 5
SMALL_DATA_POSES = 1000  # below this, 10 folds by default (each fit then sees 90 % of the poses), else 5
# Below this many poses the figure was within about 10 % (one sd; 25 % on 96 % of arms) of this fit's own error
# in the sampled region on the simulated arms (benchmarks/bench_calibration.py); from 300 poses up
# within a few percent.
TRUSTED_FIGURE_POSES = 300


def default_folds(poses: int) -> int:
    """k when the user did not choose: 10 on small data sets, 5 where refits cost time."""
    return 10 if poses < SMALL_DATA_POSES else 5


def repeats_for(poses: int) -> int:
    """How often the k-fold is repeated on fresh partitions of ``poses`` poses."""
    return int(min(MAX_REPEATS, max(1, -(-HELD_OUT_PREDICTIONS // max(poses, 1)))))


@dataclass(frozen=True)
class Validation:
    folds: int
    rms_before_mm: float  # held-out error of the nominal (firmware) model, of the poses in the figure below
    max_before_mm: float
    rms_after_mm: float  # held-out error of the calibrated model, in the sampled region of each fold's poses
    max_after_mm: float
    unconverged_folds: int = 0  # folds whose refit did not reach its minimum (over all repeats)
    repeats: int = 1  # partitions into folds, each a full k-fold
    rms_after_se_mm: float = 0.0  # standard error of rms_after_mm, from the spread of the poses' errors
    poses: int = 0  # poses validated (0: not said)
    # per pose, its held-out error (RMS over the partitions where it lay in its fold's sampled region;
    # NaN: it never did); not in the file
    held_out_mm: tuple[float, ...] = ()
    # Of the poses that measure the whole tool point (tracker points, holes): the tool's error in 3D.
    # A contact's error is its height alone, so where contacts are in the data the figure above
    # mixes heights with distances; this one is what to expect of the tool. NaN: no such poses.
    tool_point_rms_mm: float = float("nan")
    tool_point_se_mm: float = 0.0
    tool_point_poses: int = 0
    contacts: int = 0  # poses whose error is a height (contacts)
    # Held-out predictions beyond their fold's sampled region (extrapolations): their share of all
    # predictions and their RMS error (NaN: none); not in the figure above.
    extrapolated_share: float = 0.0
    extrapolated_rms_mm: float = float("nan")
    tracker_points: bool = True  # every pose a tracker point: what the small-data sentence was measured on

    def line(self) -> str:
        runs = f"{self.folds}-fold" + (f", {self.repeats} partitions" if self.repeats > 1 else "")
        text = (f"held-out ({runs}) position error: before RMS {self.rms_before_mm:.3f} mm, "
                f"max {self.max_before_mm:.3f} mm; after RMS {self.rms_after_mm:.3f} mm "
                f"(+-{self.rms_after_se_mm:.4f}), max {self.max_after_mm:.3f} mm "
                f"({self.rms_before_mm / self.rms_after_mm:.0f}x lower), in the sampled region")
        if self.extrapolated_share:
            text += (f" ({100 * self.extrapolated_share:.3g} % of the held-out predictions lay beyond their fold's "
                     f"sampled region: RMS {self.extrapolated_rms_mm:.3f} mm there, not in the figure)")
        if self.contacts and self.tool_point_poses:
            text += (f"; the tool point in 3D (the {self.tool_point_poses} holes and points; a contact's error is its "
                     f"height alone): RMS {self.tool_point_rms_mm:.3f} mm (+-{self.tool_point_se_mm:.4f})")
        elif self.contacts:
            text += ("; contacts measure heights alone: the tool's horizontal error is in no figure here (seat the "
                     "tip in a template's holes, where the contacts are, to see it)")
        if self.unconverged_folds:
            text += (f"; {self.unconverged_folds} of {self.folds * self.repeats} folds did not converge: the "
                     f"figure is not to be trusted")
        elif 0 < self.poses < TRUSTED_FIGURE_POSES and self.tracker_points:
            text += (f"; from {self.poses} poses the figure is good to about 10 % (25 % on 96 % of simulated arms): "
                     f"{TRUSTED_FIGURE_POSES} poses make it good to a few percent")
        return text


def held_out_errors(result: FitResult, train: PoseData, test: PoseData,
                    options: FitOptions) -> tuple[np.ndarray, np.ndarray]:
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


def cross_validate(data: PoseData, options: FitOptions, folds: int | None = None, seed: int = 0,
                   free: list[str] | None = None, start: Geometry | None = None,
                   start_corrections: Corrections = NONE, repeats: int | None = None) -> Validation:
    """k-fold (``folds`` None: ``default_folds``), repeated ``repeats`` times on fresh partitions
    (None: ``repeats_for``): every pose is predicted once per partition by a fit that did not see it.
    Each fold is a full refit to its own minimum; ``start`` (the whole data's solution) only saves its
    iterations from nominal."""
    folds = default_folds(len(data)) if folds is None else folds
    repeats = repeats_for(len(data)) if repeats is None else repeats
    if folds < 2:
        raise CalibrationError("cross-validation needs at least 2 folds")
    if repeats < 1:
        raise CalibrationError("cross-validation needs at least one partition into folds")
    if len(data) < 2 * folds:
        raise CalibrationError(f"{len(data)} poses are too few for {folds}-fold validation")
    before = np.empty(len(data))
    squares, counted = np.zeros(len(data)), np.zeros(len(data))  # of predictions in their fold's sampled region
    beyond: list[np.ndarray] = []  # squared errors of the predictions beyond it
    fold_options = replace(options, analyse=False) if free is None \
        else replace(options, free=tuple(free), analyse=False)
    unconverged = 0
    rng = np.random.default_rng(seed)
    for _ in range(repeats):
        order = rng.permutation(len(data))
        for k in range(folds):
            test_index = order[k::folds]
            train_index = np.setdiff1d(order, test_index)
            train, test = data.subset(train_index), data.subset(test_index)
            if free is not None:  # a surface or placement this fold never saw is no unknown of its fit
                names = Problem(train, options.identify_tracker, options.terms, options.setups, options.prior).names
                fold_options = replace(fold_options, free=tuple(n for n in free if n in names))
            result = fit(train, fold_options, start=start, start_corrections=start_corrections)
            unconverged += not result.converged
            # The nominal model has nothing fitted but the frame: one partition says what it does.
            held_before, held_after = held_out_errors(result, train, test, options)
            inside = SampledRegion.of(train.angles_deg).contains(test.angles_deg)
            before[test_index] = held_before
            squares[test_index] += np.where(inside, held_after ** 2, 0.0)
            counted[test_index] += inside
            beyond.append(held_after[~inside] ** 2)
    seen = counted > 0
    if not seen.any():
        raise CalibrationError(f"no held-out pose lay in the sampled region of its fold's poses (arm angles within "
                               f"their span and near one of them): {len(data)} poses are too few or too scattered "
                               "to validate")
    after = np.full(len(data), np.nan)
    after[seen] = squares[seen] / counted[seen]
    rms, se = rms_and_se(after[seen])
    whole = (data.is_point | data.is_hole) & seen
    point_rms, point_se = rms_and_se(after[whole]) if whole.any() else (float("nan"), 0.0)
    outside = np.concatenate(beyond)
    share = len(outside) / (len(outside) + counted.sum())
    return Validation(folds, float(np.sqrt(np.mean(before[seen] ** 2))), float(before[seen].max()), rms,
                      float(np.sqrt(after[seen].max())), unconverged_folds=unconverged, repeats=repeats,
                      rms_after_se_mm=se, poses=len(data), held_out_mm=tuple(float(v) for v in np.sqrt(after)),
                      tool_point_rms_mm=point_rms, tool_point_se_mm=point_se, tool_point_poses=int(whole.sum()),
                      contacts=int(data.is_contact.sum()), extrapolated_share=float(share),
                      extrapolated_rms_mm=float(np.sqrt(np.mean(outside))) if len(outside) else float("nan"),
                      tracker_points=bool(data.is_point.all()))


def rms_and_se(squared: np.ndarray) -> tuple[float, float]:
    """The RMS of per-pose squared errors and its standard error (the mean's, std / sqrt(n); the RMS
    has half its relative share)."""
    rms = float(np.sqrt(np.mean(squared)))
    if rms == 0 or len(squared) < 2:
        return rms, 0.0
    return rms, float(np.std(squared, ddof=1) / np.sqrt(len(squared)) / (2.0 * rms))
