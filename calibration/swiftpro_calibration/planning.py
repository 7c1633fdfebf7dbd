"""Pose planning: from candidate reachable poses, the K that make the parameters most observable.

Greedy D-optimal selection on the column-scaled Jacobian: each step adds the candidate whose
three rows raise log det(J^T J + eps I) the most (matrix determinant lemma with a 3 x 3 block),
so planning costs O(K * candidates * P^2).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swiftpro_calibration.accuracy import sigma_mm, tool_derivatives
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.identifiability import choose_free, scaled
from swiftpro_calibration.problem import PRIOR_SCALE_MM, Problem
from swiftpro_calibration.setups import Setups
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.geometry import NAMES, Geometry
from swiftpro_ros.kinematics.region import LIMIT_MARGIN_DEG


def candidate_poses(count: int, seed: int = 0, margin_deg: float = LIMIT_MARGIN_DEG) -> np.ndarray:
    """Random drive angles (N, 3) that the firmware accepts, a margin inside every joint limit."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while sum(len(o) for o in out) < count:
        b = rng.uniform(15.0, 165.0, 4 * count)
        l = rng.uniform(margin_deg, firmware.LEFT_MAX_DEG - margin_deg, 4 * count)
        r = rng.uniform(margin_deg, firmware.RIGHT_MAX_DEG - margin_deg, 4 * count)
        out.append(np.stack([b, l, r], axis=1)[firmware.within_limits(b, l, r, margin_deg)])
    return np.concatenate(out)[:count]


def plan_poses(count: int, candidates: np.ndarray, geometry: Geometry | None = None) -> np.ndarray:
    """Indices of ``count`` candidates chosen greedily for D-optimality of the identifiable parameters."""
    if count < 1 or count > len(candidates):
        raise CalibrationError(f"cannot choose {count} poses from {len(candidates)} candidates")
    geometry = geometry or Geometry.nominal()
    base, left, right = candidates.T
    jac = vector_loop.solve(geometry, base, left, right, derivatives=True).d_tool_d_params  # (C, 3, P)
    flat = jac.reshape(-1, len(NAMES))
    free, _ = choose_free(flat.T @ flat, NAMES)
    columns = [NAMES.index(n) for n in free]
    js, _ = scaled(flat[:, columns])
    return greedy_d_optimal(js.reshape(len(candidates), 3, len(columns)), count)


def greedy_d_optimal(blocks: np.ndarray, count: int, information: np.ndarray | None = None) -> np.ndarray:
    """Indices of ``count`` of the candidates' (C, 3, P) Jacobian blocks, each step the one that raises
    log det of the information matrix the most (a contact's block has one nonzero row), starting
    from ``information`` (what is known already; None: nothing)."""
    information = 1e-6 * np.eye(blocks.shape[2]) if information is None else information.copy()
    chosen: list[int] = []
    available = np.ones(len(blocks), dtype=bool)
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
    return np.array(chosen, dtype=int)


CONTACT_START_MM = 15.0  # a contact's descent starts this far above its surface
MARGIN_DEG = 3.0  # candidates' drive angles stay this far inside the firmware's joint limits


TABLE_RADII_MM = (150.0, 260.0)  # where on the table contacts and holes are planned: inside the reach


def setup_candidates(setups: Setups, contacts: int, holes: int, seed: int = 0, strict: bool = True) -> PoseData:
    """Candidate contacts spread over each surface the layout places (the table over the arm's reach
    but the blocks' tops; each block's top) and every hole of each template placement, as pose data
    at the drive angles the firmware's model gives for them (``z_mm``, ``region_mm``, the template's
    ``placements`` in the surfaces file); ``strict`` False: a placement whose height is not given is
    left out instead of refused."""
    rng = np.random.default_rng(seed)
    angles, surfaces, grids, templates = [], [], [], []

    def add(points: np.ndarray, surface: str, grid: np.ndarray | None, template: str) -> None:
        ok = firmware.reach(*points.T) == firmware.Reach.OK
        ok &= firmware.reach(points[:, 0], points[:, 1], points[:, 2] + CONTACT_START_MM) == firmware.Reach.OK
        # A margin inside the joints' limits, as for tracker poses: an arm off nominal, or the layout's
        # heights a few mm off, must not meet them (D-optimal choices go to the edges).
        b, l, r = firmware.ik(*points.T)
        for margin in (-MARGIN_DEG, MARGIN_DEG):
            ok &= firmware.joint_reach(b, np.nan_to_num(l) + margin, np.nan_to_num(r) + margin) == firmware.Reach.OK
        angles.append(np.column_stack(firmware.ik(*points[ok].T)))
        surfaces.extend([surface] * int(ok.sum()))
        grids.append(np.full((int(ok.sum()), 2), np.nan) if grid is None else grid[ok])
        templates.extend([template] * int(ok.sum()))

    blocks = {n: s.region_mm for n, s in setups.surfaces.items() if s.region_mm is not None}  # their tops
    for name, spec in setups.surfaces.items():
        z = height_of(setups, name)
        if z is None or not contacts:
            continue
        if spec.region_mm is None:  # a table: over the reach, where no block stands
            r = np.sqrt(rng.uniform(TABLE_RADII_MM[0] ** 2, TABLE_RADII_MM[1] ** 2, 20 * contacts))
            a = np.radians(rng.uniform(-75.0, 75.0, len(r)))
            xy = np.column_stack([r * np.cos(a), r * np.sin(a)])
            for block in blocks.values():
                xy = xy[~_inside(xy, block, -10.0)]
        else:
            x0, y0, x1, y1 = spec.region_mm
            xy = np.column_stack([rng.uniform(x0 + 5, x1 - 5, 10 * contacts),
                                  rng.uniform(y0 + 5, y1 - 5, 10 * contacts)])
        add(np.column_stack([xy, np.full(len(xy), z)]), name, None, "")
    layout = setups.template
    if holes:
        for name, (surface, near) in layout.placements.items():
            z = height_of(setups, surface)
            if z is None:
                if not strict:
                    continue
                raise CalibrationError(f"template placement {name}: its surface {surface} has no z_mm to plan with")
            nx, ny = layout.holes_of(name)
            gx, gy = np.meshgrid(np.arange(nx) * layout.pitch_mm, np.arange(ny) * layout.pitch_mm)
            grid = np.column_stack([gx.ravel(), gy.ravel()])
            yaw = np.radians(layout.placement_yaw_deg.get(name, 0.0))
            xy = grid @ np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]]) + np.array(near)
            # Only holes a tip can be seated in: on a block's top, not beyond it; on the table, not
            # under a block standing on the template, and within the radii contacts are planned at.
            region = setups.surface(surface).region_mm
            if region is not None:
                keep = _inside(xy, region, 5.0)
            else:
                radius = np.hypot(xy[:, 0], xy[:, 1])
                keep = (radius >= TABLE_RADII_MM[0]) & (radius <= TABLE_RADII_MM[1])
                for block in blocks.values():
                    keep &= ~_inside(xy, block, -10.0)
            add(np.column_stack([xy[keep], np.full(int(keep.sum()), z)]), surface, grid[keep], name)
    if not angles or not sum(len(a) for a in angles):
        raise CalibrationError("the surfaces file places nothing to plan for: give surfaces a z_mm (blocks a "
                               "region_mm) and the template its placements")
    return PoseData(np.vstack(angles), None, tuple(surfaces), np.vstack(grids), tuple(templates))


def _inside(xy: np.ndarray, region: tuple[float, float, float, float], margin_mm: float) -> np.ndarray:
    """Which points lie inside the region (x0, y0, x1, y1) by at least ``margin_mm`` (negative: within
    that much outside it too)."""
    x0, y0, x1, y1 = region
    return ((xy[:, 0] >= x0 + margin_mm) & (xy[:, 0] <= x1 - margin_mm)
            & (xy[:, 1] >= y0 + margin_mm) & (xy[:, 1] <= y1 - margin_mm))


def height_of(setups: Setups, name: str) -> float | None:
    """A surface's approximate height for planning: its z_mm, or its base's plus its height."""
    spec = setups.surface(name)
    if spec.z_mm is not None:
        return spec.z_mm
    if spec.on is not None and spec.height_mm is not None:
        below = height_of(setups, spec.on)
        return None if below is None else below + spec.height_mm
    return None


def choose_setup_visits(setups: Setups, contacts: int, holes: int, seed: int = 0,
                        recorded: PoseData | None = None) -> tuple[PoseData, np.ndarray]:
    """The candidates and, of them, the ``contacts`` and ``holes`` that make the arm's parameters
    (and the setup's) most observable, greedily D-optimal (each kind on its own).
    With ``recorded`` contacts and holes, the candidates follow them and are chosen to add most to
    what they hold (the indices are of the candidates after the recorded poses)."""
    if recorded is not None:
        require_setup_data(recorded)
    candidates = setup_candidates(setups, contacts, holes, seed)
    is_hole = candidates.is_hole
    if contacts > int((~is_hole).sum()) or holes > int(is_hole.sum()):
        raise CalibrationError(f"cannot choose {contacts} contacts and {holes} holes from {int((~is_hole).sum())} and "
                               f"{int(is_hole.sum())} candidates")
    known = 0
    if recorded is not None:
        candidates, known = recorded.joined(candidates), len(recorded)
        is_hole = candidates.is_hole
    blocks = weighed_blocks(setups, candidates)
    information = 1e-6 * np.eye(blocks.shape[2]) + information_of(blocks[:known])
    chosen: list[int] = []
    fresh = np.arange(len(candidates)) >= known
    # Each kind from what was recorded, not from the other kind's choice: holes chosen to complement
    # the contacts went to the edge of the reach, where an arm 4x off nominal with a template placed
    # by eye could not be seated (the demo's plan, 2 of 40 holes).
    for wanted, mask in ((contacts, ~is_hole & fresh), (holes, is_hole & fresh)):
        if wanted:
            index = np.flatnonzero(mask)
            chosen += list(index[greedy_d_optimal(blocks[index], wanted, information=information)])
    return candidates, np.array(sorted(chosen, key=lambda k: (bool(is_hole[k]), k)), dtype=int)


def weighed_blocks(setups: Setups, candidates: PoseData) -> np.ndarray:
    """(C, 3, P) the candidates' residual derivatives in the columns the planner weighs: the
    parameters (arm and setup) the candidates can see, scaled (at nominal, no prior)."""
    problem = Problem(candidates, setups=setups, prior=False)
    _, jac = problem.residuals(problem.initial_estimate(), derivatives=True)
    free, _ = choose_free(jac.normal(), problem.names, first=problem.setup_names)
    columns = [problem.names.index(n) for n in free]
    flat, _ = scaled(jac.per_pose()[:, :, columns].reshape(-1, len(columns)))
    return flat.reshape(len(candidates), 3, len(columns))


def information_of(blocks: np.ndarray) -> np.ndarray:
    """The information matrix (P, P) of poses' (C, 3, P) derivative blocks: the sum of B^T B."""
    return np.einsum("cip,ciq->pq", blocks, blocks)


def setup_plan_csv(candidates: PoseData, chosen: np.ndarray) -> str:
    """CSV rows as ``swiftpro collect`` runs them (contacts: where their descent starts)."""
    lines = ["x_mm,y_mm,z_mm,surface,grid_x_mm,grid_y_mm,template"]
    for k in chosen:
        assert candidates.surface is not None  # setup data: contacts and holes
        if candidates.is_hole[k]:
            assert candidates.grid_mm is not None and candidates.template is not None
            gx, gy = candidates.grid_mm[k]
            lines.append(f",,,{candidates.surface[k]},{gx:g},{gy:g},{candidates.template[k]}")
        else:
            x, y, z = np.ravel(firmware.fk(*candidates.angles_deg[k]))
            lines.append(f"{x:.2f},{y:.2f},{z + CONTACT_START_MM:.2f},{candidates.surface[k]},,,")
    return "\n".join(lines) + "\n"


def plan_setup_visits(setups: Setups, contacts: int, holes: int, seed: int = 0) -> str:
    """A tracker-free plan (``choose_setup_visits``) as ``swiftpro collect`` runs it."""
    return setup_plan_csv(*choose_setup_visits(setups, contacts, holes, seed))


def camera_plan_csv(camera_mm: np.ndarray, views: int, seed: int = 0, setup_text: str = "") -> str:
    """A plan of a camera's views (``camera.planning.view_targets``: the marker facing a camera about
    at ``camera_mm``), after a tracker-free plan's rows (``setup_plan_csv``) if any, as ``swiftpro
    collect`` runs it."""
    from swiftpro_ros.camera.planning import view_targets

    lines = ["x_mm,y_mm,z_mm,surface,grid_x_mm,grid_y_mm,template,wrist_deg"]
    lines += [row + "," for row in setup_text.splitlines()[1:]]
    points, wrist = view_targets(views, seed, camera_mm)
    lines += [f"{x:.2f},{y:.2f},{z:.2f},,,,,{a:g}" for (x, y, z), a in zip(points, wrist)]
    return "\n".join(lines) + "\n"


def require_setup_data(data: PoseData) -> None:
    """Recorded data to plan on: contacts and holes (a tracker's points are in no frame the plan knows)."""
    if not data.has_setups or data.is_point.any():
        raise CalibrationError("recorded data to plan on must be contacts and holes only (no tracker points)")


NEXT_BATCH = 10  # the next measurements are ranked in batches of this many of one kind
# The readings' scatter per coordinate the ranking assumes (the prior is weighed against the same).
NEXT_SIGMA_MM = PRIOR_SCALE_MM
UNSEEN_SETUP_INFORMATION = 1e-12  # on each setup unknown's diagonal: no prior, only not singular


@dataclass(frozen=True)
class NextStep:
    what: str  # e.g. "10 holes of on_block (on block)"
    uncertainty_mm: float  # predicted RMS tool uncertainty over the candidates after adding them
    added: PoseData = field(compare=False, repr=False)  # the poses that would be added


def next_measurements(setups: Setups, known: PoseData, seed: int = 0,
                      batch: int = NEXT_BATCH) -> tuple[float, list[NextStep]]:
    """Which measurement adds most next: the predicted tool-position uncertainty (1 sigma, up to a
    rigid motion of the whole, over candidates spread over the volume the setups cover) with the
    ``known`` contacts and holes (planned or recorded), and after adding to them the ``batch`` best
    of each kind (contacts on one surface, holes of one placement), best first. First order, at
    nominal, with the fit's prior."""
    require_setup_data(known)
    # Placements the layout gives no height cannot be planned for: ranked without them.
    candidates = known.joined(setup_candidates(setups, 3 * batch, 1, seed, strict=False))
    problem = Problem(candidates, setups=setups, prior=True)
    estimate = problem.initial_estimate()
    _, jac = problem.residuals(estimate, derivatives=True)
    blocks = jac.per_pose()  # (C, 3, P): the residuals' derivatives, a contact's one row
    start = jac.normal() - jac.normal(data_only=True)  # the prior's information (of the arm's parameters)
    # A surface or placement nothing has measured yet: free (a sigma of kilometres), not singular.
    setup = [problem.names.index(n) for n in problem.setup_names]
    start[setup, setup] += UNSEEN_SETUP_INFORMATION
    arm = [problem.names.index(n) for n in NAMES]
    # The volume: the candidates alone (the known poses lie in it; counted again they would weigh
    # the figure toward themselves).
    tool_j, _ = tool_derivatives(estimate, candidates.angles_deg[len(known):], rigid_motion_removed=True)

    def uncertainty(information: np.ndarray) -> float:
        covariance = NEXT_SIGMA_MM ** 2 * np.linalg.inv(information)[np.ix_(arm, arm)]
        return float(np.sqrt(np.mean(sigma_mm(tool_j, covariance) ** 2)))

    now = start + information_of(blocks[:len(known)])
    kinds: dict[str, list[int]] = {}  # the candidates after the known poses, by kind
    assert candidates.surface is not None and candidates.template is not None  # joined() fills both
    for k in range(len(known), len(candidates)):
        if candidates.is_hole[k]:
            what = f"holes of {candidates.template[k]} (on {candidates.surface[k]})"
        else:
            what = f"contacts on {candidates.surface[k]}"
        kinds.setdefault(what, []).append(k)
    steps = []
    for what, members in kinds.items():
        index = np.array(members)
        more = index[greedy_d_optimal(blocks[index], min(batch, len(index)), information=now)]
        added = now + information_of(blocks[more])
        steps.append(NextStep(f"{len(more)} {what}", uncertainty(added), candidates.subset(more)))
    return uncertainty(now), sorted(steps, key=lambda step: step.uncertainty_mm)


def next_lines(now_mm: float, steps: list[NextStep], basis: str = "with this plan") -> list[str]:
    lines = [f"what adds most next (predicted tool uncertainty over the covered volume, 1 sigma, up to a rigid "
             f"motion; {now_mm:.4f} mm {basis}):"]
    return lines + [f"  {step.what}: {step.uncertainty_mm:.4f} mm" for step in steps]


def plan_csv(angles_deg: np.ndarray) -> str:
    """A pose plan the driver can run: targets in the firmware frame (mm) with their drive angles."""
    x, y, z = firmware.fk(*angles_deg.T)
    lines = ["x_mm,y_mm,z_mm,base_deg,left_deg,right_deg"]
    for row in np.column_stack([x, y, z, angles_deg]):
        lines.append(",".join(f"{v:.4f}" for v in row))
    return "\n".join(lines) + "\n"
