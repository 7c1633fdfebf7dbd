"""Where the camera is, from rendered views of the tool's marker (camera/hand_eye.py): 10 runs, each
with other tool points, another order and other noise; a 1280x720 webcam 0.47 m from the working
volume, a 35 mm marker on a holder 20 mm ahead of the tool point (its height given, as measured).

Printed per run and over the runs: the camera's position and rotation error against the truth only
the simulated camera knows, the spread of the fitted pose over the runs, the stated uncertainty
(and whether it covers the error), the marker's offset error, the worst error of a table pixel
taken to the table (64 points over 260 x 320 mm), and the time to fit.

    .venv/bin/python benchmarks/bench_camera_hand_eye.py [runs] [views]
"""
from __future__ import annotations

import sys
import time

import numpy as np

from swiftpro_ros.camera.detection import detect
from swiftpro_ros.camera.hand_eye import View, fit_hand_eye
from swiftpro_ros.camera.marker import MarkerSpec
from swiftpro_ros.camera.pinhole import angle_between_deg, inverse, pixel_on_plane, project
from swiftpro_ros.sim.camera import Imaging, SimulatedCamera
from swiftpro_ros.sim.camera_scene import (
    CAMERA_TO_BASE,
    MARKER_HEIGHT_MM,
    MARKER_ON_TOOL,
    WEBCAM,
    marker_to_base,
    tool_points_in_view,
)


def main(runs: int, count: int) -> None:
    spec = MarkerSpec(side_mm=35.0)
    u, v = np.meshgrid(np.linspace(120.0, 380.0, 8), np.linspace(-160.0, 160.0, 8))
    table = np.column_stack([u.ravel(), v.ravel(), np.zeros(u.size)])
    positions, rows = [], []
    for run in range(runs):
        camera = SimulatedCamera(WEBCAM, CAMERA_TO_BASE, spec, Imaging(seed=100 + run))
        views = [View(tool, heading, detect(camera.render(marker_to_base(tool, heading)), WEBCAM, spec))
                 for tool, heading in tool_points_in_view(count, seed=200 + run)]
        views = [views[k] for k in np.random.default_rng(run).permutation(len(views))]
        start = time.perf_counter()
        fit = fit_hand_eye(views, WEBCAM, spec, MARKER_HEIGHT_MM)
        seconds = time.perf_counter() - start
        error = fit.camera_to_base[:3, 3] - CAMERA_TO_BASE[:3, 3]
        pixels = project(WEBCAM, inverse(CAMERA_TO_BASE), table)
        on_table = pixel_on_plane(WEBCAM, fit.camera_to_base, pixels, np.zeros(3), np.array([0.0, 0.0, 1.0]))
        worst_table = float(np.max(np.linalg.norm(on_table - table, axis=1)))
        covered = bool(np.all(np.abs(error) < 3 * fit.camera_sigma_mm))
        rows.append((np.linalg.norm(error), angle_between_deg(fit.camera_to_base, CAMERA_TO_BASE),
                     np.linalg.norm(fit.camera_sigma_mm), np.linalg.norm(fit.camera_sigma_deg), covered,
                     np.linalg.norm(fit.marker_on_tool[:3, 3] - MARKER_ON_TOOL[:3, 3]), worst_table, seconds,
                     fit.views_used))
        positions.append(fit.camera_to_base[:3, 3])
        print(f"run {run}: {fit.views_used} views; camera {rows[-1][0]:.3f} mm, {rows[-1][1]:.4f} deg off "
              f"(stated {rows[-1][2]:.3f} mm, {rows[-1][3]:.4f} deg; covers: {covered}); marker offset "
              f"{rows[-1][5]:.3f} mm off; table pixel worst {worst_table:.3f} mm; fit {seconds:.2f} s")
    table_rows = np.array(rows, dtype=float)
    spread = np.std(np.array(positions), axis=0)
    print(f"over {runs} runs: camera error max {table_rows[:, 0].max():.3f} mm / {table_rows[:, 1].max():.4f} deg; "
          f"spread (sd per axis) {np.array2string(spread, precision=3)} mm; stated sigma covers the truth in "
          f"{int(table_rows[:, 4].sum())} of {runs}; table pixel worst {table_rows[:, 6].max():.3f} mm; "
          f"fit {np.median(table_rows[:, 7]):.2f} s median")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10, int(sys.argv[2]) if len(sys.argv) > 2 else 24)
