"""Calibration without a tracker, on the simulated arm with its unmodelled errors: table contacts
(the tip switch), a 25 mm gauge block, a template with 8 mm holes on the table and on the block;
a large one (a 48 x 48 LEGO baseplate, 384 mm) over the whole reach on the table; beside them a
tracker calibration on the same poses (the same 12-bit readings, the tracker measuring where the
tool truly is).

The data define no external frame, so the score is the held-out tool-point error after the best
rigid alignment of the model's frame to the truth's, on 2000 poses in the working volume the data
cover (from the table up to 10 mm above the block). "Uncalibrated" is the nominal model scored the
same way. Everything runs through the one pipeline (`calibrate`: terms chosen by held-out error,
k-fold verdict, predicted accuracy).
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from bench_calibration import arm

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.pipeline import calibrate
from swiftpro_calibration.planning import plan_setup_visits
from swiftpro_calibration.problem import Estimate, Problem, kabsch
from swiftpro_calibration.setups import Setups
from swiftpro_calibration.solver import FitOptions, fit
from swiftpro_ros.kinematics import firmware, plausibility
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim import scene as sc
from swiftpro_ros.sim.unmodelled import drawn

SETUPS = Setups.from_dict({"surfaces": {"table": {}, "block": {"above": "table", "height_mm": 25.0}}})
SCENE = sc.Scene()
POSES = 160
# The baseplate lies on the table under the whole reach (its corner where nobody measured); the
# small template still goes on the block.
BASEPLATE = "baseplate"
BASEPLATE_STUDS = 48
WIDE_SCENE = SCENE  # the simulator's scene has the baseplate too


def seated(truth: Geometry, errors, scene: sc.Scene, template: str, grid: np.ndarray, seed: int) -> sc.Visits | None:
    """The holes the arm can be seated in (a user skips the ones it cannot reach)."""
    try:
        return sc.hole_visits(truth, scene, template, grid, errors, seed)
    except ValueError:
        parts = []
        for k in range(len(grid)):
            try:
                parts.append(sc.hole_visits(truth, scene, template, grid[k:k + 1], errors, seed + k))
            except ValueError:
                continue
        return sum(parts[1:], parts[0]) if parts else None


def baseplate_visits(truth: Geometry, errors, seed: int, contacts: tuple[int, int] = (50, 30),
                     holes: int = 100, block_holes: int = 60) -> sc.Visits:
    """Table and block contacts, holes of the baseplate spread over the reach, holes of the small
    template on the block (two heights: one plane of holes cannot tell the arm's joints apart; with
    20 holes up there instead of 60 the horizontal error just above the block was 2x on some arms)."""
    rng = np.random.default_rng(seed)
    block = WIDE_SCENE.blocks["block"]
    parts = [sc.contact_visits(truth, WIDE_SCENE, "table", sc.table_targets(contacts[0], rng, avoid=(block,)),
                               errors, seed),
             sc.contact_visits(truth, WIDE_SCENE, "block", block.random_points(contacts[1], rng), errors, seed + 1)]
    studs = np.stack(np.meshgrid(np.arange(BASEPLATE_STUDS), np.arange(BASEPLATE_STUDS)), axis=-1).reshape(-1, 2)
    grid = studs * WIDE_SCENE.pitch_mm
    points = WIDE_SCENE.hole(BASEPLATE, grid.astype(float))
    radius = np.hypot(points[:, 0], points[:, 1])
    off_block = np.any(np.abs(points[:, :2] - block.centre_mm) > np.array(block.size_mm) / 2 + 10.0, axis=1)
    usable = grid[(radius > 150.0) & (radius < 300.0) & off_block]
    chosen = usable[rng.choice(len(usable), holes, replace=False)].astype(float)
    small = (rng.integers(0, 12, (block_holes, 2)) * WIDE_SCENE.pitch_mm).astype(float)
    for template, holes_at, k in ((BASEPLATE, chosen, 2), ("on_block", small, 3)):
        part = seated(truth, errors, WIDE_SCENE, template, holes_at, seed + k)
        if part is not None:
            parts.append(part)
    return sum(parts[1:], parts[0])


def visits(truth: Geometry, errors, kind: str, seed: int) -> sc.Visits:
    rng = np.random.default_rng(seed)
    block = SCENE.blocks["block"]
    contacts = {"contacts": (100, 60), "template": (0, 0), "both": (50, 30)}[kind]
    holes = {"contacts": (0, 0), "template": (80, 80), "both": (40, 40)}[kind]
    parts = []
    if contacts[0]:
        parts.append(sc.contact_visits(truth, SCENE, "table", sc.table_targets(contacts[0], rng, avoid=(block,)),
                                       errors, seed))
        parts.append(sc.contact_visits(truth, SCENE, "block", block.random_points(contacts[1], rng), errors, seed + 1))
    for placement, count in zip(("on_table", "on_block"), holes):
        if count:
            grid = rng.integers(0, 12, (count, 2)) * SCENE.pitch_mm
            part = seated(truth, errors, SCENE, placement, grid.astype(float), seed + 2)
            if part is not None:
                parts.append(part)
    out = parts[0]
    for part in parts[1:]:
        out = out + part
    return out


LAYOUT = Setups.from_dict({  # the scene as its user would describe it for planning (about where things are)
    "surfaces": {"table": {"z_mm": -95.0},
                 "block": {"above": "table", "height_mm": 25.0, "region_mm": [155.0, -40.0, 275.0, 120.0]}},
    "template": {"pitch_mm": 8.0, "holes": [12, 12],
                 "placements": {"on_table": {"surface": "table", "near_mm": [140.0, -150.0]},
                                "on_block": {"surface": "block", "near_mm": [170.0, -20.0]}}}})


def planned_visits(truth: Geometry, errors, seed: int) -> sc.Visits:
    """The planner's choice of contacts and holes (as many as ``visits`` of "both"), visited on the arm."""
    from swiftpro_calibration.collecting import read_plan_rows

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "plan.csv"
        path.write_text(plan_setup_visits(LAYOUT, 80, 80, seed))
        rows = read_plan_rows(path)
    out = None
    for k, row in enumerate(rows):
        try:
            if row.kind == "contact":
                v = sc.contact_visits(truth, SCENE, row.surface, row.target_mm[None, :2], errors, seed + k)
            else:
                v = sc.hole_visits(truth, SCENE, row.template, row.grid_mm[None], errors, seed + k)
        except ValueError:  # a hole this arm cannot reach, as its user would find
            continue
        out = v if out is None else out + v
    return out


def as_data(v: sc.Visits) -> PoseData:
    return PoseData(v.angles_deg, None, v.surface, v.grid_mm, v.template)


def working_volume(truth: Geometry, errors, seed: int, count: int = 2000,
                   exact: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Readings and true tool points of poses from the table to 10 mm above the block; ``exact``:
    the encoders' readings before their 12-bit steps (the joints as the model sees them when the arm
    is sent there; one 12-bit reading alone puts a floor of ~0.13 mm under any model's error)."""
    rng = np.random.default_rng(900 + seed)
    xy = sc.table_targets(3 * count, rng)
    table = SCENE.table.z(xy[:, 0], xy[:, 1])
    z = table + rng.uniform(0.0, SCENE.blocks["block"].height_mm + 10.0, len(xy))
    ok = firmware.reach(xy[:, 0], xy[:, 1], z) == firmware.Reach.OK
    joints = np.column_stack(firmware.ik(xy[ok, 0], xy[ok, 1], z[ok]))[:count]
    readings = joints + errors.encoder_error_deg(joints) if exact else sc.readings_of(joints, errors)
    return readings, sc.true_tool(truth, errors, joints)


def aligned_errors(estimate: Estimate, readings: np.ndarray, truth_points: np.ndarray) -> np.ndarray:
    """Per pose, the model's tool-point error after the best rigid alignment of all of them."""
    model, _ = Problem(PoseData(readings, np.zeros_like(readings))).predict(
        Estimate(estimate.geometry, corrections=estimate.corrections))
    rotation, translation = kabsch(model, truth_points)
    return np.linalg.norm(model @ rotation.T + translation - truth_points, axis=1)


def aligned_rms(estimate: Estimate, readings: np.ndarray, truth_points: np.ndarray) -> float:
    return float(np.sqrt(np.mean(aligned_errors(estimate, readings, truth_points) ** 2)))


def where_holes_were(truth: Geometry, errors, v: sc.Visits, truth_points: np.ndarray) -> np.ndarray:
    """Which test points lie within the headings and radii the seated holes span (truly): where the
    report says the tool's horizontal error was measured."""
    holes = sc.true_tool(truth, errors, v.joints_deg[as_data(v).is_hole])

    def polar(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.degrees(np.arctan2(points[:, 1], points[:, 0])), np.hypot(points[:, 0], points[:, 1])
    (heading, radius), (hole_heading, hole_radius) = polar(truth_points), polar(holes)
    return ((heading >= hole_heading.min()) & (heading <= hole_heading.max())
            & (radius >= hole_radius.min()) & (radius <= hole_radius.max()))


def run(data: PoseData, options: FitOptions, terms: tuple[str, ...] | None = None):
    with tempfile.TemporaryDirectory() as folder:
        return calibrate(data, options, Path(folder) / "calibration.yaml", folds=5, terms=terms)


def tracked(truth: Geometry, errors, v: sc.Visits, seed: int) -> PoseData:
    """A tracker at the same poses: the same 12-bit readings, the true tool point measured (0.02 mm)."""
    noise = np.random.default_rng(seed).normal(0.0, 0.02, v.joints_deg.shape)
    return PoseData(v.angles_deg, sc.true_tool(truth, errors, v.joints_deg) + noise)


def wide(arms=(("normal", 1.0), ("normal", 4.0), ("shaped", 3.0)), seeds=range(1, 8)) -> None:
    """The baseplate over the reach: the setup that carries the most (see the README)."""
    print("tracker-free with a 48 x 48 baseplate over the reach: 80 contacts (table, block), 100 baseplate holes, "
          "60 holes of the small template on the block; the error from exact angles (12-bit readings of the test "
          "poses in brackets), after the best rigid alignment; the verdict: the k-fold's 3D figure (the holes') "
          "over the true error from 12-bit readings where holes were seated (their headings and radii), the predicted "
          "(covariance) over the true from exact angles")
    gains, refused, jammed, verdicts, predicted = [], 0, 0, [], []
    for kind_of_arm, scale in arms:
        line = f"  {kind_of_arm} x{scale:g}:"
        for seed in seeds:
            truth, errors = arm(kind_of_arm, seed, scale), drawn(seed)
            # the drawn truth would jam in its own workspace: no arm
            if plausibility.problems(truth, toggle_slack_mm=0.0):
                jammed += 1
                line += f"  seed {seed}: jams (left out)"
                continue
            exact, truth_points = working_volume(truth, errors, seed, exact=True)
            readings, _ = working_volume(truth, errors, seed)
            before = aligned_rms(Estimate(Geometry.nominal()), exact, truth_points)
            v = baseplate_visits(truth, errors, seed)
            try:
                done = run(as_data(v), FitOptions(setups=SETUPS))
            except CalibrationError as error:  # refused as no arm, as the command would: said
                refused += 1
                line += f"  seed {seed}: {before:.2f} mm, refused ({str(error)[:60]}...)"
                continue
            after = aligned_rms(done.result.estimate, exact, truth_points)
            reading = aligned_rms(done.result.estimate, readings, truth_points)
            gains.append(before / after)
            # The verdict is of where holes were seated: elsewhere contacts saw heights alone.
            seen = where_holes_were(truth, errors, v, truth_points)
            where_seen = float(np.sqrt(np.mean(
                aligned_errors(done.result.estimate, readings, truth_points)[seen] ** 2)))
            if done.validation is None or not np.isfinite(done.validation.tool_point_rms_mm):
                line += (f"  seed {seed}: no 3D verdict "
                         f"({'no validation' if done.validation is None else 'no hole in the sampled region'})")
                continue
            verdicts.append(done.validation.tool_point_rms_mm / where_seen)
            predicted.append(float(np.sqrt(np.mean(done.accuracy.recorded_mm ** 2))) / after)
            line += (f"  seed {seed}: {before:.2f} -> {after:.3f} ({reading:.3f}) mm {before / after:.0f}x, "
                     f"verdict {verdicts[-1]:.2f}, predicted {predicted[-1]:.2f}")
        print(line)
        sys.stdout.flush()
    gains = np.array(gains)
    print(f"  gain from exact angles: median {np.median(gains):.0f}x, worst {gains.min():.1f}x; >= 10x on "
          f"{np.sum(gains >= 10)} of {len(gains)} arms; {refused} refused as no arm; {jammed} drawn arms that would "
          "jam in their own workspace left out")
    verdicts, predicted = np.array(verdicts), np.array(predicted)
    print(f"  verdict (3D k-fold / true): within 25 % on {np.sum(np.abs(verdicts - 1) <= 0.25)} of {len(verdicts)} "
          f"arms, {verdicts.min():.2f}..{verdicts.max():.2f}; predicted / true from exact angles "
          f"{predicted.min():.2f}..{predicted.max():.2f} "
          "(the noise's part alone: what the model does not hold is not in it)")


def main() -> None:
    print(f"tracker-free calibration: {POSES} poses each, unmodelled errors on; held-out error after the best "
          "rigid alignment, 2000 poses from the table to 10 mm above the block")
    worst_gain = float("inf")
    for kind_of_arm, scale in (("normal", 1.0), ("normal", 4.0), ("shaped", 3.0)):
        for seed in (3, 7):
            truth, errors = arm(kind_of_arm, seed, scale), drawn(seed)
            readings, truth_points = working_volume(truth, errors, seed)
            exact, _ = working_volume(truth, errors, seed, exact=True)
            before = aligned_rms(Estimate(Geometry.nominal()), readings, truth_points)
            figures = []
            for kind in ("contacts", "template", "both"):
                v = visits(truth, errors, kind, seed)
                data = as_data(v)
                done = run(data, FitOptions(setups=SETUPS))
                after = aligned_rms(done.result.estimate, readings, truth_points)
                worst_gain = min(worst_gain, before / after) if kind == "both" else worst_gain
                verdict = done.validation.rms_after_mm if done.validation else float("nan")
                in_3d = done.validation.tool_point_rms_mm if done.validation else float("nan")
                predicted = float(np.sqrt(np.mean(done.accuracy.recorded_mm ** 2)))
                figures.append(f"{kind} {after:.3f} mm (k-fold residual {verdict:.3f}, 3D {in_3d:.3f}, "
                               f"predicted {predicted:.3f})")
                if kind == "both":
                    seen = where_holes_were(truth, errors, v, truth_points)
                    there = np.sqrt(np.mean(aligned_errors(done.result.estimate, readings, truth_points)[seen] ** 2))
                    figures.append(f"both where holes were {there:.3f} mm ({100 * seen.mean():.0f} % of the volume)")
                    model = aligned_rms(done.result.estimate, exact, truth_points)
                    unmodelled = aligned_rms(Estimate(Geometry.nominal()), exact, truth_points)
                    figures.append(f"both from exact angles {model:.3f} mm (uncalibrated {unmodelled:.3f})")
            data = as_data(planned_visits(truth, errors, seed))
            done = run(data, FitOptions(setups=SETUPS))
            figures.append(f"both, planned {aligned_rms(done.result.estimate, readings, truth_points):.3f} mm")
            # As thin a slab of poses: the same prior; the fit alone (from so thin a slab the pipeline's
            # plausibility check refuses some: their loops would not close far outside it).
            tracker_data = tracked(truth, errors, visits(truth, errors, "both", seed), seed)
            tracked_fit = fit(tracker_data, FitOptions(prior=True))
            figures.append(f"tracker {aligned_rms(tracked_fit.estimate, readings, truth_points):.3f} mm")
            print(f"  {kind_of_arm} x{scale:g} seed {seed}: uncalibrated {before:.3f} mm; " + "; ".join(figures))
            sys.stdout.flush()
    print(f"  worst gain with contacts and template: {worst_gain:.1f}x lower than uncalibrated (target >= 10)")


if __name__ == "__main__":
    main()
    wide()
