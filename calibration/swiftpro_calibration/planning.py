"""Pose planning: from candidate reachable poses, the K that make the parameters most observable.

Greedy D-optimal selection on the column-scaled Jacobian: each step adds the candidate whose
three rows raise log det(J^T J + eps I) the most (matrix determinant lemma with a 3 x 3 block),
so planning costs O(K * candidates * P^2).
"""
from __future__ import annotations

import numpy as np

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.identifiability import choose_free, scaled
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.geometry import NAMES, Geometry


def candidate_poses(count: int, seed: int = 0, margin_deg: float = 3.0) -> np.ndarray:
    """Random drive angles (N, 3) that the firmware accepts, a margin inside every joint limit."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while sum(len(o) for o in out) < count:
        b = rng.uniform(15.0, 165.0, 4 * count)
        l = rng.uniform(margin_deg, firmware.LEFT_MAX_DEG - margin_deg, 4 * count)
        r = rng.uniform(margin_deg, firmware.RIGHT_MAX_DEG - margin_deg, 4 * count)
        ok = (firmware.joint_reach(b, l, r) == 0) & (firmware.joint_reach(b, l + margin_deg, r + margin_deg) == 0) \
            & (firmware.joint_reach(b, l - margin_deg, r - margin_deg) == 0)
        x, y, z = firmware.fk(b, l, r)
        ok &= firmware.reach(x, y, z) == 0
        out.append(np.stack([b, l, r], axis=1)[ok])
    return np.concatenate(out)[:count]


def plan_poses(count: int, candidates: np.ndarray, geometry: Geometry | None = None) -> np.ndarray:
    """Indices of ``count`` candidates chosen greedily for D-optimality of the identifiable parameters."""
    if count < 1 or count > len(candidates):
        raise CalibrationError(f"cannot choose {count} poses from {len(candidates)} candidates")
    geometry = geometry or Geometry.nominal()
    jac = vector_loop.solve(geometry, *candidates.T, derivatives=True).d_tool_d_params  # (C, 3, P)
    flat = jac.reshape(-1, len(NAMES))
    free, _ = choose_free(flat.T @ flat, NAMES)
    columns = [NAMES.index(n) for n in free]
    js, _ = scaled(flat[:, columns])
    blocks = js.reshape(len(candidates), 3, len(columns))
    information = 1e-6 * np.eye(len(columns))
    chosen: list[int] = []
    available = np.ones(len(candidates), dtype=bool)
    for _ in range(count):
        inverse = np.linalg.inv(information)
        # log det(I + B A^-1 B^T) for every candidate's 3 x P block B.
        m = np.einsum("cip,pq,cjq->cij", blocks, inverse, blocks) + np.eye(3)
        gain = np.linalg.slogdet(m)[1]
        gain[~available] = -np.inf
        best = int(np.argmax(gain))
        chosen.append(best)
        available[best] = False
        information += blocks[best].T @ blocks[best]
    return np.array(chosen)


def plan_csv(angles_deg: np.ndarray) -> str:
    """A pose plan the driver can run: targets in the firmware frame (mm) with their drive angles."""
    x, y, z = firmware.fk(*angles_deg.T)
    lines = ["x_mm,y_mm,z_mm,base_deg,left_deg,right_deg"]
    for row in np.column_stack([x, y, z, angles_deg]):
        lines.append(",".join(f"{v:.4f}" for v in row))
    return "\n".join(lines) + "\n"
