"""Benchmark: what six DOFs cost against the planar case.

Reproduce:  python bench/six_dof_cost.py            (about 2 minutes on 2 cores)

Models: the stratum's default planar fit (``stratum``), the six-DOF stratum's default fit
(``stratum-6dof``), and the same six-DOF model with twice the states (realized twice,
each half carrying half the force: the same response, a non-minimal realization of twice
the order).  Platforms: the paper's (planar) and the six-DOF study's (rotor off the centre
and turned, ``cosim.study6.study_platform``).  Measured in this one process, best of
``REPEAT``:

* the monolithic 250 s run-up at 1 ms (``cosim.monolithic.simulate_monolithic``);
* the co-simulation loop (ECP, 1 ms) over the first ``COSIM_SECONDS`` s, both FMUs
  native (C), in microseconds per step;
* the whole command ``cosim simulate`` (monolithic, 250 s at 1 ms) as a process.

Prints a Markdown table with the ratios to the planar case.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

import numpy as np

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.master import platform_parameters, simulate_cosim
from cosim.monolithic import simulate_monolithic
from cosim.study6 import study_platform
from soil_fmu import datasets
from soil_fmu.fitting import fit_table
from soil_fmu.model import SoilModel
from ssi_kernel.platform import Platform
from ssi_kernel.speed import run_up

REPEAT = 3
COSIM_SECONDS = 10.0


def doubled(m: SoilModel) -> SoilModel:
    """``m`` realized twice, each copy with half the memory force: ``K`` unchanged, twice
    the states."""
    nx = m.n_states
    A = np.block([[m.A, np.zeros((nx, nx))], [np.zeros((nx, nx)), m.A]])
    B = np.vstack([m.B, m.B])
    C = np.hstack([m.C, m.C]) / 2
    return SoilModel(A, B, C, m.D0, m.D1, list(m.dofs), m.scaling_length,
                     [{"dofs": list(m.dofs), "states": [0, 2 * nx]}])


def best(f, *args, **kwargs):
    """The shortest wall time [s] of ``REPEAT`` calls ``f(*args, **kwargs)``."""
    times = []
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        f(*args, **kwargs)
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    planar = fit_table(datasets.get("stratum").load(),
                       **datasets.get("stratum").conversion).model
    six = fit_table(datasets.get("stratum-6dof").load(),
                    **datasets.get("stratum-6dof").conversion).model
    cases = [("planar (w, u, phiL)", planar, Platform(L=planar.scaling_length)),
             ("six DOFs", six, study_platform().scaled(six.scaling_length)),
             ("six DOFs, twice the states", doubled(six),
              study_platform().scaled(six.scaling_length))]
    prof = run_up()
    short = run_up(t_e=COSIM_SECONDS, t_f=COSIM_SECONDS)  # the cost per step: any speed
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, (name, model, pl) in enumerate(cases):
            mono = best(simulate_monolithic, model, pl, prof, 1e-3, output_step=5e-3)
            d = Path(tmp) / str(k)
            soil = build_soil_fmu(model, d / "SoilImpedance.fmu", backend="native")
            rotor = build_rotor_fmu(model.dofs, d / "RotorPlatform.fmu",
                                    platform_parameters(pl, short), backend="native")
            cos = best(simulate_cosim, soil, rotor, pl, short, 1e-3, output_step=5e-3)
            us = cos / (COSIM_SECONDS / 1e-3) * 1e6
            mpath = d / "model.json"
            model.to_json(mpath)
            argv = [sys.executable, "-m", "cosim", "simulate", "--soil", str(mpath), "-o",
                    str(d / "r.csv")]
            if model.dofs[0] == "ux":
                pf = d / "p.json"
                pf.write_text(json.dumps(pl.platform.to_dict()))
                argv += ["--platform", str(pf)]
            command = best(subprocess.run, argv, check=True, capture_output=True)
            rows.append((name, model.n_dofs, model.n_states, mono, us, command))
            print(f"  {name}: monolithic {mono:.2f} s, co-simulation {us:.0f} us/step, "
                  f"command {command:.1f} s", file=sys.stderr, flush=True)
    base = rows[0]
    print(f"# six DOFs against planar, {date.today()} (best of {REPEAT}; co-simulation: "
          f"ECP at 1 ms over {COSIM_SECONDS:g} s, both FMUs native)\n")
    print("| model | DOFs | states | monolithic 250 s run-up | ratio | co-simulation per step "
          "| ratio | `cosim simulate` (process) | ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, n, nx, mono, us, command in rows:
        print(f"| {name} | {n} | {nx} | {mono:.2f} s | {mono / base[3]:.2f} | {us:.0f} us | "
              f"{us / base[4]:.2f} | {command:.1f} s | {command / base[5]:.2f} |")


if __name__ == "__main__":
    main()
