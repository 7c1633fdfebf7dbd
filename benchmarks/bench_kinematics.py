"""Kinematics speed: firmware FK and IK of 1e6 poses, vector-loop solve of 1e5 poses (poses/s).

Goals (issue 3): firmware FK/IK >= 5e6 poses/s, vector-loop solve >= 5e5 poses/s on 2 cores.
Both numpy ufunc kernels release the GIL, so the pose arrays are split across the cores.
"""
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from swiftpro_ros.kinematics import firmware, vector_loop
from swiftpro_ros.kinematics.geometry import Geometry

WORKERS = os.cpu_count() or 1


def best_of(repeats: int, run) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def chunked(fn, arrays, workers):
    parts = [np.array_split(a, workers) for a in arrays]
    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(lambda i: fn(*(p[i] for p in parts)), range(workers)))


def main() -> None:
    rng = np.random.default_rng(0)
    n = 1_000_000
    base, left, right = rng.uniform(0, 180, n), rng.uniform(0, 135, n), rng.uniform(0, 119, n)
    ok = firmware.joint_reach(base, left, right) == 0
    base, left, right = base[ok], left[ok], right[ok]
    base, left, right = (np.resize(a, n) for a in (base, left, right))
    points = firmware.fk(base, left, right)
    geometry = Geometry.nominal()
    m = 100_000
    print(f"machine: {WORKERS} cores; best of 5 runs")
    for workers in sorted({1, WORKERS}):
        t_fk = best_of(5, lambda: chunked(firmware.fk, (base, left, right), workers))
        t_ik = best_of(5, lambda: chunked(firmware.ik, points, workers))
        t_vl = best_of(3, lambda: chunked(lambda b, l, r: vector_loop.solve(geometry, b, l, r),
                                          (base[:m], left[:m], right[:m]), workers))
        t_vd = best_of(3, lambda: chunked(lambda b, l, r: vector_loop.solve(geometry, b, l, r, derivatives=True),
                                          (base[:m], left[:m], right[:m]), workers))
        print(f"[{workers} thread(s)] firmware FK  {n / t_fk:12,.0f} poses/s  ({n:,} poses in {t_fk * 1e3:.1f} ms)")
        print(f"[{workers} thread(s)] firmware IK  {n / t_ik:12,.0f} poses/s  ({n:,} poses in {t_ik * 1e3:.1f} ms)")
        print(f"[{workers} thread(s)] vector loop  {m / t_vl:12,.0f} poses/s  ({m:,} poses in {t_vl * 1e3:.1f} ms)")
        print(f"[{workers} thread(s)] vector loop + derivatives {m / t_vd:12,.0f} poses/s")


if __name__ == "__main__":
    main()
