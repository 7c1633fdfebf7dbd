"""The thesis's vector-loop model of the Swift Pro's mechanism, plus the base rotation it left out.

The arm plane holds four closed loops (ch. 5 of the thesis; ``docs/kinematics.md`` has the figure):

* loop 1, lower arm + upper arm: gives the wrist point P (the thesis's b1, b2 = P - placement);
* loop 2, crank - connecting rod - lever - lower arm: the right motor sets the upper arm's angle;
* loop 4, ground link - rear rod - elbow plate - lower arm: sets the elbow plate's orientation;
* loop 3, elbow plate - front rod - effector - upper arm: sets the effector's tilt.

Each loop is two scalar equations; the six dependent angles (upper arm, connecting rod, plate, rear
rod, effector tilt, front rod) are solved per pose by Newton's method with the analytic Jacobian,
vectorised over poses. Loops 2, 4, 3 are solved in that order (each needs only the ones before),
so every Newton system is 2 x 2. The tool point rides on the effector: a tilt from imperfect
levelling parallelograms moves it, which is how loops 3-4 show in a position measurement.

Derivatives of the tool point with respect to every parameter and drive angle come from forward
propagation of tangents and implicit differentiation through each loop (dq = -J_q^-1 dF).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.geometry import CRANK_ZERO_DEG, INDEX, NAMES, Geometry

Array = NDArray[np.float64]
DEG = np.pi / 180.0
N_PARAMS = len(NAMES)
# Tangent columns: the parameters, then the drive angles B, L, R (all per unit of their names: mm, deg).
COL_BASE, COL_LEFT, COL_RIGHT = N_PARAMS, N_PARAMS + 1, N_PARAMS + 2
N_TANGENT = N_PARAMS + 3
DEPENDENT_ANGLES = ("upper_arm", "connecting_rod", "plate", "rear_rod", "effector_tilt", "front_rod")


@dataclass(frozen=True)
class LoopSolution:
    """Tool points of N poses and, when asked, their derivatives."""

    tool: Array  # (N, 3) tool point x, y, z, mm (firmware frame)
    wrist: Array  # (N, 2) wrist point P in the arm plane (forward from the base axis, up), mm
    dependent: dict[str, Array]  # the six dependent angles, radians, each (N,)
    d_tool_d_params: Array | None = None  # (N, 3, n_params), mm per unit of each parameter
    d_tool_d_joints: Array | None = None  # (N, 3, 3), mm per degree of B, L, R

    @property
    def effector_tilt_deg(self) -> Array:
        return np.degrees(self.dependent["effector_tilt"])


def _unit(angle: Array) -> Array:
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def _perp(v: Array) -> Array:
    """v rotated by +90 degrees (the derivative of a unit vector by its angle)."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _onehot(*columns_and_scales: tuple[int, float]) -> Array:
    t = np.zeros((1, N_TANGENT))
    for column, scale in columns_and_scales:
        t[0, column] += scale
    return t


def _rot(angle: Array, v: Array) -> Array:
    """Vectors v (N, 2) rotated by angle (N,)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def _solve_dyad(name: str, residual, q1: Array, q2: Array, tol: float, max_iter: int,
                gap: Array, reach_short: Array, reach_long: Array) -> tuple[Array, Array, Array]:
    """Newton on one loop for all poses; returns q1, q2 and the 2x2 Jacobian at the solution."""
    outside = (gap > reach_long + 1e-9) | (gap < reach_short - 1e-9)
    if np.any(outside):
        poses = np.flatnonzero(outside).tolist()
        raise LoopClosureError(
            f"loop '{name}' cannot close for {len(poses)} pose(s) (first: pose {poses[0]}): the "
            f"pivots are {gap[poses[0]]:.3f} mm apart but the two links span only "
            f"{reach_short[poses[0]]:.3f}..{reach_long[poses[0]]:.3f} mm (outside the mechanism's range)",
            poses)
    for _ in range(max_iter):
        f, j = residual(q1, q2)
        if np.max(np.abs(f), initial=0.0) < tol:
            break
        det = j[:, 0, 0] * j[:, 1, 1] - j[:, 0, 1] * j[:, 1, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            q1 = q1 - (j[:, 1, 1] * f[:, 0] - j[:, 0, 1] * f[:, 1]) / det
            q2 = q2 - (-j[:, 1, 0] * f[:, 0] + j[:, 0, 0] * f[:, 1]) / det
    f, j = residual(q1, q2)
    det = j[:, 0, 0] * j[:, 1, 1] - j[:, 0, 1] * j[:, 1, 0]
    bad = ~(np.max(np.abs(f), axis=1) < 1e-9)
    if np.any(bad):
        poses = np.flatnonzero(bad).tolist()
        scale = np.abs(j).max(axis=(1, 2))[poses[0]]
        why = ("singular: its two links are (nearly) collinear" if abs(det[poses[0]]) < 1e-9 * scale**2
               else "Newton's method did not converge")
        raise LoopClosureError(
            f"loop '{name}' did not close for {len(poses)} pose(s) (first: pose {poses[0]}): {why}", poses)
    return q1, q2, j


def _implicit(j: Array, df_explicit: Array) -> Array:
    """Tangent of q1 from F(q1, q2, inputs) = 0: the first row of dq = -J^-1 dF_explicit (2 x 2 inverse
    in closed form; the tool point depends on each loop only through its q1)."""
    det = (j[:, 0, 0] * j[:, 1, 1] - j[:, 0, 1] * j[:, 1, 0])[:, None]
    return (j[:, 0, 1, None] * df_explicit[:, 1, :] - j[:, 1, 1, None] * df_explicit[:, 0, :]) / det


def solve(geometry: Geometry, base_deg: ArrayLike, left_deg: ArrayLike, right_deg: ArrayLike,
          derivatives: bool = False, tol: float = 1e-12, max_iter: int = 30) -> LoopSolution:
    """Close the four loops for N poses of drive angles (firmware convention, degrees)."""
    base_in, left_in, right_in = (np.atleast_1d(np.asarray(a, dtype=np.float64))
                                  for a in np.broadcast_arrays(base_deg, left_deg, right_deg))
    v = geometry.values
    g = {name: v[i] for name, i in INDEX.items()}
    n = base_in.shape[0]

    theta_l = (left_in + g["left_offset_deg"]) * DEG
    theta_c = (CRANK_ZERO_DEG - right_in - g["right_offset_deg"]) * DEG
    bend = g["lever_bend_deg"] * DEG
    alpha = g["plate_angle_deg"] * DEG
    shoulder = np.array([g["shoulder_forward_mm"], g["shoulder_height_mm"]])
    u_l, u_c = _unit(theta_l), _unit(theta_c)
    elbow = shoulder + g["lower_arm_mm"] * u_l
    crank_end = shoulder + np.array([g["right_axis_forward_mm"], g["right_axis_up_mm"]]) + g["crank_mm"] * u_c
    ground = shoulder + np.array([g["ground_link_forward_mm"], g["ground_link_up_mm"]])
    effector_vec = np.array([[g["effector_forward_mm"], g["effector_up_mm"]]])
    tool_vec = np.array([[g["tool_forward_mm"], -g["tool_down_mm"]]])

    # Loop 2: crank_end + rod e(rho) = elbow + lever e(theta_u + pi + bend); unknowns theta_u, rho.
    rod, lever = g["connecting_rod_mm"], g["lever_mm"]

    def loop2(theta_u: Array, rho: Array) -> tuple[Array, Array]:
        u_rho, u_lev = _unit(rho), -_unit(theta_u + bend)
        f = crank_end + rod * u_rho - elbow - lever * u_lev
        j = np.stack([-lever * _perp(u_lev), rod * _perp(u_rho)], axis=-1)
        return f, j

    gap2 = np.linalg.norm(crank_end - elbow, axis=1)
    theta_u, rho, j2 = _solve_dyad("crank-rod-lever", loop2, theta_c - np.pi - bend, theta_l.copy(),
                                   tol, max_iter, gap2, np.full(n, abs(rod - lever)), np.full(n, rod + lever))
    wrist = elbow + g["upper_arm_mm"] * _unit(theta_u)

    # Loop 4: ground + rear_rod e(sigma) = elbow + plate_rear e(psi); unknowns psi, sigma.
    rear, plate_rear = g["rear_rod_mm"], g["plate_rear_mm"]

    def loop4(psi: Array, sigma: Array) -> tuple[Array, Array]:
        u_s, u_p = _unit(sigma), _unit(psi)
        f = ground + rear * u_s - elbow - plate_rear * u_p
        j = np.stack([-plate_rear * _perp(u_p), rear * _perp(u_s)], axis=-1)
        return f, j

    gap4 = np.linalg.norm(ground - elbow, axis=1)
    psi0 = np.full(n, np.arctan2(g["ground_link_up_mm"], g["ground_link_forward_mm"]))
    psi, sigma, j4 = _solve_dyad("ground-rear rod-elbow plate", loop4, psi0, theta_l.copy(), tol, max_iter,
                                 gap4, np.full(n, abs(rear - plate_rear)), np.full(n, rear + plate_rear))

    # Loop 3: plate_pivot + front_rod e(tau) = wrist + Rot(eps) effector_vec; unknowns eps, tau.
    front = g["front_rod_mm"]
    plate_pivot = elbow + g["plate_front_mm"] * _unit(psi + alpha)

    def loop3(eps: Array, tau: Array) -> tuple[Array, Array]:
        u_t = _unit(tau)
        w = _rot(eps, effector_vec)
        f = plate_pivot + front * u_t - wrist - w
        j = np.stack([-_perp(w), front * _perp(u_t)], axis=-1)
        return f, j

    gap3 = np.linalg.norm(plate_pivot - wrist, axis=1)
    arm = float(np.hypot(*effector_vec[0]))
    eps0 = psi + alpha - np.arctan2(effector_vec[0, 1], effector_vec[0, 0])
    eps, tau, j3 = _solve_dyad("elbow plate-front rod-effector", loop3, eps0, theta_u.copy(), tol, max_iter,
                               gap3, np.full(n, abs(front - arm)), np.full(n, front + arm))

    tool_plane = wrist + _rot(eps, tool_vec)
    beta = (base_in + g["base_offset_deg"]) * DEG
    sb, cb = np.sin(beta), np.cos(beta)
    tool = np.stack([tool_plane[:, 0] * sb, -tool_plane[:, 0] * cb, tool_plane[:, 1]], axis=1)
    dependent = dict(zip(DEPENDENT_ANGLES, (theta_u, rho, psi, sigma, eps, tau)))
    if not derivatives:
        return LoopSolution(tool, wrist, dependent)

    # ---- tangents (N, 2, D) of points and (N, D) of angles; D = parameters + B, L, R ----
    I = INDEX  # noqa: E741 - short alias keeps the tangent algebra readable
    d_theta_l = _onehot((I["left_offset_deg"], DEG), (COL_LEFT, DEG))
    d_theta_c = _onehot((I["right_offset_deg"], -DEG), (COL_RIGHT, -DEG))
    d_shoulder = np.zeros((1, 2, N_TANGENT))
    d_shoulder[0, 0, I["shoulder_forward_mm"]] = d_shoulder[0, 1, I["shoulder_height_mm"]] = 1.0

    def d_scaled_unit(length: float, length_col: int, u: Array, d_angle: Array) -> Array:
        """Tangent of length * u(angle)."""
        d = (length * _perp(u))[:, :, None] * d_angle[:, None, :]
        d[:, :, length_col] += u if u.ndim == 2 else u[None, :]
        return d

    d_elbow = d_shoulder + d_scaled_unit(g["lower_arm_mm"], I["lower_arm_mm"], u_l, d_theta_l)
    d_crank_end = d_shoulder + d_scaled_unit(g["crank_mm"], I["crank_mm"], u_c, d_theta_c)
    d_crank_end[:, 0, I["right_axis_forward_mm"]] += 1.0
    d_crank_end[:, 1, I["right_axis_up_mm"]] += 1.0

    # Loop 2, explicit part of dF with theta_u, rho held.
    u_lev = -_unit(theta_u + bend)
    df2 = d_crank_end - d_elbow
    df2[:, :, I["connecting_rod_mm"]] += _unit(rho)
    df2[:, :, I["lever_mm"]] -= u_lev
    df2[:, :, I["lever_bend_deg"]] -= lever * _perp(u_lev) * DEG
    d_theta_u = _implicit(j2, df2)
    u_u = _unit(theta_u)
    d_wrist = d_elbow + d_scaled_unit(g["upper_arm_mm"], I["upper_arm_mm"], u_u, d_theta_u)

    # Loop 4.
    df4 = d_shoulder - d_elbow
    df4[:, 0, I["ground_link_forward_mm"]] += 1.0
    df4[:, 1, I["ground_link_up_mm"]] += 1.0
    df4[:, :, I["rear_rod_mm"]] += _unit(sigma)
    df4[:, :, I["plate_rear_mm"]] -= _unit(psi)
    d_psi = _implicit(j4, df4)

    # Loop 3.
    d_plate_angle = d_psi + _onehot((I["plate_angle_deg"], DEG))
    d_plate_pivot = d_elbow + d_scaled_unit(g["plate_front_mm"], I["plate_front_mm"], _unit(psi + alpha),
                                            d_plate_angle)
    df3 = d_plate_pivot - d_wrist
    df3[:, :, I["front_rod_mm"]] += _unit(tau)
    effector_x, effector_z = _rot(eps, np.array([[1.0, 0.0]])), _rot(eps, np.array([[0.0, 1.0]]))
    df3[:, :, I["effector_forward_mm"]] -= effector_x
    df3[:, :, I["effector_up_mm"]] -= effector_z
    d_eps = _implicit(j3, df3)

    # Tool point in the arm plane, then the base rotation.
    t_rel = _rot(eps, tool_vec)
    d_tool_plane = d_wrist + _perp(t_rel)[:, :, None] * d_eps[:, None, :]
    d_tool_plane[:, :, I["tool_forward_mm"]] += effector_x
    d_tool_plane[:, :, I["tool_down_mm"]] -= effector_z
    d_beta = _onehot((I["base_offset_deg"], DEG), (COL_BASE, DEG))
    stretch = tool_plane[:, 0]
    d_tool = np.empty((n, 3, N_TANGENT))
    d_tool[:, 0] = sb[:, None] * d_tool_plane[:, 0] + (stretch * cb)[:, None] * d_beta
    d_tool[:, 1] = -cb[:, None] * d_tool_plane[:, 0] + (stretch * sb)[:, None] * d_beta
    d_tool[:, 2] = d_tool_plane[:, 1]
    return LoopSolution(tool, wrist, dependent, d_tool[:, :, :N_PARAMS], d_tool[:, :, N_PARAMS:])


def tool_point(geometry: Geometry, base_deg: ArrayLike, left_deg: ArrayLike,
               right_deg: ArrayLike) -> Array:
    """Tool points (N, 3) in mm of the real mechanism for drive angles in degrees."""
    return solve(geometry, base_deg, left_deg, right_deg).tool


def drive_angles_for(geometry: Geometry, points_mm: ArrayLike, tol_mm: float = 1e-9,
                     max_iter: int = 20, mode: firmware.Mode = firmware.Mode.NORMAL) -> Array:
    """Drive angles (N, 3) B, L, R in degrees that put this mechanism's tool point at each target.

    Newton on the three drive angles with the model's joint Jacobian, started from the firmware's
    closed-form IK; raises ``LoopClosureError`` for targets it cannot reach.
    """
    target = np.atleast_2d(np.asarray(points_mm, dtype=np.float64))
    angles = np.stack(firmware.ik(target[:, 0], target[:, 1], target[:, 2], mode), axis=1)
    if not np.all(np.isfinite(angles)):
        poses = np.flatnonzero(~np.all(np.isfinite(angles), axis=1)).tolist()
        raise LoopClosureError(f"{len(poses)} target(s) out of reach (first: target {poses[0]})", poses)
    for _ in range(max_iter):
        sol = solve(geometry, angles[:, 0], angles[:, 1], angles[:, 2], derivatives=True)
        error = sol.tool - target
        if np.max(np.abs(error)) < tol_mm:
            return angles
        angles = angles - np.linalg.solve(sol.d_tool_d_joints, error[:, :, None])[:, :, 0]
    sol = solve(geometry, angles[:, 0], angles[:, 1], angles[:, 2])
    bad = np.flatnonzero(np.max(np.abs(sol.tool - target), axis=1) >= max(tol_mm, 1e-6)).tolist()
    if bad:
        raise LoopClosureError(f"no drive angles reach {len(bad)} target(s) (first: target {bad[0]})", bad)
    return angles
