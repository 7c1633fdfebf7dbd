"""Calibration accuracy and speed on data from the simulated arm (perturbed geometry, sigma 0.02 mm).

Accuracy (issue 6): held-out RMS error within 1.2x of a fit with the true model structure started
at the true parameters (the oracle), and at least 20x lower than the uncalibrated (firmware) error.
Speed: 1e4 poses < 1 s, 1e6 < 60 s, linear between; >= 20x faster than scipy.optimize.least_squares
with finite differences on the same problem, timed side by side (see ``versus_scipy`` for the two
ways scipy is given it).
"""
from __future__ import annotations

import sys
import time

import numpy as np
from scipy.optimize import least_squares

from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.planning import candidate_poses
from swiftpro_calibration.problem import Estimate, Problem
from swiftpro_calibration.solver import FitOptions, fit
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim.dataset import measured_points
from swiftpro_ros.sim.truth import perturbed_geometry

NOISE = 0.02


def held_out_rms(problem_geometry: Geometry, test: PoseData) -> float:
    predicted, _ = Problem(test).predict(Estimate(problem_geometry))
    return float(np.sqrt(np.mean(np.sum((predicted - test.points_mm) ** 2, axis=1))))


def accuracy(seeds=(3, 7, 42), poses: int = 300) -> None:
    print(f"accuracy: {poses} training poses, 2000 held-out poses, noise {NOISE} mm per axis")
    for seed in seeds:
        truth = perturbed_geometry(seed)
        angles = candidate_poses(poses + 2000, seed=100 + seed)
        points = measured_points(truth, angles, NOISE, seed=200 + seed)
        train = PoseData(angles[:poses], points[:poses])
        test = PoseData(angles[poses:], points[poses:])
        ours = fit(train)
        oracle = fit(train, FitOptions(free=tuple(ours.free)), start=truth)
        before = held_out_rms(Geometry.nominal(), test)
        after = held_out_rms(ours.estimate.geometry, test)
        best = held_out_rms(oracle.estimate.geometry, test)
        print(f"  seed {seed:3d}: uncalibrated {before:.3f} mm, calibrated {after:.4f} mm, oracle {best:.4f} mm "
              f"-> {after / best:.3f}x the oracle, {before / after:.0f}x lower than uncalibrated")


def speed(sizes=(1_000, 10_000, 100_000, 1_000_000)) -> None:
    truth = perturbed_geometry(7)
    base = candidate_poses(20_000, seed=1)
    print("speed (fit to convergence from the nominal geometry, both stages, no validation):")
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
        rms = float(np.sqrt(np.mean(np.sum(reference.fun.reshape(-1, 3) ** 2, axis=1))))
        out.append((label, elapsed, rms, calls[0]))
    return out


def versus_scipy(sizes=(2000, 10000), data_seeds=(2, 5, 8)) -> None:
    """Side by side on the same data, model and start. Two ways to hand scipy the problem: as posed
    (all 24 parameters, what one would write without an identifiability analysis), and as our fit
    makes it well posed (only the parameters it chose to identify: a head start scipy cannot find
    itself). scipy gets each of its methods; its fastest is the one compared. On the problem as
    posed scipy's evaluation count swings widely with the data (the null directions), hence
    several data sets."""
    truth = perturbed_geometry(7)
    print("versus scipy.optimize.least_squares (2-point finite differences); ours = median of 3 fits, "
          "choosing the free parameters included, no uncertainty bound (stage 3)")
    for n in sizes:
        for data_seed in data_seeds:
            angles = candidate_poses(n, seed=data_seed)
            data = PoseData(angles, measured_points(truth, angles, NOISE, seed=data_seed + 1))
            # The same least-squares problem for both: without stage 3's uncertainty bound, which
            # changes the problem (fewer parameters, a higher minimum), not the solver.
            options = FitOptions(max_std=None)
            fit(data, options)  # warm-up (thread pool, caches)
            t_ours, ours = median_seconds(lambda: fit(data, options))
            problem = Problem(data)
            line = f"  {n:>6} poses, data {data_seed}: ours {t_ours:.3f} s (RMS {ours.rms_after_mm:.5f} mm)"
            setups = (
                ("as posed (24 parameters)", list(range(len(problem.names))),
                 (("trf", {"method": "trf"}), ("lm", {"method": "lm"}))),
                (f"well posed ({len(ours.free)})", [problem.names.index(x) for x in ours.free],
                 (("trf", {"method": "trf"}), ("trf x_scale=jac", {"method": "trf", "x_scale": "jac"}),
                  ("lm", {"method": "lm"}))),
            )
            for title, columns, methods in setups:
                runs = scipy_fits(problem, columns, methods)
                best = min(runs, key=lambda r: r[1])
                rms = max(r[2] for r in runs)
                line += (f"; scipy {title}: {best[1]:.3f} s by {best[0]} ({best[3]} evaluations, RMS <= {rms:.5f} mm)"
                         f" -> {best[1] / t_ours:.1f}x")
            print(line)
            sys.stdout.flush()


if __name__ == "__main__":
    accuracy()
    versus_scipy()
    speed()
