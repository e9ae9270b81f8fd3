"""The static and high-frequency limits of an impedance table, which a fit must honour.

A soil model dropped into another simulator is used where the table's study did not look:
a static load case needs ``K(0)``, a wind turbine at 0.3 Hz the quasi-static range, an
impact the high-frequency end.  Two limits of the table fix those ends:

* **static stiffness** ``K(0)``, kept by a fit within ``STATIC_TOLERANCE`` of each
  entry (:func:`bounds`): the real part of a row at ``Omega = 0`` if the table has
  one; else of the lowest row if it is *near static* (``Omega_min <= NEAR_STATIC *
  Omega_max``; its imaginary part, hysteretic damping, is not part of ``K(0)``: a causal
  model has ``Im K(0) = 0``); else extrapolated to 0 from the two lowest rows with
  ``Re K = K0 + c Omega^2`` (``Re K`` of a real system is even in ``Omega``).
* **high-frequency damping** ``D1``: ``Im K / Omega`` at the table's highest frequency,
  its symmetric part made positive semidefinite (a negative eigenvalue, noise of a
  coupling term, clipped to zero), as passivity requires.  ``Im K / Omega -> D1`` as
  ``Omega -> infinity``, but a table that stops before that asymptote only brackets it:
  a rigid disc's rocking cone, exactly rational, has ``D1`` = 1.19 / 1.76 / 4.0 times
  ``Im K / Omega`` at ``a0 = 2 / 1 / 0.5``.  A fit keeps each diagonal entry of ``D1``
  within a factor ``DASHPOT_FACTOR`` of the table's (a free fit puts it 2-14 times higher
  on the built-in BEM tables, 2026-12-17: the model then damps every frequency above the
  table several times more than the soil does).

Shapes: ``omega`` (nf,) [rad/s], ``K`` (nf, n, n) [N/m] (selectively scaled).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the lowest frequency counts as static if it is at most this fraction of the highest
NEAR_STATIC = 0.02
#: a fit keeps each entry of K(0) within this fraction of the table's (:func:`bounds`)
STATIC_TOLERANCE = 0.005
#: a fit keeps each diagonal entry of D1 within this factor of the table's
DASHPOT_FACTOR = 2.0
#: the bounds sit this fraction inside the stated tolerances (:func:`bounds`)
INSIDE = 1e-6
#: the narrowest static bound, relative to the entry: the fit's round-off
ROUNDOFF = 1e-12


@dataclass
class Limit:
    """A limit of the table: ``value`` (n, n), how it was obtained (``how``, a phrase for
    the report) and, for the static stiffness, the half-width of its uncertainty
    (``tolerance``, (n, n) [N/m], or None: :data:`STATIC_TOLERANCE` of the value)."""

    value: np.ndarray
    how: str
    tolerance: np.ndarray | None = None


def static_limit(omega, K) -> Limit:
    """``K(0)`` [N/m] of the table and its uncertainty (module docstring).

    A row at ``Omega = 0`` gives it exactly.  Otherwise the two lowest rows are
    extrapolated to 0 with ``Re K = K0 + c Omega^2`` (``Re K`` of a real system is even in
    ``Omega``), and the uncertainty is the distance of that value from the lowest row's
    ``Re K`` (the whole change the rule puts below the lowest row): a near-static lowest
    row (at most ``NEAR_STATIC`` of the highest frequency) makes it an equality to a few
    parts in 1e5, a table that stops short of the static range leaves ``K(0)`` as free
    as its data.  One row: its ``Re K`` within :data:`STATIC_TOLERANCE`.

    Parameters
    ----------
    omega : ndarray, shape (nf,)
        Frequencies [rad/s], ascending or not.
    K : ndarray, shape (nf, n, n)

    Returns
    -------
    Limit
    """
    omega = np.asarray(omega, float)
    K = np.asarray(K, complex)
    order = np.argsort(omega)
    j0 = order[0]
    if omega[j0] == 0.0:
        return Limit(K[j0].real.copy(), "the table's row at Omega = 0",
                     np.zeros(K.shape[1:]))
    if len(omega) < 2:
        return Limit(K[j0].real.copy(), f"the table's only row, Omega = {omega[j0]:.4g} "
                     f"rad/s, within {STATIC_TOLERANCE:.1%}")
    j1 = order[1]
    w0, w1 = omega[j0] ** 2, omega[j1] ** 2
    value = (w1 * K[j0].real - w0 * K[j1].real) / (w1 - w0)
    near = omega[j0] <= NEAR_STATIC * omega.max()
    return Limit(value, f"the two lowest rows ({omega[j0]:.4g} and {omega[j1]:.4g} rad/s) "
                 f"extrapolated to Omega = 0 with Re K = K0 + c Omega^2, within the distance "
                 f"to the lowest row's Re K (the lowest row is {omega[j0] / omega.max():.2%} "
                 "of the highest frequency" + (", near static" if near else
                                               ", not near static") + ")",
                 np.abs(value - K[j0].real))


def dashpot_limit(omega, K) -> Limit:
    """``D1`` [N s/m] of the table: ``Im K / Omega`` at its highest frequency, the
    symmetric part with a negative eigenvalue clipped to zero (module docstring).

    Parameters
    ----------
    omega : ndarray, shape (nf,)
    K : ndarray, shape (nf, n, n)

    Returns
    -------
    Limit
    """
    omega = np.asarray(omega, float)
    K = np.asarray(K, complex)
    j = int(np.argmax(omega))
    c = K[j].imag / omega[j]
    sym = 0.5 * (c + c.T)
    lam, V = np.linalg.eigh(sym)
    clipped = bool(np.any(lam < 0))
    value = (V * np.maximum(lam, 0.0)) @ V.T if clipped else sym
    how = f"Im K / Omega at the table's highest frequency, {omega[j]:.4g} rad/s"
    if clipped:
        how += "; its negative part clipped to zero (passivity needs D1 >= 0)"
    return Limit(value, how)


def bounds(static: Limit, dashpot: Limit) -> dict:
    """The bounds a fit keeps ``K(0)`` and ``D1`` in (``soil_fmu.vectfit.fit_vector``'s
    ``bounds``): each entry of ``K(0)`` within ``STATIC_TOLERANCE`` of the table's (of its
    own size; for a coupling term at least 1 % of ``sqrt(K_ii K_jj)``, so that a coupling
    that vanishes has a bound too), each diagonal entry of ``D1`` within a factor
    ``DASHPOT_FACTOR`` of the table's and each coupling term within
    ``(DASHPOT_FACTOR - 1) sqrt(D_ii D_jj)`` of it; no bound on ``D1`` where the table's
    diagonal is not positive (then only ``D1 >= 0`` by passivity).

    Returns
    -------
    dict
        ``{"static": (lo, hi), "dashpot": (lo, hi)}``, (n, n) arrays.
    """
    K0 = static.value
    d = np.sqrt(np.abs(np.outer(np.diag(K0), np.diag(K0))))
    own = np.maximum(np.abs(K0), np.where(np.eye(len(K0), dtype=bool), 0.0, 0.01 * d))
    if static.tolerance is None:
        # a millionth inside, so that the realization's round-off (1e-11 of K(0)) cannot
        # put the model's K(0) outside the stated tolerance
        half = STATIC_TOLERANCE * (1 - INSIDE) * own
    else:  # the value's uncertainty, at least the least squares' round-off
        half = np.maximum(np.asarray(static.tolerance, float), ROUNDOFF * own)
    c = dashpot.value
    cd = np.diag(c)
    n = len(c)
    lo, hi = np.full((n, n), -np.inf), np.full((n, n), np.inf)
    if np.all(cd > 0):
        dd = np.sqrt(np.outer(cd, cd))
        f = 1 + (DASHPOT_FACTOR - 1) * (1 - INSIDE)
        lo, hi = c - (f - 1) * dd, c + (f - 1) * dd
        lo[np.diag_indices(n)] = cd / f
        hi[np.diag_indices(n)] = cd * f
    return {"static": (K0 - half, K0 + half), "dashpot": (lo, hi)}
