"""What accuracy to expect from a calibration, and where: the tool position's uncertainty predicted
from the parameters' covariance (first order), over the poses the data had and over everything the
firmware lets the arm reach; and where the calibration extrapolates (outside the sampled region:
``kinematics/region.py``).

It is the part of the error the noise leaves in the parameters; what the model does not hold (a
real arm's unmodelled errors) comes on top and shows in the held-out figure instead.

Contacts and holes define no external frame: where the base's zero or the shoulder's height is,
they cannot say, and the prior alone holds those (to millimetres). That is no error of the tool
relative to the table, so for such data the uncertainty is of the tool points up to a rigid motion
of the whole set (the part of each pose's derivatives that a rotation and translation of all poses
together could make is removed): the same measure as the error after the best rigid alignment."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.problem import Estimate, Problem
from swiftpro_calibration.solver import FitResult
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.region import EXTRAPOLATION_DEG, LIMIT_MARGIN_DEG, SampledRegion


@dataclass(frozen=True)
class Accuracy:
    recorded_mm: np.ndarray  # 1-sigma tool-position uncertainty at each recorded pose
    workspace_poses: np.ndarray  # (N, 3) drive angles over the reachable workspace
    workspace_mm: np.ndarray  # 1-sigma uncertainty at each of them
    outside: np.ndarray  # (N,) bool: outside the recorded poses' sampled region (``region.SampledRegion``)
    region: SampledRegion
    rigid_motion_removed: bool = False  # up to a rigid motion of the whole (data without an external frame)

    def lines(self) -> list[str]:
        inside = self.workspace_mm[~self.outside]
        worst = self.workspace_poses[int(np.argmax(self.workspace_mm))]
        frame = ", up to a rigid motion of the whole: these data define no external frame" \
            if self.rigid_motion_removed else ""
        text = [f"predicted tool-position uncertainty (1 sigma, from the parameters' covariance{frame}): "
                f"at the recorded poses RMS {_rms(self.recorded_mm):.4f} mm, max {self.recorded_mm.max():.4f} mm; "
                f"over the reachable workspace RMS {_rms(self.workspace_mm):.4f} mm, max "
                f"{self.workspace_mm.max():.4f} mm (at B {worst[0]:.0f} L {worst[1]:.0f} R {worst[2]:.0f} deg)"]
        share = float(np.mean(self.outside))
        if share > 0:
            text.append(f"  {100 * share:.0f} % of the reachable workspace lies outside the sampled region (arm angles "
                        f"beyond the recorded span, {self.region.span()}, or farther than {EXTRAPOLATION_DEG:g} deg "
                        f"from every recorded pose): there the calibration extrapolates and the held-out figure does "
                        f"not hold (RMS {_rms(self.workspace_mm[self.outside]):.4f} mm predicted there, "
                        f"{_rms(inside) if inside.size else float('nan'):.4f} mm inside); record poses there to "
                        "trust it")
        return text


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values ** 2))) if values.size else float("nan")


def reachable_poses(step_deg: float = 10.0, margin_deg: float = LIMIT_MARGIN_DEG) -> np.ndarray:
    """Drive angles over what the firmware lets the arm reach (base, left, right), the planner's
    margin inside the joints' limits (``region.LIMIT_MARGIN_DEG``): the arm angles at the centres
    of ``step_deg`` cells from there (a row on the margin itself would lie just beyond every data
    set's span), the base every 2 ``step_deg``."""
    b, l, r = np.meshgrid(np.arange(0.0, 180.0 + 1e-9, 2 * step_deg),
                          np.arange(margin_deg + step_deg / 2, firmware.LEFT_MAX_DEG - margin_deg, step_deg),
                          np.arange(margin_deg + step_deg / 2, firmware.RIGHT_MAX_DEG - margin_deg, step_deg),
                          indexing="ij")
    poses = np.stack([b.ravel(), l.ravel(), r.ravel()], axis=1)
    return poses[firmware.within_limits(poses[:, 0], poses[:, 1], poses[:, 2], margin_deg)]


def without_rigid_motion(j: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, 3, n) derivatives of N points less what a rigid motion of all N together could do:
    their least-squares projection onto translations and small rotations about the points' centre."""
    x, y, z = (points - points.mean(axis=0)).T
    motion = np.zeros((len(points), 3, 6))
    motion[:, :, :3] = np.eye(3)
    # omega x p, omega = (wx, wy, wz) in columns 3..5
    motion[:, 0, 4], motion[:, 0, 5] = z, -y
    motion[:, 1, 3], motion[:, 1, 5] = -z, x
    motion[:, 2, 3], motion[:, 2, 4] = y, -x
    flat_motion, flat_j = motion.reshape(-1, 6), j.reshape(-1, j.shape[2])
    coefficients = np.linalg.lstsq(flat_motion, flat_j, rcond=None)[0]
    return (flat_j - flat_motion @ coefficients).reshape(j.shape)


def tool_derivatives(estimate: Estimate, poses: np.ndarray, terms: tuple[str, ...] = (),
                     rigid_motion_removed: bool = False) -> tuple[np.ndarray, tuple[str, ...]]:
    """(N, 3, n) the tool points' derivatives at ``poses`` by the arm model's parameters (geometry and
    ``terms``; not a tracker's frame, which is not the arm's), and their names; ``rigid_motion_removed``:
    of the poses' tool points up to a rigid motion of them all (``without_rigid_motion``)."""
    problem = Problem(PoseData(poses, np.zeros((len(poses), 3))), terms=terms)
    points, jac = problem.predict(Estimate(estimate.geometry, corrections=estimate.corrections), derivatives=True)
    j = jac.per_pose()
    if rigid_motion_removed and len(poses) > 2:
        j = without_rigid_motion(j, points)
    return j, problem.names


def sigma_mm(j: np.ndarray, covariance: np.ndarray) -> np.ndarray:
    """Per pose, sqrt(trace(J C J^T)) of its (3, n) derivatives J and the parameters' covariance C."""
    return np.sqrt(np.maximum(np.einsum("pin,nm,pim->p", j, covariance, j), 0.0))


def uncertainty_mm(result: FitResult, poses: np.ndarray, rigid_motion_removed: bool = False) -> np.ndarray:
    """1-sigma tool-position uncertainty at each pose (``sigma_mm``) from the free parameters of the
    arm's model and their covariance; ``rigid_motion_removed`` as for ``tool_derivatives``."""
    j, names = tool_derivatives(result.estimate, poses, result.terms, rigid_motion_removed)
    free = [name for name in result.free if name in names]
    if result.covariance is None or not free:
        return np.zeros(len(poses))
    index = [result.free.index(name) for name in free]
    # The projection off rigid motions is column by column: taking the columns after it is the same.
    return sigma_mm(j[:, :, [names.index(name) for name in free]], result.covariance[np.ix_(index, index)])


def predicted_accuracy(result: FitResult, recorded: np.ndarray, rigid_motion_removed: bool = False) -> Accuracy:
    """At the recorded poses and over the reachable workspace; ``rigid_motion_removed`` for data
    that define no external frame (contacts and holes only)."""
    workspace = reachable_poses()
    region = SampledRegion.of(recorded)
    return Accuracy(uncertainty_mm(result, recorded, rigid_motion_removed), workspace,
                    uncertainty_mm(result, workspace, rigid_motion_removed), ~region.contains(workspace), region,
                    rigid_motion_removed)
