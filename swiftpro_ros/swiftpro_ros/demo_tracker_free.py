"""`make demo-tracker-free`: calibrating the simulated arm with no tracker, as an owner would with
what is on the table: the suction cup's tip switch on a table and a 25 mm gauge block, a 48 x 48
LEGO baseplate (8 mm holes, 384 mm) under the reach and a small template of the same holes on the
block.

1. a simulated arm off nominal in a scene (table not quite level, block, templates placed where
   nobody measured); 2. the driver; 3. the positioning error before, at test targets between the
   table and just above the block; 4. a plan of contacts and holes (`swiftpro_calibrate plan`);
5. `swiftpro collect`: the contacts probed unattended, the holes seated through the hand-guided
   path (motors off; the simulator's hand seats the tip); 6. `swiftpro calibrate` through the
   service; 7. the same targets with the calibrated driver. The tracker of the simulator only
   scores: the data define no frame, so the error is taken after the best rigid alignment of the
   targets to where the tool truly went. Exits 0 only if the error really dropped.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from swiftpro_ros.demo import STEP, WARM_UP_MOVES, Session, executable, fresh_folder, rms, wait_line
from swiftpro_ros.files import write_atomic
from swiftpro_ros.processes import ChildProcesses

REQUIRED_DROP = 2.0  # near nominal an arm is within a mm after alignment; 0.3 mm is what these setups reach
LAYOUT = """# Where the surfaces and the template are, as the owner describes them (approximate: for planning),
# and what is known of them (the block's height: the fit uses it).
surfaces:
  table: {z_mm: -95}
  block: {above: table, height_mm: 25.0, region_mm: [155, -40, 275, 120]}
template:
  pitch_mm: 8
  holes: [12, 12]
  placements:
    baseplate: {surface: table, near_mm: [65, -245], yaw_deg: 15, holes: [48, 48]}   # 48 x 48 under the reach, by eye
    on_block: {surface: block, near_mm: [170, -20]}                     # a small template on the block
"""


def aligned_errors(targets: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """Per target: how far the tool went from it, after the best rigid alignment of the targets'
    frame (the model's) to the measured one (the truth's)."""
    from swiftpro_calibration.problem import kabsch

    rotation, translation = kabsch(targets, measured)
    return np.linalg.norm(targets @ rotation.T + translation - measured, axis=1)


def measure_targets(session: Session, targets: np.ndarray, label: str) -> np.ndarray:
    measured = []
    for target in targets:
        session.move_to(target)
        measured.append(session.measure())
    errors = aligned_errors(targets, np.array(measured))
    print(f"  {label}: RMS {rms(errors):.3f} mm, max {errors.max():.3f} mm after the best rigid alignment "
          f"({len(targets)} targets)", flush=True)
    return errors


def slab_targets(count: int, seed: int) -> np.ndarray:
    """Targets from 5 mm above the table to 10 mm above the block, over where the data were taken."""
    from swiftpro_ros.kinematics import firmware
    from swiftpro_ros.sim.scene import Scene, table_targets

    scene, rng = Scene(), np.random.default_rng(seed)
    xy = table_targets(4 * count, rng, avoid=tuple(scene.blocks.values()))
    z = scene.table.z(xy[:, 0], xy[:, 1]) + rng.uniform(5.0, 35.0, len(xy))
    ok = firmware.reach(xy[:, 0], xy[:, 1], z) == firmware.Reach.OK
    return np.column_stack([xy[ok], z[ok]])[:count]


def run(*argv: str) -> str:
    """A user's command; its output shown; SystemExit if it fails."""
    result = subprocess.run([executable(argv[0]), *argv[1:]], capture_output=True, text=True, timeout=1800)
    if result.returncode != 0:
        raise SystemExit(f"demo: {' '.join(argv)} failed: {result.stderr.strip()}")
    return result.stdout


def scene_demo_parser(prog: str, description: str, scale: float, output: str) -> argparse.ArgumentParser:
    """The options every demo on the simulated scene has: the arm, the time, the folder."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--seed", type=int, default=7, help="seed of the simulated arm's deviations (and its camera's "
                                                            "stand)")
    parser.add_argument("--scale", type=float, default=scale, help="how far off nominal the arm is (x --perturb's)")
    parser.add_argument("--time-scale", type=float, default=5.0, help="simulated time runs this much faster")
    parser.add_argument("--output", type=Path, default=Path(output), help="folder for everything (replaced)")
    return parser


def prepared_folder(args: argparse.Namespace, layout_text: str) -> tuple[Path, Path]:
    """The demo's fresh folder with the surfaces file and the simulated arm's true geometry in it."""
    from swiftpro_ros.sim.truth import perturbed_geometry

    out = fresh_folder(args.output)
    perturbed_geometry(args.seed, scale=args.scale).save(out / "true_geometry.yaml",
                                                         comment="The simulated arm's true geometry.")
    return out, write_atomic(out / "surfaces.yaml", layout_text)


def start_arm_and_driver(children: ChildProcesses, out: Path, args: argparse.Namespace, layout: Path,
                         *sim_options: str) -> None:
    """The simulated arm (``out/true_geometry.yaml``, its unmodelled errors, the scene and its
    tracker, ``sim_options``) on ``out/ttySwiftPro``, the driver and the calibration node."""
    link = out / "ttySwiftPro"
    sim = children.start([executable("swiftpro_sim"), "--geometry", str(out / "true_geometry.yaml"), "--unmodelled",
                          "all", "--seed", str(args.seed), "--scene", "--tracker", *sim_options, "--link", str(link),
                          "--time-scale", str(args.time_scale)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    print("  " + wait_line(sim, "serving", 30, "swiftpro_sim"))
    print(f"{STEP}2. driver on {link}, calibration node (surfaces {layout.name})", flush=True)
    children.start([executable("swiftpro_bringup"), "--ros-args", "-p", f"port:={link}", "-p", "report_rate:=50.0"],
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    children.start([executable("swiftpro_calibration_node"), "--ros-args", "-p", f"surfaces:={layout}",
                    "-p", f"output:={out / 'calibration.yaml'}"], stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)


def main(argv: list[str] | None = None) -> int:
    parser = scene_demo_parser("swiftpro_demo_tracker_free", __doc__.splitlines()[0], 4.0, "demo-tracker-free-output")
    parser.add_argument("--contacts", type=int, default=60, help="tip-switch contacts to plan and probe")
    parser.add_argument("--holes", type=int, default=40, help="template holes to plan and seat")
    parser.add_argument("--targets", type=int, default=8, help="test targets measured before and after")
    args = parser.parse_args(argv)
    out, layout = prepared_folder(args, LAYOUT)
    started = time.monotonic()
    with ChildProcesses() as children:
        print(f"{STEP}1. simulated arm ({args.scale:g}x realistic deviations, seed {args.seed}, its unmodelled errors; "
              f"time {args.time_scale:g}x faster) on a table with a 25 mm block, a baseplate under the reach and a "
              "small template on the block; its tracker only scores", flush=True)
        start_arm_and_driver(children, out, args, layout)
        session = Session()
        try:
            session.spin_until(lambda: session.state is not None, 30.0, "SwiftproState_topic")
            targets = slab_targets(args.targets, 1000 + args.seed)
            print(f"{STEP}3. positioning error before calibration", flush=True)
            before = measure_targets(session, targets, "before calibration (firmware model)")
            print(f"{STEP}4. plan: {args.contacts} contacts, {args.holes} holes", flush=True)
            print("  " + run("swiftpro_calibrate", "plan", "--surfaces", str(layout), "--contacts", str(args.contacts),
                             "--holes", str(args.holes), "--out", str(out / "plan.csv")).strip())
            print(f"{STEP}5. swiftpro collect: contacts probed, holes seated by the simulator's hand (motors off)",
                  flush=True)
            collected = run("swiftpro", "collect", str(out / "plan.csv"), "--out", str(out / "data"),
                            "--seat-service", "/swiftpro_scene/seat", "--timeout", "120")
            print("  " + collected.strip().splitlines()[-1])
            print(f"{STEP}6. swiftpro calibrate (the service; the driver takes the file)", flush=True)
            report = run("swiftpro", "calibrate", str(out / "data"), "--out", str(out / "calibration.yaml"))
            print("\n".join("  " + line for line in report.splitlines()[:3] + report.splitlines()[-1:]))
            print(f"{STEP}7. {WARM_UP_MOVES} moves for the driver to learn its stepping, then the same targets",
                  flush=True)
            for target in slab_targets(WARM_UP_MOVES, 2000 + args.seed):
                session.move_to(target)
            after = measure_targets(session, targets, "after calibration")
        finally:
            session.close()
    write_atomic(out / "report.md", f"# Tracker-free calibration demo\n\nBefore: RMS {rms(before):.3f} mm, after: "
                                    f"RMS {rms(after):.3f} mm (after the best rigid alignment, {len(targets)} targets "
                                    f"between the table and the block's top).\n\n```\n{report}```\n")
    print(f"\ntool error at the test targets (best rigid alignment): RMS {rms(before):.3f} mm -> {rms(after):.3f} mm "
          f"({rms(before) / rms(after):.1f}x lower); {time.monotonic() - started:.0f} s in all; results in {out}")
    if not rms(after) < rms(before) / REQUIRED_DROP:
        print("demo: the calibrated error did not drop enough", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
