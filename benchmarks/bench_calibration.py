"""Calibration accuracy, its verdict and its speed, on data from the simulated arm with its
unmodelled errors (encoders, compliance, tilt: sim/unmodelled.py) and tracker noise 0.02 mm per axis.

- accuracy: held-out RMS within 1.2x of a fit that knows the true structure (the simulator's own
  error model with its true values, the geometry started at the truth: the oracle), and at least
  20x lower than the uncalibrated (firmware) error;
- verdict: the k-fold figure the report prints within 25 % of the true error on new poses in the
  sampled region (where the report says the figure holds: ``region.SampledRegion`` of the training
  poses; the error of the new poses beyond it, and their share, are printed beside), on every data
  set: several seeds, 40 to 1e4 poses, arms near nominal and up to 10 mm off, the deviations drawn
  two ways (--perturb's normal deviations, and a shape of our own: uniform, larger, on half the
  parameters);
- speed: the whole ``swiftpro_calibrate fit`` process (start-up, reading, term choice, fit, 5-fold
  validation, writing) on 1e4 poses under 1 s, on 1e6 under 60 s; and the solver against
  scipy.optimize.least_squares with finite differences on the same (rigid) problem.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.pipeline import calibrate, fit_choosing_terms
from swiftpro_calibration.planning import candidate_poses
from swiftpro_calibration.problem import Estimate, Problem
from swiftpro_calibration.report import refusal
from swiftpro_calibration.solver import FitOptions, fit
from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import plausibility
from swiftpro_ros.kinematics.geometry import NAMES, Geometry
from swiftpro_ros.kinematics.region import SampledRegion
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.truth import SIGMAS, perturbed_geometry
from swiftpro_ros.sim.unmodelled import NONE, UnmodelledErrors, _rotation, drawn

NOISE = 0.02
CLI = Path(sys.executable).parent / "swiftpro_calibrate"
DEFAULT_OPTIONS = FitOptions()


def shaped_geometry(seed: int, scale: float) -> Geometry:
    """Deviations of another shape than --perturb's: uniform, on a random half of the parameters,
    up to ``scale`` times three of --perturb's sigmas."""
    rng = np.random.default_rng(50_000 + seed)
    while True:  # an arm whose mechanism would jam somewhere in its workspace is no arm: draw again
        chosen = rng.permutation(len(NAMES))[: len(NAMES) // 2]
        deviation = np.zeros(len(NAMES))
        deviation[chosen] = rng.uniform(-3.0, 3.0, len(chosen)) * SIGMAS[chosen] * scale
        geometry = Geometry(Geometry.nominal().values + deviation)
        if not plausibility.problems(geometry, toggle_slack_mm=0.0):
            return geometry


def arm(kind: str, seed: int, scale: float) -> Geometry:
    return perturbed_geometry(seed, scale=scale) if kind == "normal" else shaped_geometry(seed, scale)


def rms(points: np.ndarray, measured: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((points - measured) ** 2, axis=1))))


def held_out_rms(estimate: Estimate, test: PoseData) -> float:
    return rms(Problem(test).predict(estimate)[0], test.points_mm)


def true_error(estimate: Estimate, train: PoseData, test: PoseData) -> tuple[float, float, float]:
    """The RMS error on the new poses in the training poses' sampled region, beyond it (NaN: none
    there), and the share of new poses beyond it."""
    inside = SampledRegion.of(train.angles_deg).contains(test.angles_deg)
    if not inside.any():
        raise CalibrationError("no new pose lies in the training poses' sampled region: no verdict")
    beyond = held_out_rms(estimate, test.subset(np.flatnonzero(~inside))) if not inside.all() else float("nan")
    return held_out_rms(estimate, test.subset(np.flatnonzero(inside))), beyond, float(np.mean(~inside))


def true_structure(data: PoseData, truth: Geometry, errors: UnmodelledErrors) -> PoseData:
    """The data as the simulator's own error model undoes it: true joint angles (the encoders' error
    and the bending taken out) and points on a level base. A rigid fit of these is a fit that
    knows the true structure and the true values of its errors."""
    joints = errors.joint_from_reading(data.angles_deg)
    joints = joints + errors.deflection_deg(truth, joints)
    return PoseData(joints, data.points_mm @ _rotation(errors.base_tilt_deg))


def data_set(truth: Geometry, errors: UnmodelledErrors, poses: int, seed: int) -> tuple[PoseData, PoseData]:
    angles = candidate_poses(poses + 2000, seed=100 + seed)
    points = measured_points(truth, angles, NOISE, seed=200 + seed, errors=errors)
    data = PoseData(angles, points)
    return data.subset(np.arange(poses)), data.subset(np.arange(poses, poses + 2000))


def ours(train: PoseData, folds: int | None = None):
    """What ``swiftpro_calibrate fit`` does (the one pipeline), in this process."""
    with tempfile.TemporaryDirectory() as folder:
        return calibrate(train, FitOptions(), Path(folder) / "calibration.yaml", folds=folds)


def accuracy(seeds=(3, 7, 42), poses: int = 300) -> None:
    print(f"accuracy: {poses} training poses, 2000 held-out poses, noise {NOISE} mm per axis, unmodelled errors on")
    worst_ratio, worst_gain = 0.0, float("inf")
    for kind, scale in (("normal", 1.0), ("normal", 4.0), ("shaped", 3.0)):
        for seed in seeds:
            truth, errors = arm(kind, seed, scale), drawn(seed)
            train, test = data_set(truth, errors, poses, seed)
            done = ours(train, folds=0)
            free = tuple(n for n in done.result.free if n in NAMES)
            oracle = fit(true_structure(train, truth, errors), FitOptions(free=free), start=truth)
            before = held_out_rms(Estimate(Geometry.nominal()), test)
            after = held_out_rms(done.result.estimate, test)
            best = held_out_rms(oracle.estimate, true_structure(test, truth, errors))
            rigid = held_out_rms(fit(train).estimate, test)
            worst_ratio, worst_gain = max(worst_ratio, after / best), min(worst_gain, before / after)
            print(f"  {kind} x{scale:g} seed {seed:3d}: uncalibrated {before:.3f} mm, geometry alone {rigid:.3f} mm, "
                  f"calibrated {after:.4f} mm ({', '.join(done.terms.chosen) or 'no terms'}), oracle {best:.4f} mm "
                  f"-> {after / best:.3f}x the oracle, {before / after:.0f}x lower than uncalibrated")
            sys.stdout.flush()
    print(f"  worst: {worst_ratio:.3f}x the oracle (target <= 1.2), {worst_gain:.0f}x lower than uncalibrated "
          f"(target >= 20)")


def verdict(sizes=(40, 300, 2000, 10_000), seeds=(3, 7, 42)) -> None:
    print("verdict: the k-fold held-out RMS the report prints (10 folds, repeated on fresh partitions, below 1000 "
          "poses; else 5; in the sampled region) vs the true RMS on the new poses (of 2000) in the training poses' "
          "sampled region; [the share of new poses beyond it: their RMS]")
    worst, worst_from_300, refused = 0.0, 0.0, 0
    for kind, scale in (("normal", 1.0), ("normal", 4.0), ("shaped", 3.0)):
        for n in sizes:
            line = f"  {kind} x{scale:g}, {n:>6} poses:"
            for seed in seeds:
                truth, errors = arm(kind, seed, scale), drawn(seed)
                train, test = data_set(truth, errors, n, seed + n)
                try:
                    done = ours(train)
                    true, beyond, share = true_error(done.result.estimate, train, test)
                except CalibrationError as error:  # refused, as the command would: said, not hidden
                    refused += 1
                    line += f"  seed {seed}: refused ({str(error)[:90]}...)"
                    continue
                figure = done.validation.rms_after_mm
                worst = max(worst, abs(figure / true - 1.0))
                if n >= 300:
                    worst_from_300 = max(worst_from_300, abs(figure / true - 1.0))
                line += (f"  seed {seed}: {figure:.4f} (+-{done.validation.rms_after_se_mm:.4f}) vs {true:.4f} mm "
                         f"({100 * (figure / true - 1):+.0f} %, "
                         f"{done.result.iterations} it{'' if done.result.converged else ' NOT converged'}"
                         + (f"; [{100 * share:.0f} %: {beyond:.3f}]" if share else "") + ")")
            print(line)
            sys.stdout.flush()
    print(f"  worst: {100 * worst:.0f} % off the true held-out error in the sampled region (target <= 25 %); from "
          f"300 poses up {100 * worst_from_300:.0f} %; {refused} data sets refused as no arm")


def small_data_verdict(poses: int = 40, arms: int = 20) -> None:
    """The figure's spread where it is widest: many arms of few poses each (the three kinds of arm,
    ``arms`` seeds of each, seeds the benchmark's other parts do not use)."""
    print(f"verdict on {poses} poses, {arms} arms of each kind (seeds 100..): how often the figure is within 25 % of "
          "the true error in the sampled region (and of the true error on all new poses), and the true error within "
          "two of its standard errors")
    for kind, scale in (("normal", 1.0), ("normal", 4.0), ("shaped", 3.0)):
        off, off_all, covered, refused, jammed = [], [], 0, 0, 0
        for seed in range(100, 100 + arms):
            truth, errors = arm(kind, seed, scale), drawn(seed)
            # the drawn truth would jam in its own workspace: no arm
            if plausibility.problems(truth, toggle_slack_mm=0.0):
                jammed += 1
                continue
            try:
                train, test = data_set(truth, errors, poses, seed)
                done = ours(train)
                true = true_error(done.result.estimate, train, test)[0]
            except (CalibrationError, LoopClosureError):  # refused as no arm (the command's refusal): no verdict
                refused += 1
                continue
            off.append(done.validation.rms_after_mm / true - 1.0)
            off_all.append(done.validation.rms_after_mm / held_out_rms(done.result.estimate, test) - 1.0)
            covered += abs(done.validation.rms_after_mm - true) <= 2 * done.validation.rms_after_se_mm
        off, off_all = np.array(off), np.array(off_all)
        print(f"  {kind} x{scale:g}: {len(off)} arms ({refused} refused as no arm, {jammed} drawn arms that would jam "
              f"in their own workspace left out): within 25 % on "
              f"{100 * np.mean(np.abs(off) <= 0.25):.0f} %, mean {100 * off.mean():+.0f} %, spread (sd) "
              f"{100 * off.std():.0f} %, worst {100 * np.abs(off).max():.0f} % (of the error on all new poses: within "
              f"25 % on {100 * np.mean(np.abs(off_all) <= 0.25):.0f} %, worst {100 * np.abs(off_all).max():.0f} %); "
              f"true error within two standard errors on {100 * covered / len(off):.0f} %")
        sys.stdout.flush()


def decisions(train: PoseData, options: FitOptions = DEFAULT_OPTIONS) -> tuple[object, tuple, str]:
    """What the pipeline decides on ``train`` (no validation, no file): the fit, (terms, free set,
    refused or not), and the refusal's text."""
    result, _ = fit_choosing_terms(train, options, None)
    reason = refusal(result)
    return result, (result.terms, tuple(result.free), bool(reason)), reason


def agreement(train: PoseData, result, decided: tuple, options: FitOptions = DEFAULT_OPTIONS) -> tuple[bool, float]:
    """The same data in two other row orders: the same decisions? and the largest parameter move
    between them, in standard deviations."""
    same, moved = True, 0.0
    for seed in (1, 2):
        again, again_decided, _ = decisions(train.subset(np.random.default_rng(seed).permutation(len(train))), options)
        same &= again_decided == decided
        moved = max(moved, max(abs(again.values[n] - result.values[n]) / result.std[n] for n in result.free))
    return same, moved


def ordinary_arms(seeds=(3, 7, 42), sizes=(40, 150, 600, 2000)) -> None:
    """Drawn arms near nominal and 3x and 5x as far off, with and without unmodelled errors, 40 to 2000
    tracker poses: how many are calibrated (the goal: all), their accuracy on new poses against the
    oracle's (a fit that knows the true structure, from the same data), iterations, and whether two
    other row orders give the same decisions and parameters."""
    print("ordinary arms (tracker, noise 0.02 mm): calibrated / drawn; accuracy on 2000 new poses against the oracle; "
          "iterations; the same decisions in two other row orders, and the largest parameter move between them")
    worst_ratio, refused, total, differing, worst_move = 0.0, 0, 0, 0, 0.0
    for scale in (1.0, 3.0, 5.0):
        for with_errors in (True, False):
            for n in sizes:
                ratios, its, line_refused = [], [], 0
                for seed in seeds:
                    truth = perturbed_geometry(seed, scale=scale)
                    errors = drawn(seed) if with_errors else NONE
                    train, test = data_set(truth, errors, n, seed + n)
                    result, decided, refusal = decisions(train)
                    total += 1
                    if refusal:
                        refused += 1
                        line_refused += 1
                        print(f"    refused: x{scale:g} seed {seed} {n} poses: {refusal[:150]}")
                        continue
                    oracle = fit(true_structure(train, truth, errors), start=truth)
                    ratio = held_out_rms(result.estimate, test) / held_out_rms(oracle.estimate,
                                                                                true_structure(test, truth, errors))
                    ratios.append(ratio)
                    its.append(result.iterations)
                    same, moved = agreement(train, result, decided)
                    differing += not same
                    worst_move = max(worst_move, moved)
                worst_ratio = max([worst_ratio] + ratios)
                print(f"  x{scale:g} {'with' if with_errors else 'without'} unmodelled errors, {n:>4} poses: "
                      f"{len(seeds) - line_refused}/{len(seeds)} calibrated, "
                      f"{max(ratios, default=float('nan')):.3f}x the oracle at worst, "
                      f"{min(its, default=0)}-{max(its, default=0)} iterations")
                sys.stdout.flush()
    print(f"  {total - refused}/{total} calibrated; worst {worst_ratio:.3f}x the oracle (goal <= 1.2); "
          f"decisions differing across row orders on {differing}; parameters moved by at most {worst_move:.1e} std")


def other_seeds(arms: int = 100, poses: int = 150) -> None:
    """Arms the benchmark's other parts never draw (seeds 1000..), near and up to 5x as far off, with
    their unmodelled errors: none may be refused."""
    refused, worst = 0, 0.0
    for k in range(arms):
        seed, scale = 1000 + k, (1.0, 3.0, 5.0)[k % 3]
        truth = perturbed_geometry(seed, scale=scale)
        if plausibility.problems(truth, toggle_slack_mm=0.0):  # the drawn truth would jam in its own workspace: no arm
            continue
        train, test = data_set(truth, drawn(seed), poses, seed)
        result, _, refusal = decisions(train)
        if refusal:
            refused += 1
            print(f"    refused: seed {seed} x{scale:g}: {refusal[:150]}")
            continue
        worst = max(worst, held_out_rms(result.estimate, test))
    print(f"{arms} arms of other seeds (x1, x3, x5 in turn; {poses} poses, unmodelled errors): {refused} refused; "
          f"worst held-out RMS {worst:.4f} mm")


def write_csv(path: Path, n: int, seed: int = 42, scale: float = 4.0) -> None:
    truth = perturbed_geometry(seed, scale=scale)
    angles = candidate_poses(min(n, 20_000), seed=seed)
    angles = angles[np.arange(n) % len(angles)] + np.random.default_rng(n).normal(0, 0.01, (n, 3))
    points = measured_points(truth, angles, NOISE, seed=n, errors=drawn(seed))
    np.savetxt(path, np.hstack([angles, points]), delimiter=",", fmt="%.6f",
               header="base_deg,left_deg,right_deg,x_mm,y_mm,z_mm", comments="")


def process(sizes=((10_000, 3), (1_000_000, 1))) -> None:
    print("the whole `swiftpro_calibrate fit` process (start-up, reading, terms, fit, 5-fold validation, "
          "writing), on an arm ~7 mm off nominal with its unmodelled errors:")
    with tempfile.TemporaryDirectory() as folder:
        for n, repeats in sizes:
            data, out = Path(folder) / f"poses-{n}.csv", Path(folder) / f"calibration-{n}.yaml"
            write_csv(data, n)
            times = []
            for _ in range(repeats):
                start = time.perf_counter()
                done = subprocess.run([str(CLI), "fit", str(data), "--out", str(out), "--quiet"], capture_output=True,
                                      text=True, timeout=600)
                times.append(time.perf_counter() - start)
                if done.returncode != 0:
                    raise SystemExit(f"swiftpro_calibrate failed: {done.stderr}")
            held_out = next(line for line in done.stdout.splitlines() if line.startswith("held-out"))
            print(f"  {n:>9,} poses: {np.median(times):6.2f} s (median of {repeats}; target "
                  f"{'1' if n <= 10_000 else '60'} s); {held_out}")
            sys.stdout.flush()


def speed(sizes=(1_000, 10_000, 100_000, 1_000_000)) -> None:
    truth = perturbed_geometry(7)
    base = candidate_poses(20_000, seed=1)
    print("speed of the fit alone (the geometry alone, rigid data, to convergence from the nominal geometry, "
          "identifiability included, no validation):")
    for n in sizes:
        angles = base[np.arange(n) % len(base)] + np.random.default_rng(n).normal(0, 0.01, (n, 3))
        data = PoseData(angles, measured_points(truth, angles, NOISE, seed=n))
        start = time.perf_counter()
        result = fit(data)
        elapsed = time.perf_counter() - start
        print(f"  {n:>9,} poses: {elapsed:7.2f} s  ({result.iterations} iterations, {elapsed / n * 1e6:.1f} us/pose, "
              f"RMS {result.rms_after_mm:.4f} mm)")
        sys.stdout.flush()


def median_seconds(run, repeats: int = 3) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), result


def scipy_fits(problem: Problem, columns: list[int], methods) -> list[tuple[str, float, float, int]]:
    """scipy.optimize.least_squares with 2-point finite differences on our residual function, from the
    nominal geometry, over ``columns``: (method, seconds, RMS mm, function evaluations incl. the FD ones)."""
    n = len(problem.data)
    x0 = Geometry.nominal().values[columns]
    calls = [0]

    def residuals(x):
        calls[0] += 1
        values = Geometry.nominal().values.copy()
        values[columns] = x
        try:
            return problem.residuals(Estimate(Geometry(values)))[0].ravel()
        except CalibrationError:  # a step outside the mechanism's range: a large, flat penalty
            return np.full(3 * n, 1e3)

    out = []
    for label, options in methods:
        calls[0] = 0
        start = time.perf_counter()
        reference = least_squares(residuals, x0, jac="2-point", **options)
        elapsed = time.perf_counter() - start
        rms = float(np.sqrt(np.mean(np.sum(reference.fun.reshape(-1, 3)[:n] ** 2, axis=1))))
        out.append((label, elapsed, rms, calls[0]))
    return out


def versus_scipy(sizes=(2000, 10000), data_seeds=(2, 5, 8)) -> None:
    """Side by side on the same data, model (the prior's rows included) and start: every parameter
    from nominal. scipy gets each of its methods; its fastest is the one compared. Its evaluation
    count swings with the data (the weakly seen directions), hence several data sets."""
    truth = perturbed_geometry(7)
    print("versus scipy.optimize.least_squares (2-point finite differences) on the same problem (24 parameters, "
          "the prior's rows); ours = median of 3 fits")
    for n in sizes:
        for data_seed in data_seeds:
            angles = candidate_poses(n, seed=data_seed)
            data = PoseData(angles, measured_points(truth, angles, NOISE, seed=data_seed + 1))
            fit(data)  # warm-up (thread pool, caches)
            t_ours, ours = median_seconds(lambda: fit(data))
            problem = Problem(data)
            runs = scipy_fits(problem, list(range(len(problem.names))),
                              (("trf", {"method": "trf"}), ("trf x_scale=jac", {"method": "trf", "x_scale": "jac"}),
                               ("lm", {"method": "lm"})))
            best = min(runs, key=lambda r: r[1])
            rms = max(r[2] for r in runs)
            print(f"  {n:>6} poses, data {data_seed}: ours {t_ours:.3f} s (RMS {ours.rms_after_mm:.5f} mm); scipy "
                  f"{best[1]:.3f} s by {best[0]} ({best[3]} evaluations, RMS <= {rms:.5f} mm) "
                  f"-> {best[1] / t_ours:.1f}x")
            sys.stdout.flush()


if __name__ == "__main__":
    ordinary_arms()
    other_seeds()
    accuracy()
    verdict()
    small_data_verdict()
    process()
    versus_scipy()
    speed()
