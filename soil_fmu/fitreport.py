"""Fit report like the paper's section 2 (text) and Figs. 3-6 (data lines, model dots)."""

from __future__ import annotations

import numpy as np

from .fitting import ENTRY_NAMES, FitResult


def _fmt_c(z) -> str:
    z = complex(z)
    return f"{z.real:.6g}{z.imag:+.6g}i"


def format_report(result: FitResult) -> str:
    unit = result.error_unit[1]
    lines = [f"fit of {result.table.source}: method {result.options.method}, "
             f"scaling length L = {result.options.scaling_length:g} m, "
             f"{'symmetrized hr/rh' if result.options.symmetrize else 'hr, rh as given'}"]
    for b in result.blocks:
        lines.append("")
        lines.append(f"block {b.dofs}: order M = {b.order}, {b.model.n_states} internal states, "
                     f"max Re(pole) = {b.model.max_real_pole():.4g} 1/s"
                     + (f", LS condition {b.condition:.2e}" if b.condition else ""))
        lines.append(f"  errors in {unit} (max abs / discrete L2, real and imaginary part; "
                     "relative RMS)")
        lines.append(f"  {'entry':<10} {'Re max':>10} {'Re L2':>10} {'Im max':>10} {'Im L2':>10}"
                     f" {'rel RMS':>9}")
        for name, e in b.errors.items():
            lines.append(f"  {name:<10} {e['re_max_abs']:10.4g} {e['re_l2']:10.4g} "
                         f"{e['im_max_abs']:10.4g} {e['im_l2']:10.4g} {e['rel_rms']:9.3%}")
        if b.deflated:
            lines.append(f"  deflated {len(b.deflated)} unstable eigenvalue(s) (spectral shift, "
                         "eigenvectors kept):")
            for o, s in b.deflated:
                lines.append(f"    * {_fmt_c(o)}  ->  {_fmt_c(s)} 1/s")
            worst_before = max(e["rel_rms"] for e in b.errors_before_deflation.values())
            if b.errors_after_deflation is not None:
                worst_defl = max(e["rel_rms"] for e in b.errors_after_deflation.values())
                worst_refit = max(e["rel_rms"] for e in b.errors.values())
                lines.append(f"  worst relative RMS error before / after deflation / after "
                             f"refit: {worst_before:.3%} / {worst_defl:.3%} / {worst_refit:.3%}")
            else:
                worst_after = max(e["rel_rms"] for e in b.errors.values())
                lines.append(f"  worst relative RMS error before / after deflation: "
                             f"{worst_before:.3%} / {worst_after:.3%}")
        if b.passivity is not None:
            p = b.passivity
            state = "passive" if p["passive"] else "NOT passive"
            lines.append(f"  passivity: {state}, margin {p['margin']:.3e} (min eig of "
                         "(K-K^H)/2i over the local max|K(i Omega)|, worst at "
                         f"{p['worst_omega']:.4g} rad/s), grid "
                         f"{p['grid_rad_s'][0]:.3g}..{p['grid_rad_s'][1]:.3g} rad/s")
            if not p["passive"]:
                bands = ", ".join(f"{a:.4g}-{c:.4g}" for a, c in p["violations_rad_s"][:5])
                lines.append(f"    violated at {bands} rad/s")
        for n in b.notes:
            lines.append(f"  note: {n}")
    return "\n".join(lines)


def plot_fit(result: FitResult, path, title: str | None = None) -> None:
    """One panel per entry: data as lines, model as dots (real blue, imaginary red)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = []
    for b in result.blocks:
        # both coupling terms where the data or the model are not symmetric (the paper's
        # Fig. 6: symmetric data, generally unsymmetric Q^-1 P)
        D = b.model.frequency_response(b.omega[-1:])[0]
        symmetric = (result.options.symmetrize and np.allclose(D, D.T, rtol=1e-9,
                                                                atol=1e-9 * np.abs(D).max()))
        for i, a in enumerate(b.dofs):
            for j, c in enumerate(b.dofs):
                if symmetric and j < i:
                    continue
                panels.append((b, i, j, ENTRY_NAMES[(a, c)]))
    ncol = min(3, len(panels))
    nrow = int(np.ceil(len(panels) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(5 * ncol, 3.6 * nrow), squeeze=False)
    unit_val, unit_name = result.error_unit
    conv, L = result.conversion, result.options.scaling_length
    paper_names = {("w", "w"): "zz", ("u", "u"): "hh", ("u", "phiL"): "rh",
                   ("phiL", "u"): "hr", ("phiL", "phiL"): "rr"}
    for ax, (b, i, j, name) in zip(axes.ravel(), panels):
        om = b.omega
        Kd = b.K_data[:, i, j]
        Km = b.model.frequency_response(om)[:, i, j]
        if conv:  # the paper's axes: a0 = Omega d / cs and K / (Es d^n), unscaled entries
            k = (b.dofs[i] == "phiL") + (b.dofs[j] == "phiL")
            scale = L ** k / (conv["es"] * conv["diameter"] ** (1 + k))
            x, xlabel = om * conv["diameter"] / conv["cs"], "a0 = Omega d / cs"
            ylabel = f"K / (Es d^{1 + k})"
            name = paper_names.get((b.dofs[i], b.dofs[j]), name)
        else:
            scale = 1.0 / unit_val
            x, xlabel = om, "Omega [rad/s]"
            ylabel = f"K / ({unit_name})" if unit_name != "N/m" else "K [N/m]"
        Kd, Km = Kd * scale, Km * scale
        ax.plot(x, Kd.real, "b-", lw=1.5, label="Re data")
        ax.plot(x, Kd.imag, "r-", lw=1.5, label="Im data")
        ax.plot(x, Km.real, "bo", ms=3.5, label=f"Re {b.method} M={b.order}")
        ax.plot(x, Km.imag, "ro", ms=3.5, label=f"Im {b.method} M={b.order}")
        ax.set_title(f"K_{name}")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes.ravel()[0].legend(fontsize=7)
    for ax in axes.ravel()[len(panels):]:
        ax.axis("off")
    fig.suptitle(title or f"{result.table.source}: data (lines) and fit (dots)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
