"""The arm calibrated from what a webcam sees (``swiftpro_calibration/camera_views.py``), against a
tracker on the same poses: the simulated arm with its unmodelled errors and a hobby wrist servo,
a 1280x720 webcam at another stand per run (0.42-0.58 m away, nobody tells the fit where), a 35 mm
marker on a holder on the suction cup, every view rendered and detected by OpenCV. The fit takes
the views (and 30 tip-switch contacts on the table) through the one pipeline (``calibrate``: terms
by held-out error, k-fold verdict).

Printed per arm:
- the tool-point error over the volume in view (2000 poses, exact angles, after the best rigid
  alignment: neither the camera nor the tracker-free data define the base's own frame): nominal,
  from the camera, from a tracker at the same poses (0.02 mm);
- the camera's pose against its truth in the model's frame as the arm realizes it (the truth carried
  in by the best rigid alignment of the calibrated model's tool points to the true ones at the
  views' poses: no camera sees the base's own zero turn or height), and its stated 1-sigma given
  the model (``camera_pose_covariance``): covered when within 3 sigma;
- a pick at a pixel: 50 points of the table in view, each pixel taken to the table (the fitted
  camera and the fitted table, the switch's travel added) and the tool sent there by the
  calibrated model: where the true tip lands, horizontally and in height, against the true table
  point the pixel shows;
- the moved-camera test (``camera_moved``): its F on the still camera's views, and on the same views
  with the camera knocked by 0.5 mm and 0.05 deg once 40 % are taken (refused, and at that view?);
- the time to render and detect the views and to fit.

    .venv/bin/python benchmarks/bench_camera_calibration.py [views]
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_calibration import arm

from swiftpro_calibration.camera_moved import CameraShift, camera_shift_of
from swiftpro_calibration.camera_views import camera_pose_covariance, camera_to_base, views_data
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.pipeline import calibrate
from swiftpro_calibration.problem import Estimate, Problem, kabsch, rotation_to_vector
from swiftpro_calibration.setups import Setups
from swiftpro_calibration.solver import FitOptions, fit
from swiftpro_ros.camera.detection import detect
from swiftpro_ros.camera.marker import MarkerSpec
from swiftpro_ros.camera.pinhole import inverse, pixel_on_plane, project
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.kinematics import plausibility
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim import scene as sc
from swiftpro_ros.sim.camera import Imaging, SimulatedCamera
from swiftpro_ros.sim.camera_scene import (
    MARKER_HEIGHT_MM,
    WEBCAM,
    WristServo,
    camera_pose,
    knock,
    true_marker_poses,
    views_in_view,
)
from swiftpro_ros.sim.unmodelled import drawn

SCENE = sc.Scene()
SETUPS = Setups.from_dict({"surfaces": {"table": {}}, "camera": {"marker_height_mm": MARKER_HEIGHT_MM}})
TIP_TRAVEL_MM = 1.0  # the cup's travel before the switch closes, as a ruler tells it (the simulated cup's is 1.2)
SPEC = MarkerSpec(side_mm=35.0)


def shift_at(data: PoseData, result) -> CameraShift:
    """The moved-camera test at a fit of ``data`` (``camera_moved``)."""
    shift = camera_shift_of(data, FitOptions(setups=SETUPS), result)
    assert shift is not None  # hundreds of timed views
    return shift


def calibrated(data: PoseData, options: FitOptions):
    with tempfile.TemporaryDirectory() as folder:
        return calibrate(data, options, Path(folder) / "calibration.yaml", folds=5)


def aligned(estimate: Estimate, exact: np.ndarray, truth_points: np.ndarray) -> tuple[float, np.ndarray]:
    """The tool-point RMS error after the best rigid alignment, and that alignment (model -> truth, 4x4)."""
    model, _ = Problem(PoseData(exact, np.zeros_like(exact))).predict(
        Estimate(estimate.geometry, corrections=estimate.corrections))
    rotation, translation = kabsch(model, truth_points)
    error = np.linalg.norm(model @ rotation.T + translation - truth_points, axis=1)
    alignment = np.eye(4)
    alignment[:3, :3], alignment[:3, 3] = rotation, translation
    return float(np.sqrt(np.mean(error ** 2))), alignment


def table_in_view(truth_camera: np.ndarray, rng: np.random.Generator, count: int) -> np.ndarray:
    """True table points (mm) the arm can reach and the camera sees."""
    xy = sc.table_targets(4 * count, rng, heading_deg=(-55.0, 55.0))
    points = np.column_stack([xy, SCENE.table.z(xy[:, 0], xy[:, 1])])
    pixels = project(WEBCAM, inverse(truth_camera), points)
    seen = np.isfinite(pixels).all(axis=1) & (pixels[:, 0] > 10) & (pixels[:, 0] < WEBCAM.width - 10) \
        & (pixels[:, 1] > 10) & (pixels[:, 1] < WEBCAM.height - 10)
    return points[seen][:count]


def picks(result, truth: Geometry, errors, truth_camera: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """(N, 2) horizontal and vertical error of where the true tip lands for each target's pixel."""
    values = result.estimate.setup
    slopes, height = SETUPS.plane("table", values)
    normal = np.array([-slopes[0], -slopes[1], 1.0]) / np.sqrt(1.0 + slopes @ slopes)
    surface = np.array([0.0, 0.0, height]) + TIP_TRAVEL_MM * normal  # the contacts' plane is the switch's
    pixels = project(WEBCAM, inverse(truth_camera), targets)
    seen = pixel_on_plane(WEBCAM, camera_to_base(values), pixels, surface, normal)
    model = ArmModel(calibration=result.estimate.geometry, corrections=result.estimate.corrections)
    out = []
    for point, target in zip(seen - TIP_TRAVEL_MM * normal, targets):  # pressed as a contact was
        readings = model.readings_for(*point)
        tip = sc.true_tool(truth, errors, errors.joint_from_reading(readings)[None])[0]
        pressed = target - TIP_TRAVEL_MM * SCENE.table.normal()
        out.append((np.linalg.norm((tip - pressed)[:2]), (tip - pressed)[2]))
    return np.array(out)


def run(kind: str, seed: int, scale: float, views: int) -> dict | None:
    truth, errors = arm(kind, seed, scale), drawn(seed)
    if plausibility.problems(truth, toggle_slack_mm=0.0):
        return None  # the drawn truth would jam in its own workspace: no arm
    truth_camera = camera_pose(seed)
    camera = SimulatedCamera(WEBCAM, truth_camera, SPEC, Imaging(seed=seed))
    joints, wrist = views_in_view(views, seed, camera_to_base=truth_camera)
    order = np.random.default_rng(seed).permutation(len(joints))  # the fit must not care
    joints, wrist = joints[order], wrist[order]
    began = time.perf_counter()
    poses = true_marker_poses(truth, joints, errors, wrist, WristServo.drawn(seed))
    detections = [detect(camera.render(pose), WEBCAM, SPEC) for pose in poses]
    seen_s = time.perf_counter() - began
    readings = sc.readings_of(joints, errors)
    rng = np.random.default_rng(500 + seed)
    contacts = sc.contact_visits(truth, SCENE, "table", sc.table_targets(30, rng, heading_deg=(-55.0, 55.0)),
                                 errors, seed)
    table = PoseData(contacts.angles_deg, None, contacts.surface, contacts.grid_mm, contacts.template)
    taken = np.arange(len(detections), dtype=float)  # a view a second, in the (shuffled) order above
    data = views_data(readings, wrist, detections, taken).joined(table)
    began = time.perf_counter()
    done = calibrated(data, FitOptions(setups=SETUPS))
    fit_s = time.perf_counter() - began
    still = shift_at(data, done.result)
    # The same views with the camera knocked by 0.5 mm and 0.05 deg once 40 % of them are taken.
    after = int(0.4 * len(detections))
    knocked = SimulatedCamera(WEBCAM, truth_camera @ knock(0.5, 0.05, 70_000 + seed), SPEC, Imaging(seed=seed))
    moved = detections[:after] + [detect(knocked.render(pose), WEBCAM, SPEC) for pose in poses[after:]]
    moved_data = views_data(readings, wrist, moved, taken).joined(table)
    knocked_shift = shift_at(moved_data, fit(moved_data, FitOptions(setups=SETUPS)))
    tracked = PoseData(readings, sc.true_tool(truth, errors, joints)
                       + np.random.default_rng(seed).normal(0.0, 0.02, joints.shape))
    tracker = calibrated(tracked, FitOptions())
    test, _ = views_in_view(2000, 900 + seed, camera_to_base=truth_camera)
    exact, truth_points = test + errors.encoder_error_deg(test), sc.true_tool(truth, errors, test)
    nominal, _ = aligned(Estimate(Geometry.nominal()), exact, truth_points)
    by_camera, _ = aligned(done.result.estimate, exact, truth_points)
    by_tracker, _ = aligned(tracker.result.estimate, exact, truth_points)
    fitted = camera_to_base(done.result.estimate.setup)
    _, alignment = aligned(done.result.estimate, readings, sc.true_tool(truth, errors, joints))
    truth_in_model = inverse(alignment) @ truth_camera
    position_error = fitted[:3, 3] - truth_in_model[:3, 3]
    turn_error = np.degrees(rotation_to_vector(fitted[:3, :3] @ truth_in_model[:3, :3].T))
    sigma = np.sqrt(np.diag(camera_pose_covariance(done.result.free, done.result.covariance,
                                                   done.result.estimate.setup)))
    landed = picks(done.result, truth, errors, truth_camera, table_in_view(truth_camera, rng, 50))
    return {"found": int(sum(d is not None for d in detections)), "views": len(detections), "nominal": nominal,
            "camera": by_camera, "tracker": by_tracker, "position": float(np.linalg.norm(position_error)),
            "turn": float(np.linalg.norm(turn_error)), "sigma_mm": float(np.linalg.norm(sigma[:3])),
            "sigma_deg": float(np.linalg.norm(sigma[3:])),
            "covered": bool(np.all(np.abs(np.concatenate([position_error, turn_error])) <= 3 * sigma)),
            "pick_xy": float(np.sqrt(np.mean(landed[:, 0] ** 2))), "pick_xy_max": float(landed[:, 0].max()),
            "pick_z": float(np.sqrt(np.mean(landed[:, 1] ** 2))), "seen_s": seen_s, "fit_s": fit_s,
            "still_f": still.statistic, "knocked_f": knocked_shift.statistic, "threshold": still.threshold,
            "knocked_found": knocked_shift.moved and abs(knocked_shift.after - after) <= after // 10,
            "terms": ",".join(done.result.terms) or "none"}


def main(views: int) -> None:
    print(f"the arm from a webcam's views: {views} views rendered and detected, 30 table contacts; a tracker at the "
          "same poses beside it; tool-point error over 2000 poses in view after the best rigid alignment")
    rows = []
    arms = (("normal", 1.0, range(1, 6)), ("normal", 4.0, range(1, 4)), ("shaped", 3.0, range(1, 3)))
    for kind, scale, seeds in arms:
        for seed in seeds:
            row = run(kind, seed, scale, views)
            if row is None:
                print(f"  {kind} x{scale:g} seed {seed}: jams in its own workspace (left out)")
                continue
            rows.append(row)
            print(f"  {kind} x{scale:g} seed {seed}: marker found in {row['found']}/{row['views']}; tool point "
                  f"{row['nominal']:.3f} -> camera {row['camera']:.3f} mm, tracker {row['tracker']:.3f} mm "
                  f"({row['camera'] / row['tracker']:.1f}x); camera pose {row['position']:.3f} mm, {row['turn']:.4f} "
                  f"deg off (stated {row['sigma_mm']:.3f} mm, {row['sigma_deg']:.4f} deg; covered: {row['covered']}); "
                  f"pick at a pixel {row['pick_xy']:.3f} mm across (max {row['pick_xy_max']:.3f}), "
                  f"{row['pick_z']:.3f} mm in height; terms {row['terms']}; views {row['seen_s']:.1f} s, "
                  f"fit {row['fit_s']:.1f} s; camera-moved test F {row['still_f']:.1f} still, "
                  f"{row['knocked_f']:.1f} knocked 0.5 mm 0.05 deg (refused at 40 %: {row['knocked_found']}; "
                  f"threshold {row['threshold']:.1f})")
            sys.stdout.flush()
    ratio = np.array([r["camera"] / r["tracker"] for r in rows])
    print(f"  camera / tracker: median {np.median(ratio):.2f}x, worst {ratio.max():.2f}x over {len(rows)} arms; "
          f"camera pose within {max(r['position'] for r in rows):.3f} mm and {max(r['turn'] for r in rows):.4f} deg, "
          f"covered by 3 sigma in {sum(r['covered'] for r in rows)} of {len(rows)}; pick at a pixel worst "
          f"{max(r['pick_xy_max'] for r in rows):.3f} mm across, "
          f"{max(r['pick_z'] for r in rows):.3f} mm RMS in height; camera-moved test: still cameras F at most "
          f"{max(r['still_f'] for r in rows):.1f}, knocked ones at least {min(r['knocked_f'] for r in rows):.1f} "
          f"(found where knocked in {sum(r['knocked_found'] for r in rows)} of {len(rows)}), threshold about "
          f"{np.median([r['threshold'] for r in rows]):.1f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 240)
