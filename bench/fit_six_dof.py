"""Benchmark: the default fit of every built-in six-DOF table, block by block.

Reproduce:  python bench/fit_six_dof.py            (about 2 minutes on 2 cores)

Per table and block (the blocks the table couples): the order chosen automatically, the
states, the worst entry's RMS and maximum local relative error |dK| / sqrt(|K_ii| |K_jj|)
over the table's frequencies, the largest deviation of K(0) from the table's (kept within
the table's own uncertainty, ``soil_fmu.limits.static_limit``), passivity (Hamiltonian
test) and the fit's wall time; then per table the response check's peak deviations per
DOF (the check platform,
``ssi_kernel.rigid_platform.check_platform``).  Prints Markdown tables
(docs/fitting.md).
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
          "K(0) deviation (table's +-) | passive | fit time |")
    print("|---|---|---|---|---|---|---|---|---|")
    checks = {}
    for name in datasets.names("six-dof"):
        ds = datasets.get(name)
        t0 = time.perf_counter()
        res = fit_table(ds.load(), **ds.conversion)
        dt = time.perf_counter() - t0
        checks[name] = res.response_check()
        for b in res.blocks:
            worst = max(b.errors.items(), key=lambda kv: kv[1]["local_rms"])
            local_max = max(e["local_max"] for e in b.errors.values())
            k0 = (float(np.max(np.abs(np.asarray(b.limits["static"]["deviation"]))))
                  if b.limits else float("nan"))
            unc = (float(np.max(b.limits["static"]["uncertainty"]))
                   if b.limits and "uncertainty" in b.limits["static"] else float("nan"))
            print(f"| {name} | {{{', '.join(b.dofs)}}} | {b.order} | {b.model.n_states} | "
                  f"{100 * worst[1]['local_rms']:.1f} % ({worst[0]}) | {100 * local_max:.1f} % "
                  f"| {100 * k0:.2f} % (+- {100 * unc:.2f} %) | "
                  f"{'yes' if b.passivity['passive'] else 'NO'} | "
                  f"{dt:.0f} s |", flush=True)
    print("\nresponse check (the check platform: the paper's, its rotor 1 m off the centre, "
          "axis turned 30 degrees), model peak / table peak - 1 over the band:\n")
    dofs = ["ux", "uy", "uz", "rxL", "ryL", "rzL"]
    print("| table | " + " | ".join(dofs) + " |")
    print("|---|" + "---|" * len(dofs))
    for name, check in checks.items():
        print(f"| {name} | " + " | ".join(
            f"{100 * check[d]['peak_deviation']:+.2f} %" if d in check else "-"
            for d in dofs) + " |")


if __name__ == "__main__":
    main()
