"""Design charts of a parameter study (``DIR/sweep.png``).

One varied parameter: each peak against it.  Two: a heat map of each peak over both,
and each peak against the first with one line per value of the second.  More: each peak
against each varied parameter (all cases as points).  On each peak's chart the cases whose
*that* peak is above its limit (displacement: w, u, six DOFs ux, uy, uz; velocity: theirs)
are marked with red crosses; failed cases are left out; the heat map's axes end at the
computed values.  Translations in mm, rotations (six DOFs) in mrad.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ssi_kernel.rigid_platform import PLATFORM_FILE_KEYS

from .sweep import LIMITED

#: the peaks charted: (column, label, unit of the chart; the values times 1e3)
PEAKS = (("peak_w", "w", "mm"), ("peak_u", "u", "mm"), ("peak_phiL", "phi L", "mm"),
         *((f"peak_{d}", d, "mm") for d in ("ux", "uy", "uz")),
         *((f"peak_{d}", d, "mrad") for d in ("rx", "ry", "rz")))
LABELS = {"soil_stiffness": "soil stiffness factor alpha (G / G_0)", "e_r": "e_r [m]",
          "m_r": "m_r [kg]", "J_r": "J_r [kg m^2]", "h_r": "h_r [m]", "m_f": "m_f [kg]",
          "J_f": "J_f [kg m^2]", "h_f": "h_f [m]", "beta0": "beta0 [rad/s^2]",
          "t_e": "t_E [s]", "t_end": "t_end [s]", "omega0": "omega0 [rad/s]",
          "t_hold": "t_hold [s]"}


def _label(name: str) -> str:
    """An axis label: the parameter and its unit."""
    if name in PLATFORM_FILE_KEYS:
        return f"{name} [{PLATFORM_FILE_KEYS[name]}]"
    return LABELS.get(name, name)


def _num(row, key):
    try:
        return float(row[key])
    except (TypeError, ValueError, KeyError):
        return math.nan


def _over(rows, column: str, limits: dict) -> np.ndarray:
    """Per row: whether its peak ``column`` (peak_w, peak_u, peak_phiL, six DOFs peak_ux
    ...) or its velocity is above the limit that applies to it."""
    dof = column.removeprefix("peak_")
    out = np.zeros(len(rows), bool)
    if dof not in LIMITED:
        return out
    for kind, key in (("displacement", column), ("velocity", f"peak_v_{dof}")):
        lim = limits.get(kind)
        if lim is not None:
            out |= np.array([_num(r, key) > lim for r in rows], bool)
    return out


def plot_sweep(rows: list[dict], names: list[str], path, limits: dict | None = None,
               title: str | None = None) -> Path:
    """Write the design charts of ``rows`` (sweep.csv rows) over ``names`` to ``path``;
    ``title`` names the study (soil, mode, base case)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("status") == "ok"]
    peaks = [(c, lab, u) for c, lab, u in PEAKS
             if ok and c in ok[0] and not all(math.isnan(_num(r, c)) for r in ok)]
    x = {n: np.array([_num(r, n) for r in ok]) for n in names}
    y = {c: np.array([_num(r, c) for r in ok]) * 1e3 for c, *_ in peaks}  # mm, mrad
    limits = limits or {}
    overs = {c: _over(ok, c, limits) for c, *_ in peaks}
    over = np.array([str(r.get("over_limit", "0")) == "1" for r in ok], bool)
    limit_mm = None if not limits or limits.get("displacement") is None else \
        1e3 * limits["displacement"]
    if len(names) == 2:
        fig, axes = plt.subplots(2, len(peaks), figsize=(4.6 * len(peaks), 7.6),
                                 squeeze=False)
        a, b = names
        xa, xb = np.unique(x[a]), np.unique(x[b])
        for j, (c, lab, unit) in enumerate(peaks):
            grid = np.full((len(xb), len(xa)), np.nan)
            for xi, yi, v in zip(x[a], x[b], y[c]):
                grid[np.searchsorted(xb, yi), np.searchsorted(xa, xi)] = v
            ax = axes[0, j]
            m = ax.pcolormesh(xa, xb, grid, shading="nearest", cmap="viridis")
            fig.colorbar(m, ax=ax, label=f"peak {lab} [{unit}]")
            if len(xa) > 1:  # no cell area beyond the computed values
                ax.set_xlim(xa.min(), xa.max())
            if len(xb) > 1:
                ax.set_ylim(xb.min(), xb.max())
            if overs[c].any():
                ax.plot(x[a][overs[c]], x[b][overs[c]], "rx", ms=8, clip_on=False,
                        label=f"{lab} over the limit")
                ax.legend(fontsize=7, loc="upper left")
            ax.set(xlabel=_label(a), ylabel=_label(b), title=f"peak {lab}")
            ax = axes[1, j]
            for vb in xb:
                sel = x[b] == vb
                order = np.argsort(x[a][sel])
                ax.plot(x[a][sel][order], y[c][sel][order], "o-", ms=3, label=f"{b} = {vb:g}")
            if limit_mm is not None and c.removeprefix("peak_") in LIMITED:
                ax.axhline(limit_mm, color="r", lw=0.8, ls="--", label="limit")
            ax.set(xlabel=_label(a), ylabel=f"peak {lab} [{unit}]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    else:
        fig, axes = plt.subplots(len(peaks), len(names),
                                 figsize=(4.4 * len(names), 2.9 * len(peaks)), squeeze=False)
        for i, (c, lab, unit) in enumerate(peaks):
            for j, n in enumerate(names):
                ax = axes[i, j]
                if len(names) == 1:
                    order = np.argsort(x[n])
                    ax.plot(x[n][order], y[c][order], "o-", ms=3)
                else:
                    ax.plot(x[n], y[c], "o", ms=3, alpha=0.6)
                if overs[c].any():
                    ax.plot(x[n][overs[c]], y[c][overs[c]], "rx", ms=7,
                            label=f"{lab} over the limit")
                    ax.legend(fontsize=7)
                if limit_mm is not None and c.removeprefix("peak_") in LIMITED:
                    ax.axhline(limit_mm, color="r", lw=0.8, ls="--")
                ax.set(xlabel=_label(n), ylabel=f"peak {lab} [{unit}]")
                ax.grid(alpha=0.3)
    fig.suptitle(f"parameter study{': ' + title if title else ''}; {len(ok)} cases" + (
        f", {int(over.sum())} over a limit" if over.any() else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)
