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


def plot_matrix_table(table, path, title: str | None = None) -> None:
    """A six-DOF table: one panel per given entry (real part blue, imaginary part red)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(table.dofs)
    pairs = [(i, j) for i in range(n) for j in range(n) if table.given[i, j] and i <= j]
    ncol = min(4, len(pairs))
    nrow = -(-len(pairs) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.1 * nrow), squeeze=False)
    xlabel = "a0 = Omega d / cs" if table.dimensionless else "Omega [rad/s]"
    for ax, (i, j) in zip(axes.ravel(), pairs):
        name = f"{table.dofs[i]}_{table.dofs[j]}"
        v = table.K[:, i, j]
        ax.plot(table.frequency, v.real, "b.-", lw=1.2, ms=3, label="Re")
        ax.plot(table.frequency, v.imag, "r.-", lw=1.2, ms=3, label="Im")
        ax.set(title=name, xlabel=xlabel,
               ylabel="K / (Es d^n)" if table.dimensionless else "K (SI)")
        ax.grid(alpha=0.3)
    axes.ravel()[0].legend(fontsize=8)
    for ax in axes.ravel()[len(pairs):]:
        ax.axis("off")
    fig.suptitle(title or table.source, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
