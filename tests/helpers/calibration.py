"""A calibration against the simulator's truth (in standard deviations), and its calibrability."""
from __future__ import annotations

import numpy as np

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.identifiability import choose_free
from swiftpro_calibration.problem import (
    PRIOR_CORRECTION_DEG,
    PRIOR_SCALE_MM,
    PRIOR_SIGMA,
    Estimate,
    Problem,
    prior_alone_std,
)
from swiftpro_calibration.setups import Setups
from swiftpro_calibration.solver import fit
from swiftpro_ros.kinematics.corrections import NONE, TERMS, Corrections
from swiftpro_ros.kinematics.geometry import NAMES, Geometry, kind_of
from swiftpro_ros.sim import scene as sc


def seen_by_the_data(data: PoseData, geometry: Geometry) -> tuple[str, ...]:
    """The parameters these data see well enough to identify without the prior (the calibrability
    bound's choice on the data's own normal matrix)."""
    _, jac = Problem(data, prior=False).residuals(Estimate(geometry), derivatives=True)
    free, _ = choose_free(jac.normal(), NAMES)
    return tuple(free)


SEEN_SHARE = 0.1  # a parameter known to a tenth of the prior's own std or better is the data's


def refit_from_off_the_truth(data: PoseData, truth: Geometry,
                             off_sigmas: float = 5.0) -> tuple[dict[str, float], dict[str, float]]:
    """Refit from a start ``off_sigmas`` standard deviations off the truth on every parameter
    (alternately above and below).

    Returns (start, refit): each parameter's distance from the truth in standard deviations at the
    start, and, for those the data see (known to ``SEEN_SHARE`` of the prior's own std or better:
    the prior pulls them by a per cent of that or less), after the refit. The nominal geometry
    cannot serve as the start: the truth is within 3 sigma of it on several parameters, where a fit
    that did not move would pass.
    """
    std = fit(data, start=truth).std
    start = truth.with_values(**{name: truth[name] + (-1) ** k * off_sigmas * std[name]
                                 for k, name in enumerate(NAMES)})
    refit = fit(data, start=start)
    seen = [n for n in NAMES if refit.std[n] < SEEN_SHARE * prior_alone_std(n, refit.sigma_mm)]
    return ({name: (start[name] - truth[name]) / refit.std[name] for name in NAMES},
            {name: (refit.values[name] - truth[name]) / refit.std[name] for name in seen})


def scaled_calibrability(geometry: Geometry, angles_deg: np.ndarray, free: list[str],
                         corrections: Corrections = NONE, prior: bool = False) -> float:
    """cond(J^T J) of the Jacobian of the tool points by the ``free`` parameters (geometry and
    non-geometric terms) at ``geometry`` with ``corrections``, its columns scaled to unit norm:
    (largest / smallest singular value)^2; with ``prior``, the prior's rows below the data's."""
    angles = np.asarray(angles_deg)
    terms = tuple(t for t, names in TERMS.items() if any(n in free for n in names))
    problem = Problem(PoseData(angles, np.zeros((len(angles), 3))), terms=terms)
    _, jacobian = problem.predict(Estimate(geometry, corrections=corrections), derivatives=True)
    jac = jacobian.per_pose()[:, :, [problem.names.index(name) for name in free]].reshape(-1, len(free))
    if prior:  # its rows: (value - nominal) scaled by PRIOR_SCALE_MM / the prior's sigma of the kind
        weights = [PRIOR_SCALE_MM / (PRIOR_SIGMA[kind_of(n)] if n in NAMES else PRIOR_CORRECTION_DEG) for n in free]
        jac = np.vstack([jac, np.diag(weights)])
    s = np.linalg.svd(jac / np.linalg.norm(jac, axis=0), compute_uv=False)
    return float((s[0] / s[-1]) ** 2)


SETUPS = Setups.from_dict({"surfaces": {"table": {}, "block": {"above": "table", "height_mm": 25.0}}})


def tracker_free_session(truth: Geometry, seed: int = 1, contacts: tuple[int, int] = (50, 30),
                         holes: tuple[int, int] = (40, 40)) -> PoseData:
    """A tracker-free session on the simulated scene: table and block contacts, template holes."""
    scene = sc.Scene()
    rng = np.random.default_rng(seed)
    block = scene.blocks["block"]
    visits = sc.contact_visits(truth, scene, "table", sc.table_targets(contacts[0], rng, avoid=(block,)), seed=seed)
    visits = visits + sc.contact_visits(truth, scene, "block", block.random_points(contacts[1], rng), seed=seed + 1)
    for placement, count in zip(("on_table", "on_block"), holes):
        grid = (rng.integers(0, 12, (count, 2)) * scene.pitch_mm).astype(float)
        visits = visits + sc.hole_visits(truth, scene, placement, grid, seed=seed + 2)
    return PoseData(visits.angles_deg, None, visits.surface, visits.grid_mm, visits.template)


CAMERA_SETUPS = Setups.from_dict({"surfaces": {"table": {}}, "camera": {"marker_height_mm": -10.0}})


def camera_session(truth: Geometry, seed: int = 1, views: int = 120, contacts: int = 20,
                   errors=None, moved_after: int | None = None, move: np.ndarray | None = None) -> PoseData:
    """A webcam session on the simulated arm: rendered views of the holder's marker at several wrist
    angles, detected by OpenCV, a second apart, and tip-switch contacts on the table
    (``CAMERA_SETUPS``). With ``moved_after``, the camera is knocked by ``move`` (4x4, in its own
    frame) once that many views are taken."""
    from swiftpro_calibration.camera_views import views_data
    from swiftpro_ros.camera.detection import detect
    from swiftpro_ros.sim import camera_scene as cs
    from swiftpro_ros.sim.camera import Imaging, SimulatedCamera
    from swiftpro_ros.sim.unmodelled import NONE as RIGID

    errors = errors or RIGID
    pose = cs.camera_pose(seed)
    camera = SimulatedCamera(cs.WEBCAM, pose, imaging=Imaging(seed=seed))
    joints, wrist = cs.views_in_view(views, seed, camera_to_base=pose)
    marker = cs.true_marker_poses(truth, joints, errors, wrist, cs.WristServo.drawn(seed))
    knocked = SimulatedCamera(cs.WEBCAM, pose @ move, imaging=Imaging(seed=seed)) if move is not None else camera
    found = [detect((knocked if moved_after is not None and k >= moved_after else camera).render(m), cs.WEBCAM,
                    camera.spec) for k, m in enumerate(marker)]
    table = sc.contact_visits(truth, sc.Scene(), "table",
                              sc.table_targets(contacts, np.random.default_rng(seed), heading_deg=(-55.0, 55.0)),
                              errors, seed)
    return views_data(sc.readings_of(joints, errors), wrist, found, np.arange(len(found), dtype=float)).joined(
        PoseData(table.angles_deg, None, table.surface, table.grid_mm, table.template))
