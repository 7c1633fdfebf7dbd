"""`swiftpro_calibrate`: fit, predict, plan and analyze from the command line."""
from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import numpy as np

from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.identifiability import analyze
from swiftpro_calibration.pipeline import calibrate
from swiftpro_calibration.planning import (
    camera_plan_csv,
    candidate_poses,
    choose_setup_visits,
    next_lines,
    next_measurements,
    plan_csv,
    plan_poses,
    setup_plan_csv,
)
from swiftpro_calibration.problem import Problem
from swiftpro_calibration.recording import load_poses
from swiftpro_calibration.setups import Setups
from swiftpro_calibration.solver import FitOptions
from swiftpro_calibration.terms import parse_terms
from swiftpro_ros.errors import SwiftproError
from swiftpro_ros.files import write_atomic
from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.corrections import NONE, TERMS, Corrections
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.kinematics.geometry import Geometry


def cmd_fit(args: argparse.Namespace) -> int:
    data = load_poses(args.data)
    options = FitOptions(identify_tracker=args.tracker_frame, robust=args.robust, fixed=tuple(args.fix),
                         setups=Setups.load(args.surfaces))
    progress = (lambda line: print(line, file=sys.stderr, flush=True)) if not args.quiet else None
    done = calibrate(data, options, args.out, Mode(args.mode), args.folds, args.plots, str(args.data), progress,
                     terms=parse_terms(args.terms))
    print("\n".join(done.report()))
    print(f"wrote {done.path}" + "".join(f", {p}" for p in done.plots))
    return 0


def cmd_predict(args: argparse.Namespace) -> int:
    data = load_poses(args.angles, need_points=False)
    geometry = Geometry.load(args.params) if args.params else Geometry.nominal(Mode(args.mode))
    corrections = Corrections.load(args.params) if args.params else NONE
    codes = firmware.joint_reach(*data.angles_deg.T)
    bad = np.flatnonzero(codes != firmware.Reach.OK)
    if bad.size:  # no arm stands there: a point for it would be made up
        b, l, r = data.angles_deg[bad[0]]
        raise CalibrationError(f"{args.angles} row {bad[0] + 2}: B {b:g} L {l:g} R {r:g} deg is no pose the arm can "
                               f"take ({firmware.describe(int(codes[bad[0]]))})" +
                               (f"; and {bad.size - 1} more rows" if bad.size > 1 else ""))
    try:
        joints = corrections.joints(data.angles_deg)
        points = corrections.deform(vector_loop.tool_point(geometry, *joints.T))
    except SwiftproError as error:
        raise CalibrationError(str(error)) from None
    points = np.round(points, 6) + 0.0  # + 0.0: no "-0.000000" for what rounds to zero
    lines = ["x_mm,y_mm,z_mm"] + [f"{x:.6f},{y:.6f},{z:.6f}" for x, y, z in points]
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    ranking: list[str] = []
    if bool(args.views) != (args.camera is not None):
        raise CalibrationError("a camera's views need --views N and --camera X Y Z (about where the camera stands, "
                               "mm, firmware frame)")
    if args.contacts or args.holes or args.recorded:
        if not args.surfaces:
            raise CalibrationError("a plan of contacts or holes needs --surfaces (where the surfaces and the "
                                   "template's placements are)")
        setups = Setups.load(args.surfaces)
        recorded = load_poses(args.recorded) if args.recorded else None
        known, text = recorded, ""
        if args.contacts or args.holes:
            candidates, chosen = choose_setup_visits(setups, args.contacts, args.holes, args.seed, recorded)
            text, planned = setup_plan_csv(candidates, chosen), candidates.subset(chosen)
            known = planned if recorded is None else recorded.joined(planned)
        basis = ("with this plan" if recorded is None
                 else f"with the {len(recorded)} recorded" + (" and this plan" if text else ""))
        assert known is not None  # recorded, planned or both
        try:
            ranking = next_lines(*next_measurements(setups, known, args.seed), basis=basis)
        except CalibrationError as error:
            if not text:  # only the ranking was asked for
                raise
            ranking = [f"no ranking of what adds most next: {error}"]  # the plan stands without it
        if not text and not args.views:
            print("\n".join(ranking))
            return 0
        what = f"{args.contacts} contacts and {args.holes} holes" + (f" to add to {len(recorded)} recorded"
                                                                      if recorded is not None else "")
        if args.views:
            text = camera_plan_csv(np.array(args.camera), args.views, args.seed, text)
            what += f" and {args.views} camera views"
    elif args.views:
        text, what = camera_plan_csv(np.array(args.camera), args.views, args.seed), f"{args.views} camera views"
    else:
        geometry = Geometry.load(args.geometry) if args.geometry else None
        pool = candidate_poses(args.candidates, seed=args.seed)
        chosen = pool[plan_poses(args.count, pool, geometry)]
        text = plan_csv(chosen)
        what = f"{len(chosen)} poses chosen from {len(pool)} candidates"
    if args.out:
        print(f"wrote {write_atomic(args.out, text)}: {what}")
        if ranking:
            print("\n".join(ranking))
    else:  # the plan is stdout: the ranking goes beside it
        sys.stdout.write(text)
        if ranking:
            print("\n".join(ranking), file=sys.stderr)
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    data = load_poses(args.data)
    problem = Problem(data, args.tracker_frame, setups=Setups.load(args.surfaces), prior=False)  # the data's own
    _, jac = problem.residuals(problem.initial_estimate(), derivatives=True)
    report = analyze(jac.triangle(), problem.names, measurements=problem.measurements)
    print(f"{len(data)} poses, {len(problem.names)} parameters")
    print("\n".join(report.lines()))
    return 0


def whole_number(text: str, least: int) -> int:
    """argparse type: a whole number of at least ``least`` (argparse says which option, in one line)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < least:
        raise argparse.ArgumentTypeError(f"{value} is not at least {least}")
    return value


def positive_int(text: str) -> int:
    return whole_number(text, 1)


def count(text: str) -> int:
    """argparse type: a whole number of at least 0."""
    return whole_number(text, 0)


def fold_count(text: str) -> int:
    """argparse type: k of a k-fold, at least 2, or 0 for none."""
    value = whole_number(text, 0)
    if value == 1:
        raise argparse.ArgumentTypeError("1 fold validates nothing: give 0 (none) or at least 2")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swiftpro_calibrate",
                                     description="Kinematic calibration of the uArm Swift Pro.")
    sub = parser.add_subparsers(dest="command", required=True)
    f = sub.add_parser("fit", help="identify the geometry from pose data; write the calibration file")
    f.add_argument("data", help="CSV (base_deg,left_deg,right_deg,x_mm,y_mm,z_mm) or a recording (.mcap / folder)")
    f.add_argument("--out", required=True, help="calibration YAML to write (the driver's calibration_file)")
    f.add_argument("--plots", help="folder for PNG figures")
    f.add_argument("--robust", action="store_true", help="soft-L1 loss; report outlier poses")
    f.add_argument("--tracker-frame", action="store_true", help="also identify the tracker's 6-DOF pose")
    f.add_argument("--fix", nargs="*", default=[], help="parameters to hold at nominal")
    f.add_argument("--terms", default="auto", metavar="TERMS",
                   help="non-geometric terms: auto (chosen by held-out error, the default), none (the geometry "
                        "alone), or a comma-separated list of: " + ", ".join(TERMS))
    f.add_argument("--surfaces", metavar="FILE", help="what is known of the surfaces and templates of contact and "
                   "hole poses (YAML: blocks' heights, the seat); default every surface an unknown plane")
    f.add_argument("--folds", type=fold_count, default=None,
                   help="k of the k-fold validation (0 = none; default 10 below 1000 poses, else 5; repeated on "
                   "fresh partitions below 1000 poses)")
    f.add_argument("--mode", type=int, default=0, choices=range(4), help="end-effector mode of the data")
    f.add_argument("--quiet", action="store_true", help="no progress lines")
    f.set_defaults(run=cmd_fit)
    p = sub.add_parser("predict", help="tool points (x_mm,y_mm,z_mm CSV on stdout) for drive angles")
    p.add_argument("angles", help="CSV with base_deg,left_deg,right_deg (or _rad)")
    p.add_argument("--params", help="calibration YAML (default: nominal = the firmware's FK)")
    p.add_argument("--mode", type=int, default=0, choices=range(4))
    p.set_defaults(run=cmd_predict)
    pl = sub.add_parser("plan", help="choose the most informative calibration poses")
    pl.add_argument("--count", type=positive_int, default=40, help="poses to choose")
    pl.add_argument("--candidates", type=positive_int, default=2000, help="random reachable candidates to choose from")
    pl.add_argument("--seed", type=int, default=0)
    pl.add_argument("--geometry", help="geometry to plan for (default nominal)")
    pl.add_argument("--out", help="plan CSV to write (default stdout)")
    pl.add_argument("--contacts", type=count, default=0, metavar="N",
                    help="without a tracker: N tip-switch contacts over the surfaces of --surfaces")
    pl.add_argument("--holes", type=count, default=0, metavar="N",
                    help="without a tracker: N template holes to seat the tip in, over the placements of --surfaces")
    pl.add_argument("--surfaces", metavar="FILE",
                    help="the surfaces file, with where they are for planning (z_mm, region_mm, template placements)")
    pl.add_argument("--views", type=count, default=0, metavar="N",
                    help="N views of the tool's marker for a camera about at --camera, each pose at the wrist angles "
                         "that turn the marker toward it")
    pl.add_argument("--camera", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="about where the camera stands, mm, firmware frame (a tape measure's figure)")
    pl.add_argument("--recorded", metavar="DATA",
                    help="without a tracker: contacts and holes recorded already (CSV, collect folder or recording); "
                         "the plan adds to them, and the ranking of what adds most next starts from them")
    pl.set_defaults(run=cmd_plan)
    i = sub.add_parser("intrinsics", help="a camera's intrinsics from pictures of the printed ChArUco board: the "
                                          "camera_info YAML a ROS camera driver and swiftpro_camera read")
    i.add_argument("images", nargs="+", help="pictures of the board, all from the one camera at one resolution")
    i.add_argument("--out", required=True, help="the camera_info YAML to write")
    i.add_argument("--columns", type=positive_int, default=7, help="the board's squares across (default 7)")
    i.add_argument("--rows", type=positive_int, default=5, help="the board's squares down (default 5)")
    i.add_argument("--square-mm", type=float, default=30.0, help="a square's side as printed, mm (default 30)")
    i.add_argument("--marker-mm", type=float, default=22.0, help="a marker's side as printed, mm (default 22)")
    i.add_argument("--camera-name", default="webcam", help="camera_name in the YAML (default webcam)")
    i.set_defaults(run=cmd_intrinsics)
    t = sub.add_parser("targets", help="the marker for the tool's holder and the ChArUco board, as PNGs to print")
    t.add_argument("--out", required=True, help="folder for marker.png and board.png")
    t.add_argument("--marker-mm", type=float, default=35.0, help="the marker's black square's side, mm (default 35)")
    t.add_argument("--marker-id", type=int, default=7, choices=range(50), metavar="ID",
                   help="its id in DICT_4X4_50 (default 7)")
    t.set_defaults(run=cmd_targets)
    a = sub.add_parser("analyze", help="identifiability of the data only (no fit)")
    a.add_argument("data")
    a.add_argument("--tracker-frame", action="store_true")
    a.add_argument("--surfaces", metavar="FILE", help="as for fit")
    a.set_defaults(run=cmd_analyze)
    return parser


def cmd_intrinsics(args: argparse.Namespace) -> int:
    """The camera's intrinsics from pictures of the ChArUco board, as a camera_info YAML."""
    import cv2

    from swiftpro_ros.camera.intrinsics import BoardSpec, calibrate_intrinsics, write_camera_info

    pictures = []
    for path in args.images:
        picture = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        if picture is None:
            raise CalibrationError(f"{path} is not a picture OpenCV can read")
        pictures.append(picture)
    spec = BoardSpec(args.columns, args.rows, args.square_mm, args.marker_mm)
    found = calibrate_intrinsics(pictures, spec)
    lens = found.intrinsics
    written = write_camera_info(args.out, lens, args.camera_name)
    print(f"wrote {written}: {lens.width}x{lens.height}, fx {lens.fx:.1f} fy {lens.fy:.1f} px, centre "
          f"({lens.cx:.1f}, {lens.cy:.1f}), distortion {', '.join(f'{d:.4f}' for d in lens.dist)}; the board's corners "
          f"{found.rms_px:.3f} px RMS over {found.views_used} of {len(pictures)} pictures")
    return 0


PRINT_DPI = 300


def cmd_targets(args: argparse.Namespace) -> int:
    """The printable marker and ChArUco board, as PNGs that print at their size at 100 %."""
    from PIL import Image

    from swiftpro_ros.camera.intrinsics import BoardSpec
    from swiftpro_ros.camera.marker import MarkerSpec

    px_per_mm = PRINT_DPI / 25.4
    marker = MarkerSpec(side_mm=args.marker_mm, marker_id=args.marker_id)
    board = BoardSpec()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, picture in (("marker.png", marker.picture(int(round(args.marker_mm * px_per_mm)))),
                          ("board.png", board.picture(px_per_mm))):
        buffer = io.BytesIO()
        Image.fromarray(picture).save(buffer, format="PNG", dpi=(PRINT_DPI, PRINT_DPI))
        write_atomic(out / name, buffer.getvalue())
    print(f"wrote {out / 'marker.png'} (the {args.marker_mm:g} mm square, id {args.marker_id} of DICT_4X4_50, on its "
          f"margin) and {out / 'board.png'} ({board.columns} x {board.rows} squares of {board.square_mm:g} mm): print "
          f"both at 100 % ({PRINT_DPI} dpi), then measure the prints and say what you measured")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (CalibrationError, SwiftproError) as error:
        print(f"swiftpro_calibrate: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("swiftpro_calibrate: interrupted; nothing written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
