"""Benchmark: the monolithic reference on the paper's 250 s run-up at h = 1e-4 s.

Reproduce:  python bench/monolithic.py            (full run, about a minute with the baseline)
            python bench/monolithic.py --t-end 50 (shorter)

For each paper case (vector-fitted models, vertical and horizontal-rocking together) it
times ``cosim.monolithic.simulate_monolithic`` (exact modal integration, Hermite forcing)
and, as the baseline measured in the same run, ``scipy.signal.lsim`` on the same coupled
state-space system with the same forcing samples (first-order hold).  Printed: wall times,
the speed ratio baseline / ours, steps per second, and the relative difference of the peaks.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy import signal

from cosim.coupled import build_coupled
from cosim.monolithic import simulate_monolithic
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table
from ssi_kernel.platform import Platform
from ssi_kernel.speed import run_up


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--step", type=float, default=1e-4)
    ap.add_argument("--t-end", type=float, default=250.0)
    ap.add_argument("--no-baseline", action="store_true")
    args = ap.parse_args()
    pl = Platform()
    prof = run_up(1.0, min(180.0, args.t_end), args.t_end)
    n = round(args.t_end / args.step)
    print(f"{prof.describe()}, h = {args.step:g} s, {n} steps")
    print(f"{'case':<10} {'states':>6} {'ours [s]':>9} {'Msteps/s':>9} {'lsim [s]':>9} "
          f"{'ratio':>7} {'peak diff w/u/phiL':>24}")
    for case in datasets.PAPER_CASES:
        ds = datasets.get(case)
        model = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                          **ds.conversion).model
        simulate_monolithic(model, pl, run_up(1.0, 1.0, 1.0), args.step)  # warm-up
        t0 = time.perf_counter()
        res = simulate_monolithic(model, pl, prof, args.step, output_step=100 * args.step)
        ours = time.perf_counter() - t0
        line = (f"{case:<10} {build_coupled(model, pl).n_states:>6} {ours:>9.2f} "
                f"{n / ours / 1e6:>9.2f}")
        if not args.no_baseline:
            sys = build_coupled(model, pl)
            lti = signal.StateSpace(sys.Ac, sys.Bc, np.eye(sys.n_states)[:sys.n],
                                    np.zeros((sys.n, sys.n)))
            t = np.arange(n + 1) * args.step
            F = pl.forces(t, prof, model.dofs)
            t0 = time.perf_counter()
            _, y, _ = signal.lsim(lti, F, t, interp=True)
            base = time.perf_counter() - t0
            diff = [abs(np.abs(y[:, i]).max() - res.peaks[d]) / res.peaks[d]
                    for i, d in enumerate(model.dofs)]
            line += (f" {base:>9.2f} {base / ours:>7.1f} "
                     + " ".join(f"{x:.1e}" for x in diff))
        print(line)


if __name__ == "__main__":
    main()
