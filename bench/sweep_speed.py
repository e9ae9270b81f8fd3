"""Benchmark: a parameter study on Dask against a serial loop, in one process.

Reproduce:  python bench/sweep_speed.py            (64 cases, ~1 min on 2 cores)
            python bench/sweep_speed.py --cases 16 --workers 2

64 monolithic run-ups of the paper (stratum, vector fit, 1 rad/s^2 to 180 rad/s, 250 s,
h = 1 ms; soil stiffness 0.5..1.5 x 8 and eccentricity x 8): the same cases (a) in a
serial loop of ``cosim.sweep.run_case``, (b) through ``run_sweep`` on a LocalCluster of
one worker (the engine's overhead per case: scatter, scheduling, result transfer, CSV),
(c) on a LocalCluster of ``--workers`` single-threaded processes (the speed-up), and the
projected wall time of 10,000 such cases on N workers, from the measured time per case
and overhead.  Cluster start-up is timed separately and not part of the overhead.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np
from distributed import LocalCluster

from cosim.sweep import expand, run_case, run_sweep
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table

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
    results = {}
    for n in sorted({1, args.workers}):
        t0 = time.perf_counter()
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                          dashboard_address=None):
            pass
        t_start = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = run_sweep(model, BASE, varied, tmp, workers=n)
            t_all = time.perf_counter() - t0
        assert res.ran == len(cases) and res.failed == 0
        results[n] = (t_all, t_start)
        print(f"run_sweep, {n} worker(s):        {t_all:7.2f} s   (of which cluster "
              f"start-up about {t_start:.1f} s)")
    t1, s1 = results[1]
    overhead = (t1 - s1 - t_serial) / len(cases)
    print(f"engine overhead per case (1 worker, start-up excluded): {overhead * 1e3:.1f} ms "
          f"= {overhead / per_case:.1%} of a case (target <= 5 %)")
    tn, sn = results[args.workers]
    speedup = t_serial / (tn - sn)
    print(f"speed-up on {args.workers} workers against the serial loop (start-up excluded): "
          f"{speedup:.2f}x (target >= 1.8x); with start-up {t_serial / tn:.2f}x")
    print("projected wall time of 10,000 such cases (time per case + overhead, evenly "
          "spread, start-up excluded):")
    for n in (2, 16, 64, 256):
        print(f"  {n:4d} workers: {10000 * (per_case + max(overhead, 0.0)) / n / 60:8.1f} min")


if __name__ == "__main__":
    main()
