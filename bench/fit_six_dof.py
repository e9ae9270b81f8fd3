"""Benchmark: the default fit of every built-in six-DOF table, block by block.

Reproduce:  python bench/fit_six_dof.py            (about 5 minutes on 2 cores)

Per table and block (the blocks the table couples): the order chosen automatically, the
states, the worst entry's RMS and maximum local relative error |dK| / sqrt(|K_ii| |K_jj|)
over the table's frequencies, the largest deviation of K(0) from the table's (kept within
0.5 % per entry), passivity (Hamiltonian test) and the fit's wall time.  Prints a
Markdown table (docs/fitting.md).
"""

from __future__ import annotations

import time
from datetime import date

import numpy as np

from soil_fmu import datasets
from soil_fmu.fitting import fit_table


def main() -> None:
    print(f"# default fits of the six-DOF built-in tables, {date.today()}\n")
    print("| table | block | order | states | local RMS (worst entry) | local max | "
          "K(0) deviation | passive | fit time |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in datasets.names("six-dof"):
        ds = datasets.get(name)
        t0 = time.perf_counter()
        res = fit_table(ds.load(), **ds.conversion)
        dt = time.perf_counter() - t0
        for b in res.blocks:
            worst = max(b.errors.items(), key=lambda kv: kv[1]["local_rms"])
            local_max = max(e["local_max"] for e in b.errors.values())
            k0 = (float(np.max(np.abs(np.asarray(b.limits["static"]["deviation"]))))
                  if b.limits else float("nan"))
            print(f"| {name} | {{{', '.join(b.dofs)}}} | {b.order} | {b.model.n_states} | "
                  f"{100 * worst[1]['local_rms']:.1f} % ({worst[0]}) | {100 * local_max:.1f} % "
                  f"| {100 * k0:.2f} % | {'yes' if b.passivity['passive'] else 'NO'} | "
                  f"{dt:.0f} s |", flush=True)


if __name__ == "__main__":
    main()
