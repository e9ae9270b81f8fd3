"""Benchmark: the monolithic run-up with a spinning rotor against the same run at rest.

Reproduce:  python bench/spinning.py            (about 1 minute on 2 cores)

Models: the default fits of the six-DOF BEM-FEM tables (``halfspace-6dof``,
``stratum-6dof``) under the six-DOF study's platform (rotor off the centre and turned,
:func:`cosim.study6.study_platform`).  Runs (1 ms steps, rows every 5 ms):

* the paper's 250 s run-up (1 rad/s^2 to 180 rad/s), ``J_p`` = 46000 kg m^2 (the
  rotor's own inertia about its axis, :data:`cosim.study6.CAMPBELL_POLAR`) against
  ``J_p = 0``;
* a 30 s run-up to 150 rad/s (5 rad/s^2), ``J_p`` = 3000 kg m^2, against ``J_p = 0``.

Each pair is timed in this one process, interleaved, best of ``REPEAT``; the ratio is
spinning / resting.  Also printed: the peaks' largest relative difference between the two
(what the spin changes), the interpolant's node count and error
(:mod:`cosim.gyroscopic`), and the work estimate of :mod:`cosim.budget` against the
measured time.
"""

from __future__ import annotations

import time
from datetime import date

from cosim.api import estimate_run
from cosim.monolithic import simulate_monolithic
from cosim.study6 import CAMPBELL_POLAR, study_platform
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table
from ssi_kernel.speed import run_up

REPEAT = 3
RUNS = {"paper run-up, 250 s": (run_up(), CAMPBELL_POLAR),
        "30 s to 150 rad/s": (run_up(beta0=5.0, t_e=30.0, t_f=30.0), 3000.0)}


def main() -> None:
    print(f"bench/spinning.py, {date.today()}: monolithic run-up at 1 ms, best of {REPEAT}")
    print()
    print("| model | states | run | J_p [kg m^2] | resting [s] | spinning [s] | ratio | "
          "peaks changed | nodes, error | estimate / measured (rest, spin) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for case in ("halfspace-6dof", "stratum-6dof"):
        ds = datasets.get(case)
        model = fit_table(ds.load(), FitOptions(platform=study_platform()),
                          **ds.conversion).model
        L = model.scaling_length
        for label, (profile, jp) in RUNS.items():
            rest, spin = study_platform(0.0).scaled(L), study_platform(jp).scaled(L)
            times = {"rest": [], "spin": []}
            runs = {}
            for _ in range(REPEAT):
                for key, plat in (("rest", rest), ("spin", spin)):
                    t0 = time.perf_counter()
                    runs[key] = simulate_monolithic(model, plat, profile, 1e-3,
                                                    output_step=5e-3)
                    times[key].append(time.perf_counter() - t0)
            tr, ts = min(times["rest"]), min(times["spin"])
            changed = max(abs(runs["spin"].peaks[d] / runs["rest"].peaks[d] - 1)
                          for d in model.dofs)
            facts = runs["spin"].meta["gyroscopic_interpolant"]
            est = [estimate_run(1e-3, profile.t_end, output_step=5e-3, model=model,
                                platform=plat, profile=profile)["seconds"]
                   for plat in (rest, spin)]
            print(f"| {case} | {model.n_states} | {label} | {jp:g} | {tr:.2f} | {ts:.2f} | "
                  f"{ts / tr:.2f} | {changed:.1%} | {facts['nodes']}, "
                  f"{facts['error']:.1e} | {est[0] / tr:.2f}, {est[1] / ts:.2f} |")


if __name__ == "__main__":
    main()
