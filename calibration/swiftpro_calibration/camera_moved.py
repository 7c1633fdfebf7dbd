"""Whether the camera stood still through its views: a camera knocked between two views sees every
later view from elsewhere, and one camera pose fitted to both parts takes the arm's error for it.

The views in the order they were taken (their pictures' times) are split at every view in turn;
each side gets a small rigid move of the camera of its own (six unknowns), linearised at the fit,
and the split that explains most of the views' residual is tested against what the residual
itself says is noise (an F test, the 6 unknowns of the move against the residual's degrees of
freedom, at a false-alarm rate shared out over all the splits). The residual's own scale, not the
detections' stated noise, is the yardstick: it holds the arm's unmodelled error, which plans in
random order spread over both sides alike, where a move puts a step at one view.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from swiftpro_calibration.camera_views import MIN_VIEWS
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.problem import Estimate, Problem, skew
from swiftpro_calibration.solver import FitOptions, FitResult

FALSE_ALARM = 1e-3  # the chance an unmoved camera's views are refused, over all the splits together
SIDE_VIEWS = MIN_VIEWS  # the fewest views on each side of a split: a camera pose of their own


@dataclass(frozen=True)
class CameraShift:
    """The likeliest move: after view ``after`` of ``views`` (in time order), ``mm`` and ``deg`` (the
    camera's frame), its F ``statistic`` and the test's ``threshold`` (beyond it: moved)."""

    after: int
    views: int
    mm: np.ndarray
    deg: np.ndarray
    statistic: float
    threshold: float

    @property
    def moved(self) -> bool:
        return self.statistic > self.threshold

    def line(self) -> str:
        return (f"the camera moved between views {self.after} and {self.after + 1} (of {self.views}, in the order "
                f"taken): the views after see the arm from {np.linalg.norm(self.mm):.2f} mm and "
                f"{np.linalg.norm(self.deg):.3f} deg away (F {self.statistic:.1f} against {self.threshold:.1f}); "
                "fix the camera and take the views again")


def camera_shift(problem: Problem, estimate: Estimate, order: np.ndarray, free: int) -> CameraShift | None:
    """The test at the fit ``estimate`` of ``problem``, its views taken in ``order`` (indices into
    them); ``free``: the fit's free unknowns (the residual's degrees of freedom are the
    measurements less those). None: too few views to split."""
    assert problem.setup is not None and problem.setup.view_model is not None  # views are setups
    views = problem.setup.views
    n = len(views)
    if n < 2 * SIDE_VIEWS:
        return None
    residual, _ = problem.residuals(estimate)
    model = problem.setup.view_model
    r = residual[views][order]  # (n, 3) whitened
    seen = model.measured[order]
    whitening = model.whitening[order]
    # A small move of the camera, (dt, dw) in its own frame, moves a point it sees at m by
    # -(dt + dw x m) = -dt + m x dw: the derivative of the whitened residual is W [-I, [m]x].
    design = np.concatenate([-np.broadcast_to(np.eye(3), (n, 3, 3)), skew(seen)], axis=2)
    jac = whitening @ design  # (n, 3, 6)
    information = np.cumsum(np.einsum("nki,nkj->nij", jac, jac), axis=0)
    gradient = np.cumsum(np.einsum("nki,nk->ni", jac, r), axis=0)
    total = float(np.sum(r ** 2))
    dof = 3 * n - 6 - free
    if dof <= 0:
        return None
    best: tuple[float, int, np.ndarray] | None = None
    splits = range(SIDE_VIEWS, n - SIDE_VIEWS + 1)
    for k in splits:
        before = np.linalg.solve(information[k - 1], gradient[k - 1])
        after = np.linalg.solve(information[-1] - information[k - 1], gradient[-1] - gradient[k - 1])
        explained = float(gradient[k - 1] @ before + (gradient[-1] - gradient[k - 1]) @ after)
        statistic = (explained / 6.0) / max((total - explained) / dof, 1e-300)
        # Ties go to the earlier view: the same split on every machine.
        if best is None or statistic > best[0] * (1.0 + 1e-9):
            best = (statistic, k, before - after)
    assert best is not None  # at least one split
    statistic, k, step = best
    threshold = float(stats.f.isf(FALSE_ALARM / len(splits), 6, dof))
    return CameraShift(k, n, step[:3], np.degrees(step[3:]), statistic, threshold)


def camera_shift_of(data: PoseData, options: FitOptions, result: FitResult) -> CameraShift | None:
    """The test at a fit of timed views (``fit`` with ``options``); None: no times, or too few views."""
    order = data.view_order
    if order is None:
        return None
    problem = Problem(data, options.identify_tracker, result.terms, options.setups, options.prior)
    return camera_shift(problem, result.estimate, order, len(result.free))


def check_camera_still(data: PoseData, options: FitOptions, result: FitResult) -> str:
    """For data with a camera's views: ``CalibrationError`` (one line) if the camera moved between
    them, else what the report says of the test; '' without views."""
    if not data.is_view.any():
        return ""
    if data.view_order is None:
        return ("camera still: not tested, the views have no picture times (view_stamp_s): a camera that moved "
                "between views would go unseen")
    shift = camera_shift_of(data, options, result)
    if shift is None:
        return f"camera still: not tested, {data.is_view.sum()} views are too few to split"
    if shift.moved:
        raise CalibrationError(shift.line())
    return (f"camera still through its {shift.views} views: the likeliest move (after view {shift.after}, "
            f"{np.linalg.norm(shift.mm):.2f} mm, {np.linalg.norm(shift.deg):.3f} deg) is noise "
            f"(F {shift.statistic:.1f}, a move beyond {shift.threshold:.1f})")
