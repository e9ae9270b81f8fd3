"""The loss factor ``eta = Im K / Re K`` of a model against its table, per diagonal entry.

A table computed with frequency-independent (hysteretic) material damping keeps
``eta`` near constant down to its lowest row; a causal model's ``Im K`` vanishes as
``Omega -> 0``, so a model fitted to keep ``K(0)`` gives that damping up somewhere below
the table's band.  Where is a property of each fit, not of the table's spacing:
:func:`loss_factors` measures it from the data and the model, at the lowest rows and at
0.1 and 1 Hz (the quasi-static range of wind and wave loads), and :func:`kept_from` gives
the lowest frequency from which the model holds the table's loss factor within
:data:`KEEP_TOLERANCE` up to the top row.

Between rows the table's ``eta`` is interpolated linearly in ``log Omega``; below its
lowest row it is held at the lowest row's value (what hysteretic damping means; the
report says so).  Frequencies in rad/s; ``K`` (nf, n, n) [N/m] scaled as the model.
"""

from __future__ import annotations

import math

import numpy as np

#: the frequencies [Hz] at which the report gives the loss factors beside the lowest rows
REPORT_HZ = (0.1, 1.0)
#: a loss factor is "kept" within this relative deviation from the table's
KEEP_TOLERANCE = 0.10
#: points per decade of the grid on which :func:`kept_from` looks
GRID_PER_DECADE = 40


def table_loss(omega, K, at) -> np.ndarray:
    """The table's loss factor of every diagonal entry at the frequencies ``at``.

    Parameters
    ----------
    omega : ndarray, shape (nf,)
        The table's frequencies [rad/s].
    K : ndarray, shape (nf, n, n)
    at : array_like, shape (m,)
        Frequencies [rad/s].

    Returns
    -------
    ndarray, shape (m, n)
        ``Im K_ii / Re K_ii`` interpolated linearly in ``log Omega``, held constant below
        the lowest row and above the top one; NaN where ``Re K_ii <= 0`` at a row.
    """
    omega = np.asarray(omega, float)
    order = np.argsort(omega)
    om = omega[order]
    d = np.diagonal(np.asarray(K)[order], axis1=1, axis2=2)  # (nf, n)
    with np.errstate(all="ignore"):
        eta = np.where(d.real > 0, d.imag / d.real, np.nan)
    at = np.atleast_1d(np.asarray(at, float))
    x = np.log(np.maximum(om, 1e-300))
    xa = np.log(np.maximum(at, 1e-300))
    return np.stack([np.interp(xa, x, eta[:, i]) for i in range(eta.shape[1])], axis=1)


def model_loss(model, at) -> np.ndarray:
    """The model's loss factor ``Im K_ii / Re K_ii`` at ``at`` [rad/s], shape (m, n)."""
    K = model.frequency_response(np.atleast_1d(np.asarray(at, float)))
    d = np.diagonal(K, axis1=1, axis2=2)
    with np.errstate(all="ignore"):
        return np.where(d.real > 0, d.imag / d.real, np.nan)


def kept_from(omega, K, model, tolerance: float = KEEP_TOLERANCE) -> np.ndarray:
    """Per diagonal entry, the lowest frequency [rad/s] of the table's band from which
    the model's loss factor stays within ``tolerance`` (relative) of the table's up to
    the top row, on a grid of :data:`GRID_PER_DECADE` points per decade; the top row if
    it is not kept even there.  Shape (n,)."""
    omega = np.asarray(omega, float)
    lo, hi = float(omega[omega > 0].min()), float(omega.max())
    grid = np.geomspace(lo, hi, max(2, int(GRID_PER_DECADE * math.log10(hi / lo)) + 1))
    et, em = table_loss(omega, K, grid), model_loss(model, grid)
    with np.errstate(all="ignore"):
        bad = ~(np.abs(em / et - 1) <= tolerance)
    out = np.empty(et.shape[1])
    for i in range(et.shape[1]):
        idx = np.flatnonzero(bad[:, i])
        out[i] = lo if idx.size == 0 else grid[min(idx[-1] + 1, len(grid) - 1)]
    return out


def loss_factors(omega, K, model, dofs, hz=REPORT_HZ) -> dict:
    """The loss factors of the report: per diagonal entry the table's and the model's at
    the two lowest rows and at ``hz`` [Hz], and :func:`kept_from`.

    Returns
    -------
    dict
        ``{"points": [{"omega" [rad/s], "label"}, ...], "entries": {dof: {"table": [...],
        "model": [...], "kept_from": rad/s}}}``; ``label`` names a row or a frequency
        below the lowest row (where the table's value is its lowest row's).
    """
    omega = np.asarray(omega, float)
    rows = np.sort(omega[omega > 0])[:2]
    points = [{"omega": float(w), "label": f"row {w:.4g} rad/s"} for w in rows]
    for f in hz:
        w = 2 * math.pi * f
        below = w < rows[0]
        points.append({"omega": w, "label": f"{f:g} Hz" + (" (below the lowest row: the "
                                                           "table's held)" if below else "")})
    at = np.array([p["omega"] for p in points])
    et, em = table_loss(omega, K, at), model_loss(model, at)
    keep = kept_from(omega, K, model)
    entries = {d: {"table": et[:, i].tolist(), "model": em[:, i].tolist(),
                   "kept_from": float(keep[i])} for i, d in enumerate(dofs)}
    return {"points": points, "entries": entries}
