"""The webcam's first figures: how well one rendered 1280x720 view fixes the tool's marker.

Views of a 30-40 mm ArUco marker 0.4-0.6 m from the camera, turned up to ~35 degrees off facing it,
rendered by the simulated camera (lens distortion, defocus, uneven light, noise) and found by
OpenCV's detector with this project's edge-line corners (camera/detection.py). Printed: the corners'
error against where they truly project (rms, and the bias outwards), the marker's position error
per camera axis against the uncertainty each detection states (z-scores: 1 means the stated
sigma is the error's), and the time to render and to detect a view.

    .venv/bin/python benchmarks/bench_camera_detection.py [views]
"""
from __future__ import annotations

import sys
import time

import numpy as np

from swiftpro_ros.camera.detection import detect
from swiftpro_ros.camera.marker import MarkerSpec
from swiftpro_ros.camera.pinhole import inverse, looking_at, rotation_from_vector, transform
from swiftpro_ros.sim.camera import Imaging, SimulatedCamera
from swiftpro_ros.sim.camera_scene import WEBCAM


def main(views: int) -> None:
    rng = np.random.default_rng(2026)
    rows = []
    render_s, detect_s, missed = [], [], 0
    for k in range(views):
        side = rng.uniform(30.0, 40.0)
        target = np.array([rng.uniform(160, 300), rng.uniform(-80, 150), rng.uniform(30, 150)])
        direction = rng.normal(size=3) * [1.0, 1.0, 0.3] + [0.0, -1.0, 0.4]
        eye = target + direction / np.linalg.norm(direction) * rng.uniform(400.0, 600.0)
        camera = SimulatedCamera(WEBCAM, looking_at(eye, target + rng.normal(0, 30, 3)), MarkerSpec(side_mm=side),
                                 Imaging(seed=k))
        z = (eye - target) / np.linalg.norm(eye - target)
        x = np.cross([0.0, 0.0, 1.0], z)
        x /= np.linalg.norm(x)
        pose = transform(rotation_from_vector(rng.normal(0, 0.35, 3)) @ np.column_stack([x, np.cross(z, x), z]), target)
        start = time.perf_counter()
        picture = camera.render(pose)
        render_s.append(time.perf_counter() - start)
        start = time.perf_counter()
        found = detect(picture, WEBCAM, camera.spec)
        detect_s.append(time.perf_counter() - start)
        if found is None:
            missed += 1
            continue
        truth = camera.corners_px(pose)
        radial = (truth - truth.mean(axis=0)) / np.linalg.norm(truth - truth.mean(axis=0), axis=1)[:, None]
        error = found.marker_in_camera[:3, 3] - (inverse(camera.camera_to_base) @ pose)[:3, 3]
        rows.append((np.sqrt(np.mean((found.corners_px - truth) ** 2)),
                     np.mean(np.sum((found.corners_px - truth) * radial, axis=1)), *error, *(error / found.sigma_mm),
                     *found.sigma_mm))
    table = np.array(rows)
    print(f"views: {views}, marker found in {len(rows)} ({missed} missed)")
    print(f"corners: rms {np.sqrt(np.mean(table[:, 0] ** 2)):.3f} px, bias outwards {np.mean(table[:, 1]):+.3f} px")
    for axis, name in enumerate(("x (image right)", "y (image down)", "z (depth)")):
        print(f"position {name:16s}: rms error {np.sqrt(np.mean(table[:, 2 + axis] ** 2)):.3f} mm, "
              f"stated sigma median {np.median(table[:, 8 + axis]):.3f} mm, "
              f"z-score rms {np.sqrt(np.mean(table[:, 5 + axis] ** 2)):.2f}")
    print(f"render {1e3 * np.median(render_s):.1f} ms, detect {1e3 * np.median(detect_s):.1f} ms (median per view)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
