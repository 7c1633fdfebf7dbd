"""The thesis's vector-loop model of the Swift Pro's mechanism, plus the base rotation it left out.

The arm plane holds four closed loops (ch. 5 of the thesis; ``docs/kinematics.md`` has the figure):

* loop 1, lower arm + upper arm: gives the wrist point P (the thesis's b1, b2 = P - placement);
* loop 2, crank - connecting rod - lever - lower arm: the right motor sets the upper arm's angle;
* loop 4, ground link - rear rod - elbow plate - lower arm: sets the elbow plate's orientation;
* loop 3, elbow plate - front rod - effector - upper arm: sets the effector's tilt.

Plane vectors are complex numbers (x forward + i z up), as in Raven's form of the vector-loop
method: a link of length b at angle phi is b e^(i phi). Each of loops 2-4 is a dyad, two links
between two known pivots A and B, so its two loop equations have a closed-form solution: the
joint X lies where the circles |X - A| = b_a and |X - B| = b_b meet, on the side the mechanism is
assembled on (the same for every pose: no loop comes near its collinear, singular shape). Loops 2,
4, 3 are closed in that order (each needs only the ones before). The tool point rides on the
effector: a tilt from imperfect levelling parallelograms moves it, which is how loops 3-4 show in a
position measurement.

Derivatives of the tool point by every parameter and drive angle come from reverse-mode
(adjoint) differentiation: the tool point in the arm plane has two coordinates, so two backward
passes of scalars per pose give all 27 derivatives, where forward tangents would carry 27 columns
through every step. Through a dyad the derivative is implicit (differentiating its two distance
equations): with M the 2x2 matrix of the links' unit vectors, dX = M^-1 (db + e.dpivot).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.geometry import CRANK_ZERO_DEG, INDEX, NAMES, Geometry

Array = NDArray[np.float64]
Complex = NDArray[np.complex128]
DEG = np.pi / 180.0
N_PARAMS = len(NAMES)
# Derivative columns: the parameters, then the drive angles B, L, R (all per unit of their names: mm, deg).
COL_BASE, COL_LEFT, COL_RIGHT = N_PARAMS, N_PARAMS + 1, N_PARAMS + 2
N_TANGENT = N_PARAMS + 3
DEPENDENT_ANGLES = ("upper_arm", "connecting_rod", "plate", "rear_rod", "effector_tilt", "front_rod")
# How far past a dyad's toggle a calibrated model may put a pose it reports (the links then straight):
# a calibration extrapolates into corners of the workspace no data reached, and near a toggle its
# loops may miss closing there by what it does not know (3 and 76 um on two drawn arms); a fit gone
# wrong misses by millimetres. Half the 12-bit readings' step at the tool.
TOGGLE_SLACK_MM = 0.25
SINGULAR_SINE = 1e-9  # |sin| of the angle between a dyad's links below which it counts as collinear


def _cis(angle: Array | float) -> Complex:
    """e^(i angle): the unit vector at this angle."""
    return np.exp(1j * angle)


def _dot(u: Complex, v: Complex) -> Array:
    return u.real * v.real + u.imag * v.imag


def _cross(u: Complex, v: Complex) -> Array:
    return u.real * v.imag - u.imag * v.real


@dataclass(frozen=True)
class Dyad:
    """A closed dyad: unit vectors of its links from pivot A and from pivot B to their joint X."""

    from_a: Complex  # (X - A) / b_a
    from_b: Complex  # (X - B) / b_b
    sine: Array  # sin of the angle between the links (from_a x from_b): 0 when collinear (singular)

    def adjoint(self, x_bar: Complex) -> tuple[Array, Array]:
        """Back-propagate the adjoint of X: returns (l_a, l_b), the adjoints of the two link
        lengths; pivot A's adjoint gains l_a from_a and pivot B's l_b from_b (solves M^T l = x_bar)."""
        return _cross(x_bar, self.from_b) / self.sine, _cross(self.from_a, x_bar) / self.sine

    def adjoint_of_angle_b(self, angle_bar: Array, length_b: float) -> tuple[Array, Array, Complex, Complex]:
        """Back-propagate the adjoint of the angle of link B (the direction of X - B): returns the
        adjoints of length_a, length_b, pivot A and pivot B."""
        x_bar = angle_bar * (self.from_b * (1j / length_b))  # d angle = (i from_b / length_b) . d(X - B)
        l_a, l_b = self.adjoint(x_bar)
        return l_a, l_b, l_a * self.from_a, l_b * self.from_b - x_bar


def close_dyad(name: str, pivot_a: Complex | complex, pivot_b: Complex, length_a: float, length_b: float,
               toggle_slack_mm: float = 0.0) -> tuple[Complex, Dyad]:
    """The joint X with |X - A| = length_a, |X - B| = length_b, left of the line A -> B, for N poses.

    Pivots up to ``toggle_slack_mm`` beyond what the links span put the links straight (at the
    toggle, as far as they reach): a model used to report poses may extrapolate that far past a
    toggle where no data held it (its derivatives are then singular: only without derivatives)."""
    span = pivot_b - pivot_a
    gap = np.abs(span)
    reach, inner = length_a + length_b, abs(length_a - length_b)
    outside = (gap > reach + toggle_slack_mm + 1e-9) | (gap < inner - toggle_slack_mm - 1e-9)
    if np.any(outside):
        poses = np.flatnonzero(outside).tolist()
        raise LoopClosureError(
            f"loop '{name}' cannot close for {len(poses)} pose(s) (first: pose {poses[0]}): the "
            f"pivots are {gap[poses[0]]:.3f} mm apart but the two links span only "
            f"{abs(length_a - length_b):.3f}..{length_a + length_b:.3f} mm (outside the mechanism's range)",
            poses)
    straight = np.clip(gap, inner, reach) if toggle_slack_mm > 0.0 else gap
    with np.errstate(divide="ignore", invalid="ignore"):
        along = (length_a * length_a - length_b * length_b + straight * straight) / (2.0 * straight)
        height = np.sqrt(np.maximum(length_a * length_a - along * along, 0.0))
        # In the frame of A -> B the joint is at (along, height); its links' angle has sine
        # (A->B x A->X) / (length_a length_b) = gap height / (length_a length_b).
        sine = gap * height / (length_a * length_b)
        local = np.empty(len(gap), dtype=np.complex128)
        local.real, local.imag = along, height
        from_a = span * local / (gap * length_a)
    singular = ~(sine >= SINGULAR_SINE) if toggle_slack_mm == 0.0 else ~(sine >= 0.0)
    if np.any(singular):
        poses = np.flatnonzero(singular).tolist()
        raise LoopClosureError(f"loop '{name}' is singular for {len(poses)} pose(s) (first: pose {poses[0]}): "
                               "its two links are (nearly) collinear", poses)
    joint = pivot_a + length_a * from_a
    return joint, Dyad(from_a, (joint - pivot_b) / length_b, sine)


@dataclass(frozen=True)
class LoopSolution:
    """Tool points of N poses and, when asked, their derivatives."""

    tool: Array  # (N, 3) tool point x, y, z, mm (firmware frame)
    wrist_plane: Complex  # (N,) wrist point P in the arm plane: forward from the base axis + i up, mm
    directions: dict[str, Complex]  # unit vectors of the six dependent links, by DEPENDENT_ANGLES
    # (3, N_TANGENT, N): d tool x, y, z / d each parameter (mm per unit of its name), then B, L, R
    # (mm per degree); poses last, the layout the calibration's normal matrix is built from.
    d_tool_by_axis: Array | None = None

    @property
    def d_tool_d_params(self) -> Array:
        """(N, 3, n_params) view, mm per unit of each parameter."""
        assert self.d_tool_by_axis is not None, "solved without derivatives"
        return self.d_tool_by_axis[:, :N_PARAMS].transpose(2, 0, 1)

    @property
    def d_tool_d_joints(self) -> Array:
        """(N, 3, 3) view, mm per degree of B, L, R."""
        assert self.d_tool_by_axis is not None, "solved without derivatives"
        return self.d_tool_by_axis[:, N_PARAMS:].transpose(2, 0, 1)

    @property
    def wrist(self) -> Array:
        """(N, 2) wrist point P in the arm plane (forward from the base axis, up), mm."""
        return np.stack([self.wrist_plane.real, self.wrist_plane.imag], axis=1)

    @property
    def dependent(self) -> dict[str, Array]:
        """The six dependent angles, radians in (-pi, pi], each (N,)."""
        return {name: np.angle(direction) for name, direction in self.directions.items()}

    @property
    def effector_tilt_deg(self) -> Array:
        return np.degrees(np.angle(self.directions["effector_tilt"]))


def solve(geometry: Geometry, base_deg: ArrayLike, left_deg: ArrayLike, right_deg: ArrayLike,
          derivatives: bool = False, toggle_slack_mm: float = 0.0) -> LoopSolution:
    """Close the four loops for N poses of drive angles (firmware convention, degrees); a model that
    reports poses passes ``TOGGLE_SLACK_MM`` (see ``close_dyad``; not with derivatives)."""
    if derivatives and toggle_slack_mm:
        raise ValueError("a dyad at its toggle has no derivatives: toggle_slack_mm is for poses only")
    base_in, left_in, right_in = (np.atleast_1d(np.asarray(a, dtype=np.float64))
                                  for a in np.broadcast_arrays(base_deg, left_deg, right_deg))
    g = dict(zip(NAMES, geometry.values.tolist()))
    n = base_in.shape[0]

    e_lower = _cis((left_in + g["left_offset_deg"]) * DEG)
    e_crank = _cis((CRANK_ZERO_DEG - right_in - g["right_offset_deg"]) * DEG)
    shoulder = complex(g["shoulder_forward_mm"], g["shoulder_height_mm"])
    elbow = shoulder + g["lower_arm_mm"] * e_lower
    crank_end = shoulder + complex(g["right_axis_forward_mm"], g["right_axis_up_mm"]) + g["crank_mm"] * e_crank

    # Loop 2: crank_end + rod e(rho) = elbow + lever e(theta_u + pi + bend).
    lever, plate_rear = g["lever_mm"], g["plate_rear_mm"]
    lever_end, loop2 = close_dyad("crank-rod-lever", crank_end, elbow, g["connecting_rod_mm"], lever, toggle_slack_mm)
    e_upper = -loop2.from_b * _cis(-g["lever_bend_deg"] * DEG)
    wrist = elbow + g["upper_arm_mm"] * e_upper

    # Loop 4: ground + rear_rod e(sigma) = elbow + plate_rear e(psi).
    ground = shoulder + complex(g["ground_link_forward_mm"], g["ground_link_up_mm"])
    rear_end, loop4 = close_dyad("ground-rear rod-elbow plate", ground, elbow, g["rear_rod_mm"], plate_rear,
                                       toggle_slack_mm)
    e_plate_front = loop4.from_b * _cis(g["plate_angle_deg"] * DEG)
    plate_pivot = elbow + g["plate_front_mm"] * e_plate_front

    # Loop 3: plate_pivot + front_rod e(tau) = wrist + e(eps) effector.
    effector = complex(g["effector_forward_mm"], g["effector_up_mm"])
    arm = abs(effector)
    effector_pivot, loop3 = close_dyad("elbow plate-front rod-effector", plate_pivot, wrist, g["front_rod_mm"], arm,
                                          toggle_slack_mm)
    e_tilt = loop3.from_b * (effector.conjugate() / arm)
    tool_offset = complex(g["tool_forward_mm"], -g["tool_down_mm"])
    tool_plane = wrist + e_tilt * tool_offset

    beta = (base_in + g["base_offset_deg"]) * DEG
    sb, cb = np.sin(beta), np.cos(beta)
    stretch = tool_plane.real
    tool = np.stack([stretch * sb, -stretch * cb, tool_plane.imag], axis=1)
    directions = dict(zip(DEPENDENT_ANGLES, (e_upper, loop2.from_a, loop4.from_b, loop4.from_a, e_tilt, loop3.from_a)))
    if not derivatives:
        return LoopSolution(tool, wrist, directions)

    # ---- reverse mode: adjoints (2, N) for the seeds d/d(stretch) and d/d(height) of tool_plane ----
    by_axis = np.empty((3, N_TANGENT, n))
    grad = by_axis[::2].transpose(1, 0, 2)  # [column, seed, pose]: d stretch into x's rows, d height into z's
    I = INDEX  # noqa: E741 - short alias keeps the adjoint algebra readable
    seed = np.array([[1.0], [1.0j]])
    # tool_plane = wrist + e(eps) tool_offset
    wrist_bar = seed * np.ones(n, dtype=np.complex128)
    grad[I["tool_forward_mm"]] = _dot(seed, e_tilt)
    grad[I["tool_down_mm"]] = _dot(seed, -1j * e_tilt)
    tilt_bar = _dot(seed, 1j * e_tilt * tool_offset)
    # eps = angle(effector_pivot - wrist) - angle(effector); loop 3
    front_bar, arm_bar, plate_pivot_bar, wrist_from_loop3 = loop3.adjoint_of_angle_b(tilt_bar, arm)
    wrist_bar += wrist_from_loop3
    effector_bar = tilt_bar * (-1j * effector / arm ** 2) + arm_bar * (effector / arm)  # angle and length
    grad[I["front_rod_mm"]] = front_bar
    grad[I["effector_forward_mm"]], grad[I["effector_up_mm"]] = effector_bar.real, effector_bar.imag
    # plate_pivot = elbow + plate_front e(psi + alpha); psi = angle(rear_end - elbow); loop 4
    grad[I["plate_front_mm"]] = _dot(plate_pivot_bar, e_plate_front)
    plate_bar = _dot(plate_pivot_bar, 1j * g["plate_front_mm"] * e_plate_front)
    grad[I["plate_angle_deg"]] = plate_bar * DEG
    rear_bar, plate_rear_bar, ground_bar, elbow_from_loop4 = loop4.adjoint_of_angle_b(plate_bar, plate_rear)
    elbow_bar = plate_pivot_bar + elbow_from_loop4
    grad[I["rear_rod_mm"]], grad[I["plate_rear_mm"]] = rear_bar, plate_rear_bar
    grad[I["ground_link_forward_mm"]], grad[I["ground_link_up_mm"]] = ground_bar.real, ground_bar.imag
    # wrist = elbow + upper e(theta_u); theta_u = angle(lever_end - elbow) - pi - bend; loop 2
    elbow_bar += wrist_bar
    grad[I["upper_arm_mm"]] = _dot(wrist_bar, e_upper)
    upper_bar = _dot(wrist_bar, 1j * g["upper_arm_mm"] * e_upper)
    grad[I["lever_bend_deg"]] = -upper_bar * DEG
    rod_bar, lever_bar, crank_end_bar, elbow_from_loop2 = loop2.adjoint_of_angle_b(upper_bar, lever)
    elbow_bar += elbow_from_loop2
    grad[I["connecting_rod_mm"]], grad[I["lever_mm"]] = rod_bar, lever_bar
    # crank_end = shoulder + right axis + crank e(theta_c); elbow = shoulder + lower e(theta_l)
    grad[I["right_axis_forward_mm"]], grad[I["right_axis_up_mm"]] = crank_end_bar.real, crank_end_bar.imag
    grad[I["crank_mm"]] = _dot(crank_end_bar, e_crank)
    grad[I["right_offset_deg"]] = grad[COL_RIGHT] = -_dot(crank_end_bar, 1j * g["crank_mm"] * e_crank) * DEG
    grad[I["lower_arm_mm"]] = _dot(elbow_bar, e_lower)
    grad[I["left_offset_deg"]] = grad[COL_LEFT] = _dot(elbow_bar, 1j * g["lower_arm_mm"] * e_lower) * DEG
    shoulder_bar = crank_end_bar + ground_bar + elbow_bar
    grad[I["shoulder_forward_mm"]], grad[I["shoulder_height_mm"]] = shoulder_bar.real, shoulder_bar.imag

    # The base rotation: tool = (stretch sin(beta), -stretch cos(beta), height).
    # Every column but the base's was written above: those turn only the stretch. The base's are
    # still uninitialised memory (np.empty), which may hold a NaN pattern: zero them before the
    # products read them (they are written below).
    turn = (I["base_offset_deg"], COL_BASE)
    by_axis[0, turn] = 0.0
    np.multiply(by_axis[0], -cb, out=by_axis[1])
    by_axis[0] *= sb
    by_axis[0, turn], by_axis[1, turn], by_axis[2, turn] = stretch * cb * DEG, stretch * sb * DEG, 0.0
    return LoopSolution(tool, wrist, directions, by_axis)


def tool_point(geometry: Geometry, base_deg: ArrayLike, left_deg: ArrayLike,
               right_deg: ArrayLike, toggle_slack_mm: float = 0.0) -> Array:
    """Tool points (N, 3) in mm of the real mechanism for drive angles in degrees."""
    return solve(geometry, base_deg, left_deg, right_deg, toggle_slack_mm=toggle_slack_mm).tool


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
