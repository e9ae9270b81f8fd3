"""Benchmark: accuracy of the co-simulation algorithms against a converged reference.

Reproduce:  python bench/cosim_accuracy.py                    (everything below, ~15 min)
            python bench/cosim_accuracy.py --runs paper        (the paper's run-up only)
            python bench/cosim_accuracy.py --algorithms ecp --steps 1e-3 5e-3

For every case (the two paper cases with their vector fits, and a passive 3x3 network
whose w is coupled with u and phiL), every run-up (the paper's 1 rad/s^2 to 180 rad/s,
250 s; and 3 and 6 rad/s^2 to 168 rad/s), every algorithm of ``cosim.master`` and the
steps h = 0.5, 1, 2, 5, 10 ms: the relative error of the peaks of w, u, phiL and of the
whole histories (max over the run of |q - q_ref| / max|q_ref|, the worst DOF), against
``cosim.reference.converged_reference`` on the same communication grid: the monolithic
solution at h_ref << h, whose own error estimate is printed with it.  It shares nothing
with the co-simulation's discretization.  The observed order is
``log(e(h2)/e(h1)) / log(h2/h1)`` of the history error between successive steps.  A
diverging run is listed as 'diverged (t)'.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from conftest import network_model  # noqa: E402

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu  # noqa: E402
from cosim.master import ALGORITHMS, CosimDiverged, platform_parameters, simulate_cosim  # noqa: E402
from cosim.reference import converged_reference, history_errors  # noqa: E402
from soil_fmu import datasets  # noqa: E402
from soil_fmu.fitting import FitOptions, fit_table  # noqa: E402
from ssi_kernel.platform import Platform  # noqa: E402
from ssi_kernel.speed import run_up  # noqa: E402

RUNS = {"paper": (1.0, 180.0, 250.0), "fast3": (3.0, 56.0, 60.0), "fast6": (6.0, 28.0, 30.0)}


def models(names):
    out = {}
    for name in names:
        if name == "coupled":
            out[name] = network_model(3, 3, seed=1, scale=(3e8, 2e6, 3e3))[0]
        else:
            ds = datasets.get(name)
            out[name] = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                                  **ds.conversion).model
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="+", default=list(RUNS), choices=list(RUNS))
    ap.add_argument("--steps", type=float, nargs="+", default=[5e-4, 1e-3, 2e-3, 5e-3, 1e-2])
    ap.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS))
    ap.add_argument("--cases", nargs="+", default=["halfspace", "stratum", "coupled"])
    args = ap.parse_args()
    pl = Platform()
    with tempfile.TemporaryDirectory() as tmp:
        for case, model in models(args.cases).items():
            for run in args.runs:
                prof = run_up(*RUNS[run])
                soil = build_soil_fmu(model, Path(tmp) / case / "SoilImpedance.fmu")
                rotor = build_rotor_fmu(model.dofs, Path(tmp) / case / run / "RotorPlatform.fmu",
                                        platform_parameters(pl, prof))
                refs = {h: converged_reference(model, pl, prof, h) for h in args.steps}
                est = max(max(r.error.values()) for r in refs.values())
                print(f"\n{case}, {prof.describe()}: relative errors against the converged "
                      f"reference (its own error estimate <= {est:.1e})", flush=True)
                print(f"{'algorithm':<20} {'h [ms]':>6} {'peak w':>9} {'peak u':>9} "
                      f"{'peak phiL':>9} {'history':>9} {'order':>6} {'E resid':>9} "
                      f"{'wall [s]':>8}", flush=True)
                for alg in args.algorithms:
                    prev = None
                    for h in args.steps:
                        t0 = time.perf_counter()
                        try:
                            r = simulate_cosim(soil, rotor, pl, prof, h, algorithm=alg)
                        except CosimDiverged as exc:
                            msg = f"diverged at t = {exc.time:.3g} s"
                            print(f"{alg:<20} {h * 1e3:6.3g} {msg:>38} {'':>6} {'':>9} "
                                  f"{time.perf_counter() - t0:8.1f}", flush=True)
                            prev = None
                            continue
                        err = history_errors(r.run, refs[h].run)
                        peaks = [err[d][0] for d in model.dofs]
                        hist = max(e[1] for e in err.values())
                        order = ""
                        if prev is not None and hist > 0 and prev[1] > 0:
                            order = f"{math.log(hist / prev[1]) / math.log(h / prev[0]):6.2f}"
                        prev = (h, hist)
                        print(f"{alg:<20} {h * 1e3:6.3g} " + " ".join(f"{e:9.2e}" for e in peaks)
                              + f" {hist:9.2e} {order:>6} "
                              f"{r.energy_residual / r.rotor_work:9.1e} {r.seconds:8.1f}",
                              flush=True)


if __name__ == "__main__":
    main()
