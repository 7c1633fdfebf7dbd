"""A calibration against the simulator's truth (in standard deviations), and its calibrability."""
from __future__ import annotations

import numpy as np

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.problem import Estimate, Problem
from swiftpro_calibration.solver import FitOptions, FitResult, fit
from swiftpro_ros.kinematics.corrections import NONE, TERMS, Corrections
from swiftpro_ros.kinematics.geometry import Geometry


def refit_from_off_the_truth(data: PoseData, truth: Geometry, result: FitResult,
                             off_sigmas: float = 5.0) -> tuple[dict[str, float], dict[str, float]]:
    """Refit ``result``'s free parameters with every held-fixed one at its true value, so that the
    noise-free optimum is the truth itself, from a start ``off_sigmas`` of ``result``'s standard
    deviations off the truth on every free parameter (alternately above and below).

    Returns (start, refit): each free parameter's distance from the truth in standard deviations,
    at the start and after the refit. The nominal geometry cannot serve as the start: the truth
    is within 3 sigma of it on several parameters, where a fit that did not move would pass.
    """
    free = tuple(result.free)
    start = truth.with_values(**{name: truth[name] + (-1) ** k * off_sigmas * result.std[name]
                                 for k, name in enumerate(free)})
    refit = fit(data, FitOptions(free=free), start=start)
    return ({name: (start[name] - truth[name]) / refit.std[name] for name in free},
            {name: (refit.values[name] - truth[name]) / refit.std[name] for name in free})


def scaled_calibrability(geometry: Geometry, angles_deg: np.ndarray, free: list[str],
                         corrections: Corrections = NONE) -> float:
    """cond(J^T J) of the Jacobian of the tool points by the ``free`` parameters (geometry and
    non-geometric terms) at ``geometry`` with ``corrections``, its columns scaled to unit norm:
    (largest / smallest singular value)^2."""
    angles = np.asarray(angles_deg)
    terms = tuple(t for t, names in TERMS.items() if any(n in free for n in names))
    problem = Problem(PoseData(angles, np.zeros((len(angles), 3))), terms=terms)
    _, jacobian = problem.predict(Estimate(geometry, corrections=corrections), derivatives=True)
    jac = jacobian.per_pose()[:, :, [problem.names.index(name) for name in free]].reshape(-1, len(free))
    s = np.linalg.svd(jac / np.linalg.norm(jac, axis=0), compute_uv=False)
    return float((s[0] / s[-1]) ** 2)
