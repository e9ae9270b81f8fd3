"""Compare the pile-group generator with the BEM-FEM tables of the paper's groups.

Reproduce:  python bench/generator_vs_bem.py [--plot FIG.png]

Same configuration as the built-in BEM tables (3x3, s/d = 5, L/d = 15, Ep/Es = 1000,
nu = 0.4, rho_s/rho_p = 0.7, soil damping 0.05, pile damping 0.01, rows raked 10 deg,
stratum H/d = 15).  Printed: the static values (lowest frequency of each table) and, per
component, the relative RMS difference of the curves over 0 < a0 <= 1 (generator
interpolated on the BEM grid), with the time of the generator against the time of reading
the BEM table (the baseline of the same run).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from soil_fmu import datasets
from soil_fmu.pilegroup import PileGroup, pile_group_table
from soil_fmu.tables import COMPONENTS


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plot", default=None, metavar="FIG.png")
    args = ap.parse_args()
    figs = []
    for case, H in (("halfspace", None), ("stratum", 15.0)):
        t0 = time.perf_counter()
        bem = datasets.get(case).load()
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()
        gen = pile_group_table(PileGroup(rake_deg=10.0, stratum_H_over_d=H), bem.frequency)
        t_gen = time.perf_counter() - t0
        print(f"\n{case}: generator {t_gen * 1e3:.0f} ms for {len(bem)} frequencies "
              f"(reading the BEM table: {t_read * 1e3:.1f} ms)")
        print(f"{'component':<10} {'BEM static':>22} {'generator static':>22} {'ratio':>6} "
              f"{'curve rel RMS diff':>19}")
        for c in COMPONENTS:
            b, g = bem.components[c], gen.components[c]
            rms = np.sqrt(np.sum(np.abs(g - b) ** 2) / np.sum(np.abs(b) ** 2))
            print(f"{c:<10} {b[0].real:>11.4g}{b[0].imag:+10.3g}i {g[0].real:>11.4g}"
                  f"{g[0].imag:+10.3g}i {g[0].real / b[0].real:6.2f} {rms:19.1%}")
        figs.append((case, bem, gen))
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 5, figsize=(22, 7.5))
        for r, (case, bem, gen) in enumerate(figs):
            for k, c in enumerate(COMPONENTS):
                ax = axes[r, k]
                ax.plot(bem.frequency, bem.components[c].real, "b-", label="Re BEM")
                ax.plot(bem.frequency, bem.components[c].imag, "r-", label="Im BEM")
                ax.plot(gen.frequency, gen.components[c].real, "b--", label="Re generator")
                ax.plot(gen.frequency, gen.components[c].imag, "r--", label="Im generator")
                ax.set(title=f"{case}: {c}", xlabel="a0")
                ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=90)
        print(f"\nwrote {args.plot}")


if __name__ == "__main__":
    main()
