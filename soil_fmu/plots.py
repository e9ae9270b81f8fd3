"""Figures of impedance tables (matplotlib, PNG)."""

from __future__ import annotations

from .tables import COMPONENTS, ImpedanceTable


def plot_table(table: ImpedanceTable, path, title: str | None = None) -> None:
    """One panel per component, real part blue and imaginary part red, against frequency."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    comps = [c for c in COMPONENTS if c in table.components]
    ncol = min(3, len(comps))
    nrow = -(-len(comps) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.3 * nrow), squeeze=False)
    xlabel = "a0 = Omega d / cs" if table.dimensionless else "Omega [rad/s]"
    for ax, c in zip(axes.ravel(), comps):
        v = table.components[c]
        ax.plot(table.frequency, v.real, "b.-", lw=1.2, ms=3, label="Re")
        ax.plot(table.frequency, v.imag, "r.-", lw=1.2, ms=3, label="Im")
        ylabel = f"K_{c} / (Es d^n)" if table.dimensionless else f"K_{c} (SI)"
        ax.set(title=c, xlabel=xlabel, ylabel=ylabel)
        ax.grid(alpha=0.3)
    axes.ravel()[0].legend(fontsize=8)
    for ax in axes.ravel()[len(comps):]:
        ax.axis("off")
    fig.suptitle(title or table.source, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
