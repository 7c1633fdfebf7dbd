"""`make demo-camera`: a webcam and a printed marker, as an owner would use them: where the camera
is, the arm calibrated from what it sees, and a pick at a pixel.

1. a simulated arm off nominal with its unmodelled errors, a hobby wrist servo, the table and a
   1280x720 webcam at a stand nobody tells the fit (``swiftpro_sim --camera``: rendered pictures on
   ``image``); 2. the driver and the calibration node; 3. the camera's intrinsics from pictures of
   the ChArUco board (``swiftpro_calibrate intrinsics``); 4. ``swiftpro_camera`` on the pictures;
5. a plan of views facing the camera (its stand about as a tape measure gives it) and tip-switch
   contacts on the table; 6. ``swiftpro collect``; 7. ``swiftpro calibrate`` (the driver takes the
   file); 8. ``swiftpro_camera`` with the calibration: the camera's pose; 9. ``swiftpro pick-pixel``
   at pixels of the table, the simulator's tracker scoring where the tip truly lands against the
   table point each pixel shows. Exits 0 only if the picks land within the issue's millimetre.
"""
from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

from swiftpro_ros.demo import STEP, WARM_UP_MOVES, Session, executable, rms
from swiftpro_ros.demo_tracker_free import prepared_folder, run, scene_demo_parser, slab_targets, start_arm_and_driver
from swiftpro_ros.files import write_atomic
from swiftpro_ros.processes import ChildProcesses

GOAL_MM = 1.0  # a pick at a pixel lands within this of the table point the pixel shows (RMS, across)
MEASURED_TRAVEL_MM = 1.0  # the cup's travel before the switch closes, as a ruler tells it (the simulated one's: 1.2)
LAYOUT = """# The table and the gauge block on it, as the owner describes them (about where: for planning; the
# block's height: the fit uses it); the marker's holder, measured.
surfaces:
  table: {z_mm: -95}
  block: {above: table, height_mm: 25.0, region_mm: [155, -40, 275, 120]}
camera:
  marker_height_mm: -10.0   # the marker's centre below the tool point, by a ruler
"""


def table_pixels(camera_to_base: np.ndarray, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Table points the arm reaches and the camera sees (the simulator's truth: for scoring), and
    the pixels the camera shows them at."""
    from swiftpro_ros.camera.pinhole import inverse, project
    from swiftpro_ros.sim.camera_scene import WEBCAM
    from swiftpro_ros.sim.scene import Scene, table_targets

    rng = np.random.default_rng(seed)
    # On the block's right, where the camera sees the table past it (the simulator draws no block),
    # within the headings and reaches the views were taken at
    xy = table_targets(6 * count, rng, radius_mm=(180.0, 250.0), heading_deg=(-42.0, -22.0),
                       avoid=tuple(Scene().blocks.values()))
    points = np.column_stack([xy, Scene().table.z(xy[:, 0], xy[:, 1])])
    pixels = project(WEBCAM, inverse(camera_to_base), points)
    seen = np.isfinite(pixels).all(axis=1) & (pixels[:, 0] > 40) & (pixels[:, 0] < WEBCAM.width - 40) \
        & (pixels[:, 1] > 40) & (pixels[:, 1] < WEBCAM.height - 40)
    return points[seen][:count], pixels[seen][:count]


def main(argv: list[str] | None = None) -> int:
    parser = scene_demo_parser("swiftpro_demo_camera", __doc__.splitlines()[0], 3.0, "demo-camera-output")
    parser.add_argument("--views", type=int, default=160, help="views of the marker to plan and take")
    parser.add_argument("--contacts", type=int, default=30, help="tip-switch contacts on the table")
    parser.add_argument("--picks", type=int, default=6, help="pixels of the table to pick at")
    parser.add_argument("--goal-mm", type=float, default=GOAL_MM,
                        help=f"the picks' RMS across must be under this, mm (default {GOAL_MM:g}, the issue's)")
    args = parser.parse_args(argv)

    import cv2

    from swiftpro_ros.sim.camera_scene import board_pictures, camera_pose
    from swiftpro_ros.sim.scene import Scene

    out, layout = prepared_folder(args, LAYOUT)
    truth_camera = camera_pose(args.seed)  # the simulator's: for the tape measure's figure and for scoring
    started = time.monotonic()
    with ChildProcesses() as children:
        print(f"{STEP}1. simulated arm ({args.scale:g}x realistic deviations, seed {args.seed}, its unmodelled errors, "
              f"a hobby wrist servo; time {args.time_scale:g}x faster), the table, a webcam at a stand nobody tells "
              "the fit; its tracker only scores", flush=True)
        start_arm_and_driver(children, out, args, layout, "--camera")
        print(f"{STEP}3. the camera's intrinsics from 24 pictures of the ChArUco board", flush=True)
        (out / "board").mkdir()
        for k, picture in enumerate(board_pictures(24, args.seed)):
            cv2.imwrite(str(out / "board" / f"board-{k:02d}.png"), picture)
        print("  " + run("swiftpro_calibrate", "intrinsics", *sorted(str(p) for p in (out / "board").glob("*.png")),
                         "--out", str(out / "camera_info.yaml")).strip())
        print(f"{STEP}4. swiftpro_camera on the pictures", flush=True)
        camera = children.start([executable("swiftpro_camera"), "--ros-args", "-p",
                                 f"camera_info_file:={out / 'camera_info.yaml'}"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        session = Session()
        try:
            session.spin_until(lambda: session.state is not None, 30.0, "SwiftproState_topic")
            stand = truth_camera[:3, 3] + np.random.default_rng(args.seed).normal(0.0, 30.0, 3)
            print(f"{STEP}5. plan: {args.views} views facing a camera at about ({stand[0]:.0f}, {stand[1]:.0f}, "
                  f"{stand[2]:.0f}) mm (a tape measure's figure), {args.contacts} contacts on the table", flush=True)
            print("  " + run("swiftpro_calibrate", "plan", "--surfaces", str(layout), "--contacts", str(args.contacts),
                             "--views", str(args.views), "--camera", *(f"{v:.0f}" for v in stand),
                             "--out", str(out / "plan.csv")).strip().splitlines()[0])
            print(f"{STEP}6. swiftpro collect: each view once the arm is still, each contact probed", flush=True)
            collected = run("swiftpro", "collect", str(out / "plan.csv"), "--out", str(out / "data"),
                            "--timeout", "120", "--wrist-settle", "0.3")
            print("  " + collected.strip().splitlines()[-1])
            print(f"{STEP}7. swiftpro calibrate (the service; the driver takes the file)", flush=True)
            report = run("swiftpro", "calibrate", str(out / "data"), "--out", str(out / "calibration.yaml"))
            said = ("the camera (", "calibration of", "RMS position")
            print("\n".join("  " + line for line in report.splitlines() if line.startswith(said)))
            print(f"{STEP}8. swiftpro_camera with the calibration (the cup's travel {MEASURED_TRAVEL_MM:g} mm, "
                  "measured)", flush=True)
            children.stop(camera)
            children.start([executable("swiftpro_camera"), "--ros-args", "-p",
                            f"camera_info_file:={out / 'camera_info.yaml'}", "-p",
                            f"calibration_file:={out / 'calibration.yaml'}", "-p",
                            f"tip_travel_mm:={MEASURED_TRAVEL_MM}"], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
            for target in slab_targets(WARM_UP_MOVES, 2000 + args.seed):  # the driver learns its stepping
                session.move_to(target)
            print(f"{STEP}9. swiftpro pick-pixel at {args.picks} pixels of the table", flush=True)
            targets, pixels = table_pixels(truth_camera, args.picks, 3000 + args.seed)
            pressed = targets - Scene().spring_travel_mm * Scene().table.normal()  # where a press truly is
            across, height = [], []
            for (u, v), goal in zip(pixels, pressed):
                line = run("swiftpro", "pick-pixel", f"{u:.2f}", f"{v:.2f}", "--timeout", "60").strip()
                landed = session.measure()
                across.append(float(np.linalg.norm((landed - goal)[:2])))
                height.append(float((landed - goal)[2]))
                print(f"  pixel ({u:.0f}, {v:.0f}): {line.split(': ', 1)[-1]}; the tip landed {across[-1]:.2f} mm "
                      f"across and {height[-1]:+.2f} mm in height from the table point it shows", flush=True)
        finally:
            session.close()
    write_atomic(out / "report.md", f"# Camera demo\n\nPicks at {len(across)} pixels: RMS {rms(np.array(across)):.3f} "
                                    f"mm across, {rms(np.array(height)):.3f} mm in height.\n\n```\n{report}```\n")
    print(f"\npicks at pixels: RMS {rms(np.array(across)):.3f} mm across (max {max(across):.3f}), "
          f"{rms(np.array(height)):.3f} mm in height; {time.monotonic() - started:.0f} s in all; results in {out}")
    if not rms(np.array(across)) < args.goal_mm:
        print(f"demo: the picks did not land within {args.goal_mm:g} mm", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
