"""The loss factor ``eta = Im K / Re K`` of a model against its table, per diagonal entry.

A table computed with frequency-independent (hysteretic) material damping keeps
``eta`` near constant down to its lowest row; a causal model's ``Im K`` vanishes as
``Omega -> 0``, so a model fitted to keep ``K(0)`` gives that damping up somewhere below
the table's band.  Where is a property of each fit, not of the table's spacing:
:func:`loss_factors` measures it from the data and the model, at the lowest rows and at
0.1 and 1 Hz (the quasi-static range of wind and wave loads), and :func:`kept_from` gives
the lowest frequency from which the model holds the table's loss factor within
:data:`KEEP_TOLERANCE` up to the top row.

Between rows the table's ``Re K`` and ``Im K`` are interpolated linearly in ``Omega`` (the
radiation's ``Im K`` grows with ``Omega``: across two rows far apart at low frequency, as
the built-in tables' 0.2 and 5 rad/s, a loss factor interpolated in ``log Omega`` would
overstate it by a third); below its lowest row the table's ``Im K`` is split into a
hysteretic and a viscous part from its two lowest rows, ``Im K ~ H0 + Omega C``
(:func:`hysteretic_part`: the material damping and the radiation's low-frequency slope),
and ``Re K`` held at the lowest row's.
Frequencies in rad/s; ``K`` (nf, n, n) [N/m] scaled as the model.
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


def hysteretic_part(omega, K) -> tuple[np.ndarray, np.ndarray]:
    """``(H0, C)``, both (n, n): the table's ``Im K ~ H0 + Omega C`` through its two lowest
    rows (``H0``: the frequency-independent part, material damping; ``C``: the viscous
    part, the radiation's slope), ``H0`` clipped to ``[0, Im K(Omega_min)]`` entrywise in
    its symmetric part's eigenvalues (positive semidefinite), ``C = (Im K_1 - H0) /
    Omega_1``.  One row: ``H0 = Im K`` there, ``C = 0``."""
    omega = np.asarray(omega, float)
    K = np.asarray(K, complex)
    order = np.argsort(omega)
    j1 = order[0]
    im1 = 0.5 * (K[j1].imag + K[j1].imag.T)
    if len(order) < 2 or omega[j1] <= 0:
        H0 = im1
    else:
        j2 = order[1]
        w1, w2 = omega[j1], omega[j2]
        im2 = 0.5 * (K[j2].imag + K[j2].imag.T)
        H0 = (w2 * im1 - w1 * im2) / (w2 - w1)
    lam, V = np.linalg.eigh(H0)
    lam1 = np.linalg.eigvalsh(im1)
    H0 = (V * np.clip(lam, 0.0, max(float(lam1.max()), 0.0))) @ V.T
    C = (im1 - H0) / omega[j1] if omega[j1] > 0 else np.zeros_like(H0)
    return H0, C


def table_loss(omega, K, at) -> np.ndarray:
    """The table's loss factor of every diagonal entry at the frequencies ``at`` (module
    docstring).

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
        ``Im K_ii / Re K_ii``, both interpolated linearly in ``Omega`` between rows and
        held above the top one; below the lowest row ``(H0_ii + Omega C_ii) / Re K_ii``
        of the lowest row (:func:`hysteretic_part`); NaN where ``Re K_ii <= 0``.
    """
    omega = np.asarray(omega, float)
    order = np.argsort(omega)
    om, Ks = omega[order], np.asarray(K)[order]
    d = np.diagonal(Ks, axis1=1, axis2=2)  # (nf, n)
    at = np.atleast_1d(np.asarray(at, float))
    re = np.stack([np.interp(at, om, d[:, i].real) for i in range(d.shape[1])], axis=1)
    im = np.stack([np.interp(at, om, d[:, i].imag) for i in range(d.shape[1])], axis=1)
    below = at < om[0]
    if np.any(below):
        H0, C = hysteretic_part(om, Ks)
        im[below] = np.diag(H0)[None] + at[below, None] * np.diag(C)[None]
    with np.errstate(all="ignore"):
        return np.where(re > 0, im / np.where(re > 0, re, 1.0), np.nan)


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
        points.append({"omega": w, "label": f"{f:g} Hz" + (" (below the lowest row)"
                                                           if below else "")})
    at = np.array([p["omega"] for p in points])
    et, em = table_loss(omega, K, at), model_loss(model, at)
    keep = kept_from(omega, K, model)
    entries = {d: {"table": et[:, i].tolist(), "model": em[:, i].tolist(),
                   "kept_from": float(keep[i])} for i, d in enumerate(dofs)}
    return {"points": points, "entries": entries}
