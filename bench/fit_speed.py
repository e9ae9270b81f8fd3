"""Benchmark: the cost of a default fit against the cost of starting the package.

Reproduce:  python bench/fit_speed.py            (about 2 minutes on 2 cores)
            python bench/fit_speed.py --runs 1

All in one run, each a fresh process timed as a whole (best of ``--runs``):

1. the baseline: ``python -c "import cosim.api"`` (the interpreter, numpy, scipy and the
   package: what any command pays before it works);
2. ``cosim fit halfspace -o M.json`` with all defaults (the planar BEM-FEM table);
3. ``cosim fit halfspace-6dof -o M.json`` (the six-DOF BEM-FEM table);
4. ``cosim fit halfspace --keep-damping-from 0.1`` (the relaxation terms on top).

The goal stated for the fit: (2) at most 2 x (1) + 1 s, (3) at most 3 times that.  The
ratios are printed against the baseline measured in the same run; the in-process time of
each fit is printed beside (the fit alone, without start-up and report).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COSIM = str(Path(sys.executable).with_name("cosim"))


def wall(cmd, runs: int) -> float:
    """The best wall time [s] of ``runs`` runs of ``cmd`` (a fresh process each)."""
    best = float("inf")
    for _ in range(runs):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t)
    return best


def in_process(name: str, **options) -> float:
    """The fit alone [s] in this process (:func:`soil_fmu.fitting.fit_table`)."""
    from soil_fmu import datasets
    from soil_fmu.fitting import FitOptions, fit_table

    ds = datasets.get(name)
    t = time.perf_counter()
    fit_table(ds.load(), FitOptions(**options), **ds.conversion)
    return time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs per command (the best counts)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "m.json")
        base = wall([sys.executable, "-c", "import cosim.api"], args.runs)
        rows = [("cosim fit halfspace", [COSIM, "fit", "halfspace", "-o", out],
                 in_process("halfspace")),
                ("cosim fit halfspace-6dof", [COSIM, "fit", "halfspace-6dof", "-o", out],
                 in_process("halfspace-6dof")),
                ("cosim fit halfspace --keep-damping-from 0.1",
                 [COSIM, "fit", "halfspace", "-o", out, "--keep-damping-from", "0.1"],
                 in_process("halfspace", keep_damping_from=0.1))]
        goal = 2 * base + 1.0
        print(f"baseline: python -c 'import cosim.api' {base:.2f} s; the fit's goal "
              f"2 x baseline + 1 s = {goal:.2f} s (six DOFs: 3 x that, {3 * goal:.2f} s)")
        print(f"{'command':<46} {'wall [s]':>9} {'/ goal':>7} {'fit alone [s]':>14}")
        for label, cmd, alone in rows:
            t = wall(cmd, args.runs)
            g = goal * (3 if "6dof" in label else 1)
            print(f"{label:<46} {t:9.2f} {t / g:7.2f} {alone:14.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
