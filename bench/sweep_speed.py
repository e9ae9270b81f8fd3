"""Benchmark: a parameter study on Dask against a serial loop, in one process.

Reproduce:  python bench/sweep_speed.py            (64 cases, ~1 min on 2 cores)
            python bench/sweep_speed.py --cases 16 --workers 2

64 monolithic run-ups of the paper (stratum, vector fit, 1 rad/s^2 to 180 rad/s, 250 s,
h = 1 ms; soil stiffness 0.5..1.5 x 8 and eccentricity x 8): the same cases (a) in a
serial loop of ``cosim.sweep.run_case`` (one BLAS thread, like each worker), (b) through
``run_sweep`` on a LocalCluster of one worker (the engine's overhead per case: scatter,
scheduling, result transfer, CSV),
(c) on a LocalCluster of ``--workers`` single-threaded processes (the speed-up), and the
projected wall time of 10,000 such cases on N workers, from the measured time per case
and overhead.  Cluster start-up is timed separately and not part of the overhead.
"""

from __future__ import annotations

import os

# one BLAS thread in this process too, as in the single-threaded Dask workers (set before
# numpy loads): otherwise the serial loop already uses both cores inside numpy
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import dask  # noqa: E402
import numpy as np  # noqa: E402
from distributed import LocalCluster  # noqa: E402

from cosim.sweep import expand, local_worker_config, run_case, run_sweep  # noqa: E402
from soil_fmu import datasets  # noqa: E402
from soil_fmu.fitting import FitOptions, fit_table  # noqa: E402

BASE = {"m_r": 6000.0, "J_r": 196000.0, "e_r": 5.0 / 6.0 * 1e-3, "h_r": 5.0, "m_f": 18000.0,
        "J_f": 59960.0, "h_f": 0.4, "profile": "run-up", "beta0": 1.0, "t_e": 180.0,
        "t_end": 250.0, "omega0": 180.0, "t_hold": 20.0, "step": 1e-3, "mode": "monolithic",
        "algorithm": "ecp"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=64, help="a square number: n x n cases")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    args = ap.parse_args()
    k = int(round(np.sqrt(args.cases)))
    varied = {"soil_stiffness": np.linspace(0.5, 1.5, k).tolist(),
              "e_r": np.linspace(4e-4, 1.2e-3, k).tolist()}
    ds = datasets.get("stratum")
    model = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                      **ds.conversion).model
    cases = expand(varied)
    md = model.to_dict()
    t0 = time.perf_counter()
    serial = [run_case(md, BASE, c) for c in cases]
    t_serial = time.perf_counter() - t0
    assert all(r["status"] == "ok" for r in serial)
    per_case = t_serial / len(cases)
    print(f"{len(cases)} cases (stratum, paper run-up 250 s at h = 1 ms, monolithic)")
    print(f"serial loop:                 {t_serial:7.2f} s   ({per_case * 1e3:.0f} ms per case)")
    small = {"soil_stiffness": varied["soil_stiffness"][: max(1, k // 2)],
             "e_r": varied["e_r"][: max(1, k // 2)]}
    n_small = len(expand(small))
    results = {}
    for n in sorted({1, args.workers}):
        t0 = time.perf_counter()
        with dask.config.set(local_worker_config()), LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None):
            pass
        t_start = time.perf_counter() - t0
        times = {}
        for label, v in (("small", small), ("all", varied)):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                res = run_sweep(model, BASE, v, tmp, workers=n)
                times[label] = time.perf_counter() - t0
            assert res.failed == 0
        marginal = (times["all"] - times["small"]) / (len(cases) - n_small)
        results[n] = (times["all"], t_start, marginal)
        print(f"run_sweep, {n} worker(s): {times['all']:7.2f} s for {len(cases)} cases, "
              f"{times['small']:6.2f} s for {n_small} (cluster start-up alone {t_start:.1f} s); "
              f"marginal {marginal * 1e3:.0f} ms per case")
    t1, s1, m1 = results[1]
    overhead = m1 - per_case
    fixed = t1 - len(cases) * m1
    print(f"engine overhead per case (1 worker, marginal): {overhead * 1e3:.1f} ms = "
          f"{overhead / per_case:.1%} of a case (target <= 5 %); fixed cost per study "
          f"(cluster start and stop, warm-up, chart) {fixed:.1f} s")
    tn, sn, mn = results[args.workers]
    print(f"speed-up on {args.workers} workers against the serial loop: throughput "
          f"{per_case / mn:.2f}x (target >= 1.8x), whole study with its fixed cost "
          f"{t_serial / tn:.2f}x")
    overhead = max(overhead, 0.0)
    print("projected wall time of 10,000 such cases (time per case + overhead, evenly "
          "spread, plus the fixed cost):")
    for n in (2, 16, 64, 256):
        print(f"  {n:4d} workers: {(10000 * (per_case + overhead) / n + fixed) / 60:8.1f} min")


if __name__ == "__main__":
    main()
