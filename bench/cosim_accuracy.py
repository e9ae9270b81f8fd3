"""Benchmark: accuracy of the co-simulation algorithms against the monolithic reference.

Reproduce:  python bench/cosim_accuracy.py                  (250 s run-up, both cases)
            python bench/cosim_accuracy.py --t-end 60 --beta0 3   (shorter run-up)

For the paper's two cases (vector-fitted models, the platform FMU and the soil FMU built
for them), every algorithm of ``cosim.master`` and steps h = 0.5, 1, 2, 5, 10 ms: the
relative error of the peaks of w, u, phiL against the monolithic solution at the same
communication points (exact for the linear part), and the observed order of convergence
``log(e(h2)/e(h1)) / log(h2/h1)`` between successive steps.  A diverging run is listed
as 'diverged (t)'; the monolithic run with the same step is the baseline of every row.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.master import ALGORITHMS, CosimDiverged, platform_parameters, simulate_cosim
from cosim.monolithic import simulate_monolithic
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table
from ssi_kernel.platform import Platform
from ssi_kernel.speed import run_up


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=250.0)
    ap.add_argument("--beta0", type=float, default=1.0)
    ap.add_argument("--steps", type=float, nargs="+", default=[5e-4, 1e-3, 2e-3, 5e-3, 1e-2])
    ap.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS))
    ap.add_argument("--cases", nargs="+", default=list(datasets.PAPER_CASES))
    args = ap.parse_args()
    t_e = min(180.0 / args.beta0, args.t_end)
    prof = run_up(args.beta0, t_e, args.t_end)
    pl = Platform()
    print(f"{prof.describe()}")
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases:
            ds = datasets.get(case)
            model = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                              **ds.conversion).model
            soil = build_soil_fmu(model, Path(tmp) / case / "SoilImpedance.fmu")
            rotor = build_rotor_fmu(model.dofs, Path(tmp) / case / "RotorPlatform.fmu",
                                    platform_parameters(pl, prof))
            print(f"\n{case}: relative peak error of w / u / phiL against the monolithic "
                  "reference (same communication points); order of convergence")
            print(f"{'algorithm':<20} {'h [ms]':>7} {'w':>10} {'u':>10} {'phiL':>10} "
                  f"{'order':>6} {'wall [s]':>8}")
            refs = {h: simulate_monolithic(model, pl, prof, h) for h in args.steps}
            for alg in args.algorithms:
                prev = None
                for h in args.steps:
                    t0 = time.perf_counter()
                    try:
                        r = simulate_cosim(soil, rotor, pl, prof, h, algorithm=alg)
                    except CosimDiverged as exc:
                        msg = f"diverged at t = {exc.time:.3g} s"
                        print(f"{alg:<20} {h * 1e3:7.3g} {msg:>32} {'':>6} "
                              f"{time.perf_counter() - t0:8.1f}")
                        prev = None
                        continue
                    ref = refs[h]
                    err = [abs(r.run.peaks[d] - ref.peaks[d]) / ref.peaks[d] for d in model.dofs]
                    worst = max(err)
                    order = ""
                    if prev is not None and worst > 0 and prev[1] > 0:
                        order = f"{math.log(worst / prev[1]) / math.log(h / prev[0]):6.2f}"
                    prev = (h, worst)
                    print(f"{alg:<20} {h * 1e3:7.3g} " + " ".join(f"{e:10.2e}" for e in err)
                          + f" {order:>6} {r.seconds:8.1f}")


if __name__ == "__main__":
    main()
