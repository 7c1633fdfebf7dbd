"""Gauss-Newton identification (thesis ch. 6) with chord corrections, a Levenberg-Marquardt
fallback, robust weights, and the statistics that say how far to trust the result.

Per iteration the cost is linear in the number of poses: the per-pose dependent angles are
eliminated inside the model (closed-form dyads, implicit derivatives through them), so only the
small normal matrix over the parameters is formed.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from swiftpro_calibration.camera_views import FRAME_NAMES
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.identifiability import MAX_CALIBRABILITY, Identifiability, analyze
from swiftpro_calibration.problem import Estimate, Jacobian, Problem, blocks_in_parallel
from swiftpro_calibration.setups import Setups
from swiftpro_ros.kinematics.corrections import NONE, Corrections
from swiftpro_ros.kinematics.geometry import Geometry

Progress = Callable[[str], None]


@dataclass(frozen=True)
class FitOptions:
    identify_tracker: bool = False
    robust: bool = False  # soft-L1 weights on each pose's residual
    robust_scale_mm: float = 0.1  # residual size where soft-L1 starts to discount a pose
    max_iterations: int = 50
    max_calibrability: float = MAX_CALIBRABILITY
    fixed: tuple[str, ...] = ()  # parameters the user holds fixed on purpose
    free: tuple[str, ...] | None = None  # identify exactly these (skips the automatic choice)
    # Non-geometric terms to identify besides the geometry (``kinematics.corrections.TERMS``); the
    # pipeline chooses them by held-out error (``terms.select_terms``).
    terms: tuple[str, ...] = ()
    # The identifiability analyses at the start and at the solution (a QR of the Jacobian each);
    # a refit whose free set is given already (a validation fold) has no use for them.
    analyse: bool = True
    # What a tracker-free data set's surfaces and templates are known to be (``setups.py``).
    setups: Setups | None = None
    # The weak prior toward nominal (``problem.PRIOR_SIGMA``) that holds what the data do not see;
    # False only for studies of the data's own information (no fit is well posed without it).
    prior: bool = True


@dataclass
class FitResult:
    estimate: Estimate
    names: tuple[str, ...]  # every unknown of the problem
    free: list[str]
    fixed: dict[str, str]  # name -> why it was held fixed
    values: dict[str, float]  # identified values of the free parameters (units of the names)
    std: dict[str, float]  # one standard deviation of each free parameter
    correlations: list[tuple[str, str, float]]  # |rho| > 0.9
    sigma_mm: float  # residual standard deviation per coordinate, from SSR / (m - n)
    rms_before_mm: float
    rms_after_mm: float
    residual_norms_before: np.ndarray
    residual_norms_after: np.ndarray
    iterations: int
    converged: bool
    history: list[np.ndarray]  # every unknown's value per iteration (start included), order of names
    cost_history: list[float]
    start: Identifiability | None  # analysis at the starting point, over every unknown (None: not asked)
    final: Identifiability | None  # analysis at the solution, over the free parameters (None: not asked)
    outliers: list[int] = field(default_factory=list)
    weights: np.ndarray | None = None
    seconds: float = 0.0
    covariance: np.ndarray | None = None  # of the free parameters, in the order of ``free`` (units of the names)
    terms: tuple[str, ...] = ()  # the non-geometric terms of the model (their values: estimate.corrections)
    # The runs this result is made of, in order, when more than one (a fit restarted with fewer
    # terms: ``pipeline.fit_choosing_terms``); empty: this run alone (``history``).
    stages: tuple[FitStage, ...] = ()


@dataclass(frozen=True)
class FitStage:
    """One run of a fit: what it was, its unknowns and their values per iteration."""

    label: str
    names: tuple[str, ...]
    history: list[np.ndarray]


def _soft_l1_weights(norms: np.ndarray, scale: float) -> np.ndarray:
    return 1.0 / np.sqrt(1.0 + (norms / scale) ** 2)


# The one stopping rule: converged when the full Gauss-Newton step would gain less than this in
# chi-square (SSR / sigma^2), i.e. when the minimum is nearer than 1e-3 of the standard deviations
# in every direction. Stopping where another step still moves the estimate by a noticeable share
# of a sigma made the answer depend on whether rounding took one step more (0.13 sigma between
# row orders, measured).
CONVERGED_CHI2 = 1e-6
CHI2_DECREASE = 0.1  # a chord correction that gains less than this in chi-square is the last one
MAX_CORRECTIONS = 8  # chord corrections per Jacobian


@dataclass
class _Run:
    """The state of the iteration."""

    estimate: Estimate
    residual: np.ndarray
    jac: Jacobian
    normal: np.ndarray  # J^T W J over every unknown, at the estimate
    weights: np.ndarray | None  # robust weights per pose; None: all 1
    cost: float
    history: list[np.ndarray]
    costs: list[float]
    measurements: int  # measured coordinates (a contact has one, a point three)
    iterations: int = 0
    converged: bool = False

    @classmethod
    def start(cls, point: _Point, jac: Jacobian, problem: Problem) -> _Run:
        return cls(point.estimate, point.residual, jac, jac.normal(point.weights), point.weights, point.cost,
                   [problem.vector(point.estimate)], [point.cost], problem.measurements)

    def move_to(self, point: _Point, jac: Jacobian, problem: Problem) -> None:
        """Take ``point`` (its Jacobian ``jac``) as the estimate, and record it."""
        self.estimate, self.residual = point.estimate, point.residual
        self.weights, self.cost = point.weights, point.cost
        self.jac, self.normal = jac, jac.normal(point.weights)
        self.history.append(problem.vector(point.estimate))
        self.costs.append(point.cost)


@dataclass(frozen=True)
class _Point:
    """An estimate with its residuals, robust weights and cost."""

    estimate: Estimate
    residual: np.ndarray
    weights: np.ndarray | None
    cost: float

    @classmethod
    def of(cls, estimate: Estimate, residual: np.ndarray, options: FitOptions, poses: int | None = None) -> _Point:
        """``poses``: how many rows are poses' (the rest, a prior's, keep weight 1: it is no outlier)."""
        weights = _weights(residual, options)
        if weights is not None and poses is not None and poses < len(residual):
            weights[poses:] = 1.0
        return cls(estimate, residual, weights, _cost(residual, weights))


def _sigma2(cost: float, measurements: int, unknowns: int) -> float:
    """Residual variance per coordinate, SSR / (m - n), from the cost SSR / 2."""
    return 2.0 * cost / max(measurements - unknowns, 1)


def _cost(residual: np.ndarray, weights: np.ndarray | None) -> float:
    if weights is None:
        return 0.5 * float(np.sum(residual * residual))
    return 0.5 * float(np.sum(weights[:, None] * residual * residual))


def _weights(residual: np.ndarray, options: FitOptions) -> np.ndarray | None:
    if not options.robust:
        return None
    return _soft_l1_weights(np.linalg.norm(residual, axis=1), options.robust_scale_mm)


def _analysis(run: _Run, names: tuple[str, ...], columns: np.ndarray | None, max_calibrability: float,
              with_prior: bool = False) -> Identifiability:
    triangle = run.jac.triangle(with_prior)
    return analyze(triangle if columns is None else triangle[:, columns], names, max_calibrability,
                   measurements=run.measurements)


def _final_analysis(run: _Run, free: list[str], columns: np.ndarray, options: FitOptions) -> Identifiability:
    """At the solution, over the free parameters: the problem solved, the data with the prior (what
    the data alone see is the analysis at the start)."""
    return _analysis(run, tuple(free), columns, options.max_calibrability, with_prior=True)


def _evaluate(problem: Problem, estimate: Estimate, options: FitOptions) -> _Point | None:
    try:
        residual, _ = problem.residuals(estimate)
    except CalibrationError:  # the step left the mechanism's range
        return None
    return _Point.of(estimate, residual, options, problem.n_poses)


def _corrected_step(problem: Problem, run: _Run, columns: np.ndarray, normal: np.ndarray, gradient: np.ndarray,
                    matrix: np.ndarray, fraction: float, options: FitOptions, sigma2: float) -> _Point | None:
    """A (damped, shortened) Gauss-Newton step, then chord corrections: with the same Jacobian (a
    residual evaluation each, no new derivatives), while they lower the cost.

    Weakly identifiable directions make the valley of the cost curved: a step along the tangent
    leaves it, and damping or halving that step creeps along the valley a fraction of a sigma per
    Jacobian. A correction solves the step's equation again with the model's nonlinear remainder
    N(d) = r(x + d) - r(x) - J d included, matrix d = -(fraction g + J^T W N(d)): for the full,
    undamped step this is the chord (simplified Newton) method, whose first correction is the
    second-order (geodesic) term; a fraction follows the curved valley part of the way.
    """
    def moved(step: np.ndarray) -> Estimate:
        full = np.zeros(len(problem.names))
        full[columns] = step
        return problem.step(run.estimate, full)

    try:
        delta = np.linalg.solve(matrix, -fraction * gradient)
    except np.linalg.LinAlgError:
        return None
    point = _evaluate(problem, moved(delta), options)
    if point is None:
        return None
    for _ in range(MAX_CORRECTIONS):
        # fraction g + J^T W N(d) = J^T W r(x + d) - (J^T W J) d - (1 - fraction) g
        remainder = (run.jac.gradient(run.weights, point.residual)[columns] - normal @ delta
                     - (1.0 - fraction) * gradient)
        try:
            corrected_delta = np.linalg.solve(matrix, -remainder)
        except np.linalg.LinAlgError:
            break
        corrected = _evaluate(problem, moved(corrected_delta), options)
        if corrected is None or corrected.cost >= point.cost:
            break
        gain_chi2 = 2.0 * (point.cost - corrected.cost) / max(sigma2, 1e-300)
        point, delta = corrected, corrected_delta
        if gain_chi2 < CHI2_DECREASE:
            break
    return point


def _iterate(problem: Problem, run: _Run, columns: np.ndarray, options: FitOptions, say: Progress) -> None:
    """Gauss-Newton with chord corrections while the cost decreases; damped (Levenberg-Marquardt)
    when even the corrected full step does not lower it."""
    lam = 0.0
    run.converged = False
    m = run.measurements
    for _ in range(options.max_iterations):
        a = run.normal[np.ix_(columns, columns)]
        g = run.jac.gradient(run.weights, run.residual)[columns]
        diag = np.where(np.diag(a) > 0, np.diag(a), 1.0)
        sigma2_now = _sigma2(run.cost, m, len(columns))
        try:
            gauss_newton = np.linalg.solve(a, -g)
            # What the full Gauss-Newton step could still gain, in chi-square.
            predicted = -(g @ gauss_newton + 0.5 * gauss_newton @ a @ gauss_newton) * 2.0 / max(sigma2_now, 1e-300)
            if predicted < CONVERGED_CHI2:
                run.converged = True
                return
        except np.linalg.LinAlgError:
            lam = max(lam, 1e-6)
        point = None
        # Full undamped step, then along the same curved valley part of the way, then damping.
        fractions = [1.0, 0.5, 0.25] if lam == 0.0 else [1.0]
        for _attempt in range(30):
            for fraction in fractions:
                point = _corrected_step(problem, run, columns, a, g, a + lam * np.diag(diag), fraction, options,
                                        sigma2_now)
                if point is not None and point.cost < run.cost:
                    break
                point = None
            if point is not None:
                break
            fractions = [1.0]
            lam = max(lam * 10, 1e-6)  # the corrected step overshot: damp (Levenberg-Marquardt)
        if point is None:
            run.converged = True  # no step lowers the cost: at the minimum (to rounding)
            return
        damped = lam > 0.0 or fraction < 1.0
        # How far the step moved each parameter, in its standard deviations (for the log).
        sigma2 = _sigma2(point.cost, m, len(columns))
        moved = problem.vector(point.estimate) - problem.vector(run.estimate)
        try:
            std = np.sqrt(np.maximum(sigma2 * np.diag(np.linalg.inv(a)), 1e-300))
            step_in_sigmas = float(np.max(np.abs(moved[columns]) / std))
        except np.linalg.LinAlgError:
            step_in_sigmas = float("inf")
        run.move_to(point, problem.residuals(point.estimate, derivatives=True)[1], problem)
        run.iterations += 1
        rms = float(np.sqrt(np.mean(np.sum(run.residual ** 2, axis=1))))
        say(f"iteration {run.iterations}: RMS {rms:.4f} mm, largest step {step_in_sigmas:.2g} sigma"
            + (f", damping {lam:.1e}" if lam > 0.0 else f", {fraction:g} of the step" if damped else ""))
        lam = lam / 10 if lam > 1e-9 else 0.0


def fit(data: PoseData, options: FitOptions = FitOptions(), start: Geometry | None = None,
        progress: Progress | None = None, start_corrections: Corrections = NONE) -> FitResult:
    """Identify the geometry (and optionally the tracker frame) from poses and measured points.

    Every unknown is free, and one Gauss-Newton iteration (chord corrections, damping when a step
    fails) runs to one stopping rule. What the data do not see (near ideal parallelograms whole
    directions are invisible to first order) the weak prior toward nominal holds, so the minimum
    is unique and the same on every machine and in any row order.
    """
    with blocks_in_parallel():
        return _fit(data, options, start, start_corrections, progress or (lambda _line: None))


def frame_held(data: PoseData, names: tuple[str, ...]) -> dict[str, str]:
    """The model's own frame, held where the data cannot see it and another unknown would take it
    up: a camera's pose turns and rises with the base's zero and the model's height (no tracker
    point in the data to fix them)."""
    if not data.is_view.any() or data.is_point.any():
        return {}
    return {n: "the model's frame, which a camera cannot see: its fitted pose turns and rises with it"
            for n in FRAME_NAMES if n in names}


def _fit(data: PoseData, options: FitOptions, start: Geometry | None, start_corrections: Corrections,
         say: Progress) -> FitResult:
    began = time.perf_counter()
    problem = Problem(data, options.identify_tracker, options.terms, options.setups, options.prior)
    estimate = problem.initial_estimate(start, start_corrections)
    residual, jac = problem.residuals(estimate, derivatives=True)
    unknown = [n for n in problem.names if n not in options.fixed]
    if problem.measurements <= len(unknown):
        raise CalibrationError(f"{len(data)} poses give {problem.measurements} coordinates, too few for "
                               f"{len(unknown)} parameters: measure at least {len(unknown) // 3 + 1} poses "
                               "(in practice several times more)")
    if options.free is not None:
        bad = [n for n in options.free if n not in problem.names]
        if bad:
            raise CalibrationError(f"unknown parameter(s) to identify: {', '.join(bad)}")
    before = np.linalg.norm(residual[:problem.n_poses], axis=1)
    run = _Run.start(_Point.of(estimate, residual, options, problem.n_poses), jac, problem)
    start_analysis = _analysis(run, problem.names, None, options.max_calibrability) if options.analyse else None
    if options.free is not None:
        free = list(options.free)
        fixed = {n: "held fixed by request" for n in problem.names if n not in free}
    else:
        fixed = {n: "held fixed by request" for n in options.fixed}
        fixed.update({n: why for n, why in frame_held(data, problem.names).items() if n not in fixed})
        free = [n for n in unknown if n not in fixed]
    say(f"{len(data)} poses, identifying {len(free)} of {len(problem.names)} parameters"
        + (f", holding fixed: {', '.join(fixed)}" if fixed else "")
        + (", with the prior toward nominal" if problem.prior else ""))
    columns = np.array([problem.names.index(n) for n in free])
    _iterate(problem, run, columns, options, say)
    estimate, residual = run.estimate, run.residual
    columns = np.array([problem.names.index(n) for n in free])
    after = np.linalg.norm(residual[:problem.n_poses], axis=1)
    m, n = problem.measurements, len(free)
    sigma2 = float(np.sum(residual[:problem.n_poses] ** 2)) / max(m - n, 1)
    normal = (run.jac.normal() if options.robust else run.normal)[np.ix_(columns, columns)]
    try:
        inverse = np.linalg.inv(normal)
    except np.linalg.LinAlgError:
        raise CalibrationError("the normal matrix is singular at the solution: the poses do not excite "
                               "the free parameters; plan more varied poses") from None
    covariance = sigma2 * inverse
    std = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    # The correlation does not depend on sigma^2 (zero for noise-free data): from the inverse itself.
    scale = np.sqrt(np.maximum(np.diag(inverse), 0.0))
    outer = np.outer(scale, scale)
    correlation = np.divide(inverse, outer, out=np.zeros_like(inverse), where=outer > 0)
    pairs = [(free[a], free[b], float(correlation[a, b])) for a in range(n) for b in range(a + 1, n)
             if abs(correlation[a, b]) > 0.9]
    values = problem.vector(estimate)
    outliers: list[int] = []
    if options.robust:
        median = np.median(after)
        mad = np.median(np.abs(after - median)) * 1.4826
        outliers = np.flatnonzero(after > median + 5 * max(mad, 1e-9)).tolist()
    return FitResult(
        estimate=estimate, names=problem.names, free=free, fixed=fixed,
        values={name: float(values[problem.names.index(name)]) for name in free},
        std={name: float(s) for name, s in zip(free, std)}, correlations=pairs, sigma_mm=float(np.sqrt(sigma2)),
        rms_before_mm=float(np.sqrt(np.mean(before ** 2))), rms_after_mm=float(np.sqrt(np.mean(after ** 2))),
        residual_norms_before=before, residual_norms_after=after, iterations=run.iterations,
        converged=run.converged, history=run.history, cost_history=run.costs, start=start_analysis,
        final=_final_analysis(run, free, columns, options) if options.analyse else None, outliers=outliers,
        weights=None if run.weights is None else run.weights[:problem.n_poses],
        seconds=time.perf_counter() - began, covariance=covariance, terms=problem.terms)
