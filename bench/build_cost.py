"""Benchmark: ``cosim build-fmus`` against one co-simulated run-up of the same model.

Reproduce:  python bench/build_cost.py            (about 4 minutes on 2 cores)

Models: the stratum's vector fit at the paper's order (planar) and the default fits of
three six-DOF tables (the BEM-FEM half-space and stratum, the generator's pile group on
the half-space), each under the paper's platform (six DOFs: the six-DOF study's, rotor
off the centre and turned, so that every DOF is loaded and analysed).  For each, timed as
fresh processes, best of ``REPEAT``:

* ``cosim build-fmus`` (native FMUs: the compile cached after the first build, the
  accuracy analysis behind the declared step, the SSP, fmpy's validation);
* ``cosim simulate --mode cosim`` of the paper's 250 s run-up at 1 ms (FMUs built by the
  command, rows every 1 ms written).

Prints a Markdown table: states, the declared step, both times and their ratio.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

from cosim.study6 import study_platform
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table

REPEAT = 2
COSIM = str(Path(sys.executable).with_name("cosim"))
CASES = ("stratum", "halfspace-6dof", "stratum-6dof", "pilegroup-halfspace-6dof")


def timed(args) -> tuple[float, str]:
    """The shortest wall time [s] of ``REPEAT`` runs of ``cosim args``, and its output."""
    best, out = float("inf"), ""
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        res = subprocess.run([COSIM, *args], check=True, capture_output=True, text=True)
        dt = time.perf_counter() - t0
        if dt < best:
            best, out = dt, res.stdout + res.stderr
    return best, out


def main() -> None:
    print(f"bench/build_cost.py, {date.today()}: best of {REPEAT}, fresh processes")
    print()
    print("| model | states | declared step | build-fmus [s] | cosim run-up [s] | ratio |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        plat = tmp / "platform.json"
        plat.write_text(json.dumps(study_platform().to_dict()))
        for case in CASES:
            ds = datasets.get(case)
            six = case.endswith("6dof")
            opts = (FitOptions(platform=study_platform()) if six else
                    FitOptions(method="vf", order=ds.paper_order))
            model = fit_table(ds.load(), opts, **ds.conversion).model
            path = tmp / f"{case}.json"
            model.to_json(path)
            extra = ["--platform", str(plat)] if six else []
            tb, out = timed(["build-fmus", "--soil", str(path), "-o", str(tmp / case), *extra])
            m = re.search(r"declared step\s+([\d.]+ \w+)", out)
            tc, _ = timed(["simulate", "--soil", str(path), "--mode", "cosim", "--step",
                           "1e-3", "-o", str(tmp / f"{case}.csv"), *extra])
            print(f"| {case} | {model.n_states} | {m.group(1) if m else '-'} | {tb:.1f} | "
                  f"{tc:.1f} | {tb / tc:.2f} |")


if __name__ == "__main__":
    main()
