"""Which non-geometric terms a calibration keeps: the ones the held-out error says help.

The data are fitted once with every candidate term (``kinematics.corrections.TERMS``). Each term
is then judged by the leave-one-pose-out error of the model without it, from that fit's
linearisation (the PRESS statistic: the residual a pose would have had, had the fit not seen it,
is (I - H_ii)^-1 r_i with H_ii its 3x3 block of the hat matrix; the terms' values are small, so one
Gauss-Newton step from the full fit is the refit without a term, to rounding). Terms are left out
one at a time, the least useful first, while leaving one out does not make the held-out error
worse by more than twice the standard error of that comparison (paired over the same poses). The
final model is then fitted properly, and ``validation.cross_validate`` checks it with real refits.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.problem import Problem
from swiftpro_calibration.solver import FitOptions, FitResult, Progress, fit
from swiftpro_ros.kinematics import plausibility
from swiftpro_ros.kinematics.corrections import TERMS, Corrections
from swiftpro_ros.kinematics.geometry import Geometry

MAX_SAMPLE_POSES = 3_000  # poses whose held-out residual is computed (a sample of larger data sets)
SIGNIFICANCE = 2.0
PREFIT_ITERATIONS = 8
PREFIT_POSES = 1000  # a term stays when leaving it out costs more than this many standard errors


@dataclass(frozen=True)
class TermVerdict:
    term: str
    kept: bool
    with_mm: float  # leave-one-pose-out RMS error of the model with the term, at the step it was judged
    without_mm: float  # ... and without it
    standard_errors: float  # what leaving it out costs (mean squared error), in standard errors of
    # that paired difference; nan: the data could not identify the term at all

    def line(self) -> str:
        if not np.isfinite(self.standard_errors):
            return f"  {self.term}: left out (the data cannot identify it)"
        verb = "kept" if self.kept else "left out"
        return (f"  {self.term}: {verb} (held-out RMS {self.with_mm:.4f} mm with it, {self.without_mm:.4f} mm "
                f"without: {self.standard_errors:+.1f} standard errors)")


@dataclass(frozen=True)
class TermChoice:
    candidates: tuple[str, ...]
    chosen: tuple[str, ...]
    verdicts: tuple[TermVerdict, ...]
    rigid_mm: float  # leave-one-pose-out RMS of the geometry alone
    chosen_mm: float  # ... of the geometry with the chosen terms
    start: Geometry | None = None  # the brief geometry-alone fit's: where fits with terms start

    def lines(self) -> list[str]:
        if not np.isfinite(self.rigid_mm):
            return ["non-geometric terms: none (too few poses to judge them: the geometry alone)"]
        head = (f"non-geometric terms chosen by held-out error: {', '.join(self.chosen) or 'none'} "
                f"(leave-one-pose-out RMS {self.rigid_mm:.4f} mm with the geometry alone, "
                f"{self.chosen_mm:.4f} mm with them)")
        return [head] + [v.line() for v in self.verdicts]


def parse_terms(text: str) -> tuple[str, ...] | None:
    """``auto`` (None: chosen by held-out error), ``none`` (the geometry alone) or a comma-separated
    list of term names; ``CalibrationError`` for a name that is no term."""
    text = text.strip()
    if text in ("", "auto"):
        return None
    if text == "none":
        return ()
    names = tuple(t.strip() for t in text.split(",") if t.strip())
    unknown = [t for t in names if t not in TERMS]
    if unknown:
        raise CalibrationError(f"unknown term(s): {', '.join(unknown)} (known: {', '.join(TERMS)}; or auto, none)")
    return names


def candidate_terms(options: FitOptions, data: PoseData) -> tuple[str, ...]:
    """Every term, but the base tilt when the tracker frame is identified or surfaces are fitted
    (the same rotation as the frame's, or as every surface's slopes)."""
    return tuple(t for t in TERMS if not ((options.identify_tracker or data.has_setups) and t == "tilt"))


class _Linearisation:
    """The full fit's Jacobian and residuals, and the held-out errors of its submodels."""

    def __init__(self, problem: Problem, result: FitResult) -> None:
        residual, jac = problem.residuals(result.estimate, derivatives=True)
        self.names = problem.names
        self.normal = jac.normal()
        self.gradient = jac.gradient(None, residual)
        self.values = problem.vector(result.estimate)
        n = problem.n_poses  # the prior's rows (after the poses') are no pose to leave out
        sample = np.arange(n) if n <= MAX_SAMPLE_POSES else \
            np.random.default_rng(0).choice(n, MAX_SAMPLE_POSES, replace=False)
        self.rows = jac.per_pose_of(sample)  # (S, 3, n_unknowns)
        self.residual = residual[sample]
        self.free = list(result.free)

    def held_out(self, removed: list[str]) -> np.ndarray:
        """Per sampled pose: the squared norm of its leave-one-out residual, for the model without
        the ``removed`` names (their values moved to zero, the other free names refitted)."""
        keep = [self.names.index(n) for n in self.free if n not in removed]
        out = [self.names.index(n) for n in removed]
        shift = np.zeros(len(self.names))
        shift[out] = -self.values[out]
        a = self.normal[np.ix_(keep, keep)]
        inverse = np.linalg.inv(a)
        step = -inverse @ (self.gradient[keep] + self.normal[np.ix_(keep, out)] @ shift[out])
        shift[keep] = step
        residual = self.residual + self.rows @ shift
        j = self.rows[:, :, keep]
        hat = (j @ inverse) @ j.transpose(0, 2, 1)  # batched matmul: einsum here was 30x slower
        left_out = np.linalg.solve(np.eye(3)[None] - hat, residual[:, :, None])[:, :, 0]
        return np.sum(left_out ** 2, axis=1)


def _rms(squares: np.ndarray) -> float:
    return float(np.sqrt(np.mean(squares)))


def _geometry_alone(data: PoseData, options: FitOptions, candidates: tuple[str, ...], progress: Progress | None,
                    why: str) -> tuple[TermChoice, FitResult]:
    """No term judged: the fit of the geometry alone, and why."""
    rigid = fit(data, replace(options, terms=()), progress=progress)
    (progress or (lambda _line: None))(f"terms: {why}: the geometry alone")
    return TermChoice(candidates, (), tuple(TermVerdict(t, False, float("nan"), float("nan"), float("nan"))
                                            for t in candidates), float("nan"), float("nan")), rigid


def select_terms(data: PoseData, options: FitOptions, candidates: tuple[str, ...] | None = None,
                 progress: Progress | None = None) -> tuple[TermChoice, FitResult]:
    """Choose the terms (see the module); returns the choice and the full fit it was judged from."""
    say = progress or (lambda _line: None)
    candidates = candidate_terms(options, data) if candidates is None else candidates
    unknowns = (len(Problem(data, options.identify_tracker, candidates, options.setups, options.prior).names)
                - len(options.fixed))
    if data.measurements < 2 * unknowns:  # judging terms needs room beyond fitting them
        return _geometry_alone(data, options, candidates, progress,
                               f"{len(data)} poses are too few to judge non-geometric terms (at least "
                               f"{-(-2 * unknowns // 3)})")
    # The geometry first, briefly: far from nominal (mm off) the terms' columns trade with the
    # geometry's along curved valleys, and a fit of both from nominal crept for dozens of
    # iterations or ran away (16 deg of encoder harmonic on an arm 7 mm off). From the geometry's
    # basin, both together converge in a few.
    # A sample of the poses finds that basin as well as all of them would.
    sample = data if len(data) <= PREFIT_POSES else data.subset(np.linspace(0, len(data) - 1, PREFIT_POSES).astype(int))
    say(f"terms: the geometry alone first ({len(sample)} poses, a few iterations), to start from")
    # (what the data barely know the prior holds near nominal)
    rough = fit(sample, replace(options, terms=(), max_iterations=PREFIT_ITERATIONS, analyse=False))
    say(f"terms: fitting the geometry with every candidate term ({', '.join(candidates)})")
    full = fit(data, replace(options, terms=candidates), start=rough.estimate.geometry, progress=progress)
    if data.has_setups and plausibility.problems(full.estimate.geometry, corrections=full.estimate.corrections):
        # The terms ran off where contacts and holes cannot hold them (a contact sees one coordinate,
        # all of them a thin slab): no term can be judged from there. (Tracker data come back from
        # such a start: ``pipeline.fit_choosing_terms`` refits the chosen terms.)
        return _geometry_alone(data, options, candidates, progress,
                               "with every term the fit ends where no arm can be (the data cannot hold them)")
    nominal = Problem(data, options.identify_tracker, setups=options.setups, prior=options.prior)
    before = np.linalg.norm(nominal.residuals(nominal.initial_estimate())[0][:len(data)], axis=1)
    full = replace(full, rms_before_mm=float(np.sqrt(np.mean(before ** 2))), residual_norms_before=before)
    problem = Problem(data, options.identify_tracker, candidates, options.setups, options.prior)
    model = _Linearisation(problem, full)
    names_of = {t: [n for n in TERMS[t] if n in full.free] for t in candidates}
    current = [t for t in candidates if names_of[t]]
    removed = [n for t in candidates if t not in current for n in TERMS[t]]
    removed = [n for n in removed if n in full.free]
    verdicts = [TermVerdict(t, False, float("nan"), float("nan"), float("nan")) for t in candidates if t not in current]
    now = model.held_out(removed)
    while current:
        trials = {t: model.held_out(removed + names_of[t]) for t in current}

        def cost(t: str) -> float:
            """What leaving ``t`` out costs, in standard errors of the paired difference."""
            difference = trials[t] - now
            return float(np.mean(difference) / max(np.std(difference) / np.sqrt(len(difference)), 1e-300))

        term = min(current, key=cost)
        if cost(term) > SIGNIFICANCE:  # every remaining term is worth its place
            verdicts += [TermVerdict(t, True, _rms(now), _rms(trials[t]), cost(t)) for t in current]
            break
        verdicts.append(TermVerdict(term, False, _rms(now), _rms(trials[term]), cost(term)))
        current.remove(term)
        removed += names_of[term]
        now = trials[term]
    rigid_mm = _rms(model.held_out([n for t in candidates for n in names_of[t]]))
    chosen = tuple(t for t in candidates if t in current)
    order = {t: k for k, t in enumerate(candidates)}
    verdicts.sort(key=lambda v: order[v.term])
    choice = TermChoice(candidates, chosen, tuple(verdicts), rigid_mm, _rms(now), rough.estimate.geometry)
    return choice, full


def start_of(full: FitResult, chosen: tuple[str, ...]) -> Corrections:
    """The full fit's values of the chosen terms: where the final fit starts."""
    names = [n for t in chosen for n in TERMS[t]]
    return Corrections({n: full.estimate.corrections[n] for n in names})
