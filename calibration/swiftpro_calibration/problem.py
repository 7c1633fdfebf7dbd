"""The identification problem: predicted tracker points from drive angles, and their Jacobian.

Unknowns: the 24 vector-loop parameters, the non-geometric terms asked for (encoder harmonics,
sag, tilt: ``kinematics/corrections.py``), and optionally the tracker's 6-DOF frame. A measured
point is p_tracker = R^T (deform(rigid(joints(readings))) - t); the rotation is updated
multiplicatively (R <- R exp(dw)), so its three unknowns are small rotations in degrees about the
tracker's axes.
"""
from __future__ import annotations

import contextlib
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Literal, cast, overload

import numpy as np
from threadpoolctl import ThreadpoolController

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.setups import SetupModel, Setups
from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.corrections import BODY_NAMES, NONE, TERMS, Corrections
from swiftpro_ros.kinematics.geometry import NAMES, Geometry, kind_of

# The prior's spread per kind of parameter (a quarter of what plausibility allows: a real arm's
# part is within a few of these), and the noise scale it is weighed against (the 12-bit readings').
PRIOR_SIGMA = {"length": 2.0, "axis": 2.0, "angle": 2.5, "tool": 15.0}
# ... and of a non-geometric term's values (deg; toward 0: a quarter of plausibility's 3 deg).
PRIOR_CORRECTION_DEG = 0.75
PRIOR_SCALE_MM = 0.1
CORRECTION_NAMES = frozenset(n for names in TERMS.values() for n in names)


def prior_alone_std(name: str, sigma_mm: float) -> float | None:
    """What the prior alone knows of ``name`` (one sigma, units of the name) in a fit whose residuals
    scatter ``sigma_mm`` per coordinate; None for an unknown the prior does not hold (a setup's, the
    tracker's)."""
    if name in NAMES:
        return sigma_mm * PRIOR_SIGMA[kind_of(name)] / PRIOR_SCALE_MM
    if name in CORRECTION_NAMES:
        return sigma_mm * PRIOR_CORRECTION_DEG / PRIOR_SCALE_MM
    return None


TRACKER_NAMES = ("tracker_x_mm", "tracker_y_mm", "tracker_z_mm", "tracker_rx_deg", "tracker_ry_deg", "tracker_rz_deg")
DEG = np.pi / 180.0
MAX_BLOCK_POSES = 8192  # poses per model evaluation: the derivatives' temporaries of a block fit in cache
MIN_BLOCK_POSES = 2048  # below this a thread's share is mostly Python overhead, which holds the GIL
WORKERS = min(4, os.cpu_count() or 1)
_POOL = ThreadPoolExecutor(WORKERS, thread_name_prefix="calibration")
_THREADPOOLS = ThreadpoolController()


def block_size(poses: int) -> int:
    """Equal blocks, at least one per worker where there is enough work, none above the maximum."""
    target = min(MAX_BLOCK_POSES, max(MIN_BLOCK_POSES, -(-poses // WORKERS)))
    blocks = max(1, -(-poses // target))
    return max(1, -(-poses // blocks))


def blocks_in_parallel() -> contextlib.AbstractContextManager:
    """While the pool runs blocks on every core, BLAS runs single-threaded: its own threads would
    only compete for the same cores (measured on 2 cores: fits 10-25 % faster, and steadier)."""
    return _THREADPOOLS.limit(limits=1, user_api="blas")


def skew(v: np.ndarray) -> np.ndarray:
    """(N, 3) vectors -> (N, 3, 3) matrices [v]x with [v]x w = v x w."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def rotation_from_vector(w_rad: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(w_rad))
    if angle < 1e-15:
        return np.eye(3)
    k = skew((w_rad / angle)[None])[0]
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def rotation_to_vector(rotation: np.ndarray) -> np.ndarray:
    angle = np.arccos(np.clip((np.trace(rotation) - 1) / 2, -1.0, 1.0))
    if angle < 1e-12:
        return np.zeros(3)
    axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]])
    return axis / (2 * np.sin(angle)) * angle


def kabsch(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t minimising |R source + t - target| (rows are points)."""
    cs, ct = source.mean(axis=0), target.mean(axis=0)
    u, _, vt = np.linalg.svd((source - cs).T @ (target - ct))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return rotation, ct - rotation @ cs


def _r_factor(matrix: np.ndarray) -> np.ndarray:
    """R of matrix = Q R."""
    return np.linalg.qr(matrix, mode="r")  # type: ignore[return-value]  # numpy stubs: QRResult in any mode


@dataclass(frozen=True)
class Estimate:
    """A geometry and the tracker's frame in the robot frame (identity when not identified)."""

    geometry: Geometry
    tracker_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    tracker_translation_mm: np.ndarray = field(default_factory=lambda: np.zeros(3))
    corrections: Corrections = NONE
    setup: dict[str, float] = field(default_factory=dict)  # the setup's unknowns (setups.py), by name


class Jacobian:
    """d residual / d unknown, kept in blocks of poses, each (3, n_unknowns, n_block): every row whole.

    Poses last is the layout the model's reverse-mode derivatives come in; the normal matrix
    J^T W J is then a sum of small matrix products per block, and the whole Jacobian is never
    copied into one dense matrix (its R factor comes from a QR per block).
    """

    def __init__(self, blocks: list[np.ndarray], normals: list[np.ndarray] | None = None,
                 prior: bool = False) -> None:
        self.blocks = blocks
        self.bounds = np.cumsum([0] + [b.shape[2] for b in blocks])
        self._normals = normals  # each block's J^T J, when computed beside it
        self.prior = prior  # the last block is the prior's rows, not data

    def with_prior(self, block: np.ndarray) -> Jacobian:
        return Jacobian(self.blocks + [block],
                        None if self._normals is None else self._normals + [self.block_normal(block)], prior=True)

    @staticmethod
    def block_normal(block: np.ndarray) -> np.ndarray:
        return sum(axis @ axis.T for axis in block)

    @property
    def n_unknowns(self) -> int:
        return self.blocks[0].shape[1]

    def _split(self, per_pose: np.ndarray) -> list[np.ndarray]:
        return [per_pose[a:b] for a, b in zip(self.bounds[:-1], self.bounds[1:])]

    def normal(self, weights: np.ndarray | None = None, data_only: bool = False) -> np.ndarray:
        """J^T W J, W the per-pose weights (1 when None); ``data_only``: without the prior's rows."""
        count = len(self.blocks) - (1 if data_only and self.prior else 0)
        if weights is None:
            normals = self._normals or [self.block_normal(block) for block in self.blocks]
            return cast(np.ndarray, sum(normals[:count]))  # count >= 1: an array, never sum()'s start 0
        return sum(axis @ (w * axis).T for block, w in list(zip(self.blocks, self._split(weights)))[:count]
                   for axis in block)

    def gradient(self, weights: np.ndarray | None, residual: np.ndarray) -> np.ndarray:
        """J^T W r for residuals (N, 3), W the per-pose weights (1 when None)."""
        if weights is None:
            return sum(axis @ r for block, res in zip(self.blocks, self._split(residual))
                       for axis, r in zip(block, res.T))
        return sum(axis @ (w * r) for block, w, res in zip(self.blocks, self._split(weights), self._split(residual))
                   for axis, r in zip(block, res.T))

    def triangle(self, with_prior: bool = False) -> np.ndarray:
        """R of J = Q R (n_unknowns square): J's singular values, right singular vectors and column
        norms, from a QR of each axis of each block and one of their stacked R factors. The R of
        some of J's columns is that of the same columns of this R (Q is orthogonal). The data's
        rows only (what the data see), unless ``with_prior`` (the problem the fit solves)."""
        blocks = self.blocks[:-1] if self.prior and not with_prior else self.blocks
        axes = [axis for block in blocks for axis in block]
        factors = list(_POOL.map(lambda axis: _r_factor(axis.T), axes)) if len(axes) > 3 else \
            [_r_factor(axis.T) for axis in axes]
        return factors[0] if len(factors) == 1 else _r_factor(np.vstack(factors))

    def per_pose(self) -> np.ndarray:
        """(N, 3, n_unknowns), the data's rows (not the prior's)."""
        return np.concatenate([b.transpose(2, 0, 1) for b in (self.blocks[:-1] if self.prior else self.blocks)])

    def per_pose_of(self, poses: np.ndarray) -> np.ndarray:
        """(len(poses), 3, n_unknowns) for some poses only (a sample of a large data set)."""
        poses = np.asarray(poses)
        out = np.empty((len(poses), 3, self.n_unknowns))
        for block, start, end in zip(self.blocks, self.bounds[:-1], self.bounds[1:]):
            inside = (poses >= start) & (poses < end)
            out[inside] = block[:, :, poses[inside] - start].transpose(2, 0, 1)
        return out


class Problem:
    """Residuals (predicted - measured, mm) and their Jacobian by every unknown, for a data set."""

    def __init__(self, data: PoseData, identify_tracker: bool = False, terms: tuple[str, ...] = (),
                 setups: Setups | None = None, prior: bool = True) -> None:
        if data.points_mm is None and not data.has_setups:
            raise CalibrationError("calibration needs measured points (x_mm,y_mm,z_mm), contacts or holes (surface)")
        if identify_tracker and not data.is_point.any():
            raise CalibrationError("the tracker frame needs measured points: these data have none")
        unknown = [t for t in terms if t not in TERMS]
        if unknown:
            raise CalibrationError(f"unknown term(s): {', '.join(unknown)} (known: {', '.join(TERMS)})")
        if identify_tracker and "tilt" in terms:
            raise CalibrationError("the base tilt and the tracker frame are the same rotation: identify one of them")
        self.data = data
        self.identify_tracker = identify_tracker
        self.terms = tuple(t for t in TERMS if t in terms)
        self.correction_names: tuple[str, ...] = tuple(n for t in self.terms for n in TERMS[t])
        self.setup = SetupModel(setups or Setups(), data) if data.has_setups else None
        self.setup_names: tuple[str, ...] = self.setup.names if self.setup else ()
        self.names: tuple[str, ...] = (NAMES + self.correction_names + (TRACKER_NAMES if identify_tracker else ())
                                       + self.setup_names)
        # What each pose's prediction is compared with: its point; a contact's or hole's residual is 0.
        self.measured = np.zeros((len(data), 3)) if data.points_mm is None else np.nan_to_num(data.points_mm)
        self.measurements = data.measurements
        self.n_poses = len(data)
        # The weak prior toward nominal: residual rows after the poses', one per geometry name and
        # term (``prior=False``: the data's own information, for studies of what they see).
        self.prior = prior
        self.prior_weights = PRIOR_SCALE_MM / np.array([PRIOR_SIGMA[kind_of(n)] for n in NAMES]
                                                       + [PRIOR_CORRECTION_DEG] * len(self.correction_names)) \
            if self.prior else None

    def setup_rows(self) -> np.ndarray:
        """The setup poses in the order ``SetupModel`` takes them: contacts, holes, then views."""
        return np.concatenate([self.setup.contacts, self.setup.holes, self.setup.views]) if self.setup \
            else np.zeros(0, dtype=int)

    def vector(self, estimate: Estimate) -> np.ndarray:
        """Every unknown's value in the units of its name (the tracker rotation as a rotation
        vector in degrees), in the order of ``names``."""
        parts = [estimate.geometry.values, np.array([estimate.corrections[n] for n in self.correction_names])]
        if self.identify_tracker:
            parts += [estimate.tracker_translation_mm, np.degrees(rotation_to_vector(estimate.tracker_rotation))]
        parts.append(np.array([estimate.setup[n] for n in self.setup_names]))
        return np.concatenate(parts)

    @overload
    def predict(self, estimate: Estimate, data: PoseData | None = None,
                derivatives: Literal[False] = False) -> tuple[np.ndarray, None]: ...
    @overload
    def predict(self, estimate: Estimate, data: PoseData | None = None, *,
                derivatives: Literal[True]) -> tuple[np.ndarray, Jacobian]: ...
    @overload
    def predict(self, estimate: Estimate, data: PoseData | None = None,
                derivatives: bool = False) -> tuple[np.ndarray, Jacobian | None]: ...

    def predict(self, estimate: Estimate, data: PoseData | None = None,
                derivatives: bool = False) -> tuple[np.ndarray, Jacobian | None]:
        """Each pose's prediction: its tracker point; for a contact or a hole, its residual."""
        if self.setup is not None and data is None:
            return self._predict_with_setups(estimate, derivatives)
        return self._predict(estimate, data or self.data, derivatives)

    def _predict_with_setups(self, estimate: Estimate, derivatives: bool) -> tuple[np.ndarray, Jacobian | None]:
        """Setup data are hundreds of poses, not millions: one block, assembled from the model frame."""
        assert self.setup is not None  # predict() comes here only with setups
        robot, model_block = self._predict(estimate, self.data, derivatives, model_frame=True)
        n_model = len(NAMES) + len(self.correction_names)
        out = np.zeros_like(robot)
        points = self.data.is_point
        rt = estimate.tracker_rotation.T
        out[points] = (robot[points] - estimate.tracker_translation_mm) @ rt.T
        rows = self.setup_rows()
        ahead, d_ahead = self._effector_ahead(estimate, robot, model_block) if len(self.setup.views) else (None, None)
        residual, d_tool = self.setup.residuals(robot[rows], estimate.setup, ahead)
        out[rows] = residual
        if not derivatives:
            return out, None
        assert model_block is not None  # asked for with the derivatives
        block = np.zeros((3, len(self.names), len(robot)))
        block[:, :n_model, points] = np.tensordot(rt, model_block[:, :, points], axes=(1, 0))
        if self.identify_tracker:
            block[:, n_model:n_model + 3, points] = -rt[:, :, None]
            block[:, n_model + 3:n_model + 6, points] = skew(out[points]).transpose(1, 2, 0) * DEG
        block[:, :n_model, rows] = np.einsum("mij,jkm->ikm", d_tool, model_block[:, :, rows])
        if d_ahead is not None:  # a view's marker turns with the effector's tilt, which the arm's unknowns move
            assert ahead is not None  # with d_ahead
            views = self.setup.views
            by_ahead = self.setup.view_model.d_ahead(robot[views], estimate.setup, ahead)  # type: ignore[union-attr]
            block[:, :n_model, views] += np.einsum("mij,jkm->ikm", by_ahead, d_ahead)
        first = len(self.names) - len(self.setup_names)
        block[:, first:, rows] = self.setup.d_unknowns(robot[rows], estimate.setup, ahead).transpose(1, 2, 0)
        return out, Jacobian([block], [Jacobian.block_normal(block)])

    def _effector_ahead(self, estimate: Estimate, robot: np.ndarray,
                        model_block: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        """At the camera's views, the effector's forward direction in the model (what a part fixed to
        the suction cup turns with), (V, 3), and with ``model_block`` its derivative by the model's
        unknowns, (3, n_model, V): the tool point is linear in ``tool_forward_mm``, so the direction
        is the tool point of a 1 mm longer tool less this one, and so its derivative."""
        assert self.setup is not None  # views are setup data
        views = self.setup.views
        longer = replace(estimate, geometry=estimate.geometry.with_values(
            tool_forward_mm=estimate.geometry["tool_forward_mm"] + 1.0))
        ahead, block = self._predict(longer, self.data.subset(views), model_block is not None, model_frame=True)
        if model_block is None:
            return ahead - robot[views], None
        assert block is not None  # asked for
        return ahead - robot[views], block - model_block[:, :, views]

    @overload
    def _predict(self, estimate: Estimate, data: PoseData, derivatives: bool,
                 model_frame: Literal[False] = False) -> tuple[np.ndarray, Jacobian | None]: ...
    @overload
    def _predict(self, estimate: Estimate, data: PoseData, derivatives: bool,
                 model_frame: Literal[True]) -> tuple[np.ndarray, np.ndarray | None]: ...

    def _predict(self, estimate: Estimate, data: PoseData, derivatives: bool,
                 model_frame: bool = False) -> tuple[np.ndarray, Jacobian | np.ndarray | None]:
        """Tracker points (and their Jacobian); ``model_frame``: the model's tool points and their
        (3, n_model, N) derivatives by the model's unknowns, before any tracker frame."""
        angles = data.angles_deg
        size = block_size(len(angles))
        starts = range(0, len(angles), size)
        rt = estimate.tracker_rotation.T
        n_params = len(NAMES)

        corrections = estimate.corrections
        body = [(k, name) for k, name in enumerate(self.correction_names) if name in BODY_NAMES]
        joint_terms = [(k, name) for k, name in enumerate(self.correction_names) if name not in BODY_NAMES]
        tilt = corrections.tilt_rotation()
        n_corr = len(self.correction_names)

        def solve(start: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
            """One block's points and, with derivatives, its Jacobian block and that block's J^T J."""
            readings = angles[start:start + size]
            joints = corrections.joints(readings) if corrections.any else readings
            try:
                base, left, right = joints.T
                solution = vector_loop.solve(estimate.geometry, base, left, right, derivatives=derivatives)
            except LoopClosureError as error:
                pose = start + error.poses[0]
                raise CalibrationError(f"the model cannot close for pose {pose} (data row {pose + 2}): "
                                       f"{error}") from None
            robot = solution.tool @ tilt.T if corrections.tilted else solution.tool
            points = robot if model_frame else (robot - estimate.tracker_translation_mm) @ rt.T
            if not derivatives:
                return points, None, None
            d_rigid = solution.d_tool_by_axis
            assert d_rigid is not None  # solved with derivatives
            if n_corr:
                block = np.empty((3, n_params + n_corr, len(points)))
                block[:, :n_params] = d_rigid[:, :n_params]
                columns = corrections.joint_columns(readings)
                for k, name in joint_terms:  # d tool / d joint (mm/deg) times d joint / d value
                    joint, slope = columns[name]
                    block[:, n_params + k] = d_rigid[:, n_params + joint] * slope
                for k, _ in body:  # written below; np.empty's leftovers must not reach the products
                    block[:, n_params + k] = 0.0
            else:
                block = d_rigid[:, :n_params]
            if corrections.tilted:
                block = np.tensordot(tilt, block, axes=(1, 0))
            if body:
                by_name = corrections.body_columns(solution.tool)
                for k, name in body:
                    block[:, n_params + k] = by_name[name].T
            n_model = n_params + n_corr
            if model_frame:
                return robot, block, None
            if not self.identify_tracker:
                block = np.tensordot(rt, block, axes=(1, 0)) if np.any(rt != np.eye(3)) else block
            else:
                model_block = block
                block = np.empty((3, len(self.names), len(points)))
                block[:, :n_model] = np.tensordot(rt, model_block, axes=(1, 0))
                block[:, n_model:n_model + 3] = -rt[:, :, None]
                block[:, n_model + 3:] = skew(points).transpose(1, 2, 0) * DEG
            # The block's J^T J while it is in cache, on this block's thread.
            return points, block, Jacobian.block_normal(block)

        # numpy releases the GIL, so threads use every core; blocks keep the temporaries in cache.
        parts = list(_POOL.map(solve, starts)) if len(starts) > 1 else [solve(0)]
        points = np.concatenate([p[0] for p in parts]) if len(parts) > 1 else parts[0][0]
        if model_frame:
            return points, np.concatenate([p[1] for p in parts], axis=2) if derivatives else None
        # With derivatives every block and its normal are there.
        return points, Jacobian(cast(list[np.ndarray], [p[1] for p in parts]),
                                cast(list[np.ndarray], [p[2] for p in parts])) if derivatives else None

    @overload
    def residuals(self, estimate: Estimate, derivatives: Literal[False] = False) -> tuple[np.ndarray, None]: ...
    @overload
    def residuals(self, estimate: Estimate, derivatives: Literal[True]) -> tuple[np.ndarray, Jacobian]: ...

    def residuals(self, estimate: Estimate, derivatives: bool = False) -> tuple[np.ndarray, Jacobian | None]:
        """(N, 3) residuals and, when asked, their Jacobian."""
        points, jac = self.predict(estimate, derivatives=derivatives)
        residual = points - self.measured
        if not self.prior:
            return residual, jac
        # (value - nominal) / sigma_prior in units of PRIOR_SCALE_MM: a Gaussian prior for data of that
        # noise, on the geometry and the terms (nominal 0: no term). The terms' columns follow the
        # geometry's in ``names``, so row k is unknown k.
        count = len(NAMES) + len(self.correction_names)
        deviation = np.concatenate([estimate.geometry.values - Geometry.nominal().values,
                                    [estimate.corrections[n] for n in self.correction_names]])
        prior = np.zeros((count, 3))
        prior[:, 0] = deviation * self.prior_weights
        if jac is not None:
            block = np.zeros((3, len(self.names), count))
            block[0, np.arange(count), np.arange(count)] = self.prior_weights
            jac = jac.with_prior(block)
        return np.vstack([residual, prior]), jac

    def step(self, estimate: Estimate, delta: np.ndarray) -> Estimate:
        """Apply an update given in the units of the names."""
        n, c = len(NAMES), len(self.correction_names)
        geometry = Geometry(estimate.geometry.values + delta[:n])
        corrections = estimate.corrections
        if c:
            corrections = corrections.with_values(**{name: corrections[name] + float(d)
                                                     for name, d in zip(self.correction_names, delta[n:n + c])})
        first = len(self.names) - len(self.setup_names)
        setup = {name: estimate.setup[name] + float(d) for name, d in zip(self.setup_names, delta[first:])}
        if not self.identify_tracker:
            return replace(estimate, geometry=geometry, corrections=corrections, setup=setup)
        t = n + c
        rotation = estimate.tracker_rotation @ rotation_from_vector(delta[t + 3:t + 6] * DEG)
        return Estimate(geometry, rotation, estimate.tracker_translation_mm + delta[t:t + 3], corrections, setup)

    def initial_estimate(self, geometry: Geometry | None = None, corrections: Corrections = NONE) -> Estimate:
        """Nominal geometry (no corrections); with tracker identification, the frame that best
        aligns that model."""
        geometry = geometry or Geometry.nominal()
        setup: dict[str, float] = {}
        robot = None
        if self.setup is not None or self.identify_tracker:
            robot, _ = self._predict(Estimate(geometry, corrections=corrections), self.data, False, model_frame=True)
        if self.setup is not None:  # the surfaces and placements that best fit this model
            assert robot is not None  # predicted above
            setup = self.setup.initial_values(robot[self.setup_rows()])
        if not self.identify_tracker:
            return Estimate(geometry, corrections=corrections, setup=setup)
        # The tracker frame needs measured points (refused in __init__ otherwise).
        assert robot is not None and self.data.points_mm is not None
        points = self.data.is_point
        rotation, translation = kabsch(self.data.points_mm[points], robot[points])
        return Estimate(geometry, rotation, translation, corrections, setup)
