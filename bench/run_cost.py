"""Benchmark: what ``cosim run`` spends its time on, against the simulations it reports.

Reproduce:  python bench/run_cost.py            (one whole ``cosim run``: 2-3 minutes)
            python bench/run_cost.py --profile run.prof   (and a cProfile of it)

Runs the main job (:func:`cosim.api.study`, all defaults, the six-DOF study beside it)
once in this process with a recording :class:`cosim.phases.Reporter`, and prints its
wall time, the time of the simulations it reports (the phases named
``cosim.study.RUN_UP`` and ``cosim.study.COSIMULATION``: the four planar and two six-DOF
monolithic run-ups, the two planar and one six-DOF co-simulations), their ratio, and
every phase's time and share, grouped (fits, simulations, converged references, FMUs and
their analysis, modal tables and Campbell diagram, response checks, stability maps,
report).
"""

from __future__ import annotations

import argparse
import cProfile
import re
import tempfile
import time
from collections import defaultdict
from datetime import date

from cosim import api
from cosim.phases import reporting
from cosim.study import COSIMULATION, RUN_UP

GROUPS = (("simulations", (RUN_UP, COSIMULATION)), ("fits", ("fit",)),
          ("converged references", ("converged reference",)),
          ("FMUs and their analysis", ("FMUs",)),
          ("modal tables, Campbell diagram", ("modal tables",)),
          ("steady state, response checks", ("response check",)),
          ("stability maps", ("stability map",)), ("report", ("report",)))


def group_of(name: str) -> str:
    for label, keys in GROUPS:
        if any(k in name for k in keys):
            return label
    return "other"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", metavar="FILE", help="write a cProfile of the run there")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp, reporting(None) as rep:
        prof = cProfile.Profile() if args.profile else None
        t0 = time.perf_counter()
        if prof:
            prof.enable()
        api.study(tmp, log=lambda line: None)
        if prof:
            prof.disable()
            prof.dump_stats(args.profile)
        total = time.perf_counter() - t0
    outer = [(n, s) for n, s in rep.times if " > " not in n]
    sims = sum(s for n, s in outer if group_of(n) == "simulations")
    print(f"bench/run_cost.py, {date.today()}: cosim run (api.study, all defaults)")
    print()
    print(f"whole run {total:.1f} s; its simulations {sims:.1f} s; ratio {total / sims:.2f}")
    print()
    by = defaultdict(float)
    for n, s in outer:
        by[group_of(n)] += s
    by["outside any phase"] = total - sum(s for _, s in outer)
    print("| share | seconds | % |")
    print("|---|---|---|")
    for label, s in sorted(by.items(), key=lambda kv: -kv[1]):
        print(f"| {label} | {s:.1f} | {100 * s / total:.0f} |")
    print()
    print("| phase | seconds |")
    print("|---|---|")
    for n, s in outer:
        print(f"| {re.sub(r'[|]', '/', n)} | {s:.2f} |")


if __name__ == "__main__":
    main()
