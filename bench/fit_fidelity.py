"""Benchmark: how faithful the default fit is, per built-in planar table.

Reproduce:  python bench/fit_fidelity.py [--markdown FILE]     (about 3 minutes, 2 cores)

Per table, for the default fit (``cosim fit NAME``) and for ``--keep-damping-from 0.1``:

* the orders and states;
* the **family check** (:mod:`soil_fmu.family`): the worst steady peak of the paper's
  platform with its masses and inertias x 1/4 .. 4 against the table's own (cubic splines
  between rows), peaks inside the band; beside it the same check of an unconstrained
  rational approximation of the same table (scipy's AAA, degree 8 per entry, unstable
  poles allowed: no time-domain model can have them), the anchor of what the data allow;
* the **loss factor** ``Im K / Re K`` at 0.1 Hz, model over table, per diagonal entry
  (:mod:`soil_fmu.losses`; below the lowest row the table's is ``H0 + Omega C`` through
  its two lowest rows);
* **K(0)** (worst entry against the table's, and the table's own uncertainty) and **D1**
  (the model's over ``Im K / Omega`` at the top row, per diagonal entry);
* the fit's time against the baseline ``python -c "import cosim.api"`` measured in the
  same run.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
import warnings

import numpy as np


def aaa_model(omega, K, degree: int = 8):
    """Per entry scipy's AAA of ``degree`` on ``i Omega``, as an object with a
    ``frequency_response`` (for :func:`soil_fmu.family.family_check`)."""
    from scipy.interpolate import AAA

    n = K.shape[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f = [[AAA(1j * omega, K[:, i, j], max_terms=degree + 1) for j in range(n)]
             for i in range(n)]

    class Rational:
        def frequency_response(self, w):
            w = np.atleast_1d(np.asarray(w, float))
            return np.array([[f[i][j](1j * w) for j in range(n)] for i in range(n)]
                            ).transpose(2, 0, 1)
    return Rational()


def row(name: str, keep: float | None, base: float) -> list[str]:
    from soil_fmu import datasets
    from soil_fmu.family import family_check, worst
    from soil_fmu.fitting import FitOptions, fit_table
    from soil_fmu.losses import model_loss, table_loss
    from ssi_kernel.platform import Platform

    ds = datasets.get(name)
    t = time.perf_counter()
    res = fit_table(ds.load(), FitOptions(keep_damping_from=keep), **ds.conversion)
    seconds = time.perf_counter() - t
    fam = worst(res.family_check())
    anchor = worst(family_check([(b.omega, b.K_data, aaa_model(b.omega, b.K_data), b.dofs)
                                 for b in res.blocks], Platform()))
    at = np.array([2 * math.pi * 0.1])
    loss, k0, d1 = [], [], []
    for b in res.blocks:
        ratio = model_loss(b.model, at)[0] / table_loss(b.omega, b.K_data, at)[0]
        loss += [f"{d} {r:.2f}" for d, r in zip(b.dofs, ratio)]
        st = b.limits["static"]
        k0.append(max(abs(v) for v in np.ravel(st["deviation"])))
        unc = st.get("uncertainty")
        k0[-1] = (k0[-1], max(np.ravel(unc)) if unc is not None else float("nan"))
        dp = b.limits["dashpot"]
        d1 += [f"{d} {m / t_:.2f}" for d, m, t_ in zip(
            b.dofs, np.diag(np.asarray(dp["model"])), np.diag(np.asarray(dp["table"])))]
    orders = " / ".join(str(b.order) for b in res.blocks)
    return [name + (f", keep damping from {keep:g} Hz" if keep else ""),
            f"{orders} ({res.model.n_states})",
            f"{fam['peak_deviation']:+.1%} ({fam['dof']}, x{fam['factor']:g})" if fam
            else "no peak inside the band",
            f"{anchor['peak_deviation']:+.1%}" if anchor else "-", ", ".join(loss),
            f"{max(k for k, _ in k0):.4%} (+- {max(u for _, u in k0):.1e})", ", ".join(d1),
            f"{seconds:.1f} s ({seconds / base:.0f}x)"]


def main(argv=None) -> int:
    from soil_fmu import datasets

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", metavar="FILE", default=None)
    ap.add_argument("--tables", nargs="*", default=None, help="default: every planar one")
    args = ap.parse_args(argv)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import cosim.api"], check=True)
    base = time.perf_counter() - t
    head = ["table", "orders (states)", "family check, worst peak", "AAA anchor",
            "loss factor at 0.1 Hz, model / table", "K(0), worst entry (table's +-)",
            "D1 / table's Im K / Omega at the top row", "fit time (/ import)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name in args.tables or datasets.names("planar"):
        for keep in (None, 0.1):
            lines.append("| " + " | ".join(row(name, keep, base)) + " |")
            print(lines[-1], flush=True)
    text = (f"baseline: python -c 'import cosim.api' {base:.2f} s\n\n" + "\n".join(lines)
            + "\n")
    if args.markdown:
        from soil_fmu.files import write_text_atomic

        write_text_atomic(args.markdown, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
