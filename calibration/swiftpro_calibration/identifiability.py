"""What the data can see: calibrability, singular values, named near-null combinations, O1-O4,
and the choice of a well-conditioned subset of parameters (for pose planning)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# cond(J^T J) of the column-scaled Jacobian at most this ("good for a real mechanism", Sika et al.).
MAX_CALIBRABILITY = 1e10
# (parameters, how many of them a direction must weigh heavily, what that direction means)
INTERPRETATIONS = [
    # A turn of the effector's own frame moves its pivot vector (b12, b13) and the tool offset
    # together: one exact null direction; the thesis, without a tool offset, merged b12 and b13.
    ({"effector_forward_mm", "effector_up_mm", "tool_forward_mm", "tool_down_mm"}, 3,
     "the thesis's b12/b13: only their sum vector b123 = b12 + b13 is seen (the effector's own frame may turn)"),
    ({"crank_mm", "lever_mm"}, 2, "the drive four-bar's scale (crank with lever): invisible at a parallelogram"),
    ({"ground_link_forward_mm", "ground_link_up_mm", "plate_rear_mm"}, 2,
     "loop 4's scale (ground link with the plate's rear arm): the thesis's free scale of loops 3-4"),
    ({"plate_front_mm", "effector_forward_mm", "effector_up_mm"}, 2,
     "loop 3's scale (plate's front arm with the effector vector): the thesis's free scale of loops 3-4"),
    ({"right_offset_deg", "lever_bend_deg"}, 2, "the right motor's offset trades against the lever's bend"),
    ({"base_offset_deg", "tracker_rz_deg"}, 2, "the base offset is a turn of the tracker about the base axis"),
    ({"shoulder_height_mm", "tracker_z_mm"}, 2, "the shoulder height is a vertical shift of the tracker"),
    ({"shoulder_height_mm", "tool_down_mm"}, 2, "height offsets: the shoulder height trades against the tool drop"),
]


@dataclass(frozen=True)
class NullDirection:
    singular_value: float  # of the column-scaled Jacobian
    combination: dict[str, float]  # parameter -> weight (unscaled units, largest weight 1)
    meaning: str

    def describe(self) -> str:
        terms = " ".join(f"{w:+.2f}*{name}" for name, w in self.combination.items())
        return f"s = {self.singular_value:.2e}: {terms}" + (f"  ({self.meaning})" if self.meaning else "")


@dataclass(frozen=True)
class Identifiability:
    names: tuple[str, ...]
    calibrability_raw: float  # cond(J^T J)
    calibrability_scaled: float  # cond(J^T J) with unit-norm columns
    singular_values: np.ndarray  # of the scaled Jacobian, descending
    null_directions: list[NullDirection]
    observability: dict[str, float]  # O1..O4 on the scaled Jacobian
    no_effect: list[str]  # parameters whose column is zero

    def lines(self) -> list[str]:
        out = [f"calibrability C = cond(J^T J): {self.calibrability_raw:.3g} raw, {self.calibrability_scaled:.3g} "
               f"with scaled columns ({len(self.names)} parameters)",
               "singular values (scaled): " + " ".join(f"{s:.3g}" for s in self.singular_values),
               "observability: " + ", ".join(f"{k} = {v:.3g}" for k, v in self.observability.items())]
        out += [f"no effect on the measurements: {name}" for name in self.no_effect]
        out += ["near-null direction " + d.describe() for d in self.null_directions]
        return out


def _cond_sq(s: np.ndarray) -> float:
    return float((s[0] / s[-1]) ** 2) if s[-1] > 0 else float("inf")


def scaled(jac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norms = np.linalg.norm(jac, axis=0)
    return jac / np.where(norms > 0, norms, 1.0), norms


def scaled_normal(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """J^T J of the Jacobian with unit-norm columns, and those norms."""
    norms = np.sqrt(np.maximum(np.diag(normal), 0.0))
    safe = np.where(norms > 0, norms, 1.0)
    return normal / np.outer(safe, safe), norms


def _meaning(weights: dict[str, float]) -> str:
    big = {name for name, w in weights.items() if abs(w) >= 0.3}
    matches = [text for keys, needed, text in INTERPRETATIONS if len(keys & big) >= needed]
    return "; ".join(matches[:2])


def analyze(jac: np.ndarray, names: tuple[str, ...], max_calibrability: float = MAX_CALIBRABILITY,
            measurements: int | None = None) -> Identifiability:
    """Analyse a Jacobian (rows = ``measurements``, columns = ``names``), or any matrix with the same
    J^T J, such as the R of its QR factorisation."""
    # J = Q R: R has J's singular values, right singular vectors and column norms, so the
    # decompositions below are of P x P matrices (and column scaling commutes with Q).
    triangle: np.ndarray = np.linalg.qr(jac, mode="r")  # type: ignore[assignment]  # numpy stubs: QRResult in any mode
    rs, norms = scaled(triangle)
    s_raw = np.linalg.svd(triangle, compute_uv=False)
    _, s, vt = np.linalg.svd(rs)
    m = measurements if measurements is not None else jac.shape[0]
    zero = [names[j] for j in np.flatnonzero(norms == 0)]
    threshold = s[0] / np.sqrt(max_calibrability)
    nulls = []
    for k in np.flatnonzero(s < threshold):
        v = vt[k] / np.where(norms > 0, norms, 1.0)  # back to the parameters' own units
        v = v / np.abs(v).max()
        weights = {names[j]: float(v[j]) for j in np.argsort(-np.abs(v)) if abs(v[j]) >= 0.1}
        nulls.append(NullDirection(float(s[k]), weights, _meaning(weights)))
    positive = s[s > 0]
    observability = {
        "O1": float(np.exp(np.mean(np.log(positive))) / np.sqrt(max(m, 1))) if len(positive) == len(s) else 0.0,
        "O2": float(s[-1] / s[0]),
        "O3": float(s[-1]),
        "O4": float(s[-1] ** 2 / s[0]),
    }
    return Identifiability(tuple(names), _cond_sq(s_raw), _cond_sq(s), s, nulls, observability, zero)


def choose_free(normal: np.ndarray, names: tuple[str, ...], candidates: list[str] | None = None,
                max_calibrability: float = MAX_CALIBRABILITY,
                first: tuple[str, ...] = ()) -> tuple[list[str], dict[str, str]]:
    """Pick the parameters to identify so that their calibrability stays within ``max_calibrability``;
    the rest are held fixed, each with the reason.

    Greedy, in the order of a pivoted Cholesky factorisation of the scaled normal matrix (the most
    independent column first, like QR with column pivoting on J), keeping a column only if the
    chosen set stays well conditioned. Works on J^T J, so it costs O(P^3)
    whatever the data size. The ``first`` names are taken before all others (in pivot order among
    themselves), so a trade between one of them and another name holds the other.
    """
    candidates = list(candidates or names)
    index = [names.index(n) for n in candidates]
    ns, norms = scaled_normal(normal[np.ix_(index, index)])
    fixed: dict[str, str] = {candidates[j]: "has no effect on the measured points" for j in np.flatnonzero(norms == 0)}
    remaining = [j for j in range(len(candidates)) if norms[j] > 0]
    residual = ns.copy()
    order: list[int] = []
    preferred = {j for j in remaining if candidates[j] in first}
    while remaining:  # pivoted Cholesky: take the column with the most unexplained variance
        pool = [k for k in remaining if k in preferred] or remaining
        j = max(pool, key=lambda k: residual[k, k])
        order.append(j)
        remaining.remove(j)
        pivot = residual[j, j]
        if pivot > 1e-300:
            column = residual[:, j] / np.sqrt(pivot)
            residual = residual - np.outer(column, column)
    chosen: list[int] = []
    for j in order:
        trial = chosen + [j]
        eigenvalues = np.linalg.eigvalsh(ns[np.ix_(trial, trial)])
        if not (eigenvalues[0] > 0 and eigenvalues[-1] / eigenvalues[0] <= max_calibrability):
            fixed[candidates[j]] = "not identifiable from these poses (held at its current value)"
        else:
            chosen = trial
    free = [candidates[j] for j in sorted(chosen)]
    return free, fixed
