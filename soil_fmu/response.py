"""The platform's steady-state unbalance response from an impedance, for fit checks.

At constant rotor speed ``Omega`` the harmonic response of the rigid platform on the
soil's dynamic stiffness ``K(Omega)`` (selectively scaled DOFs) is

    q^ = (K(Omega) - Omega^2 J + i Omega G(Omega))^-1 F^(Omega),

``J`` the platform's mass matrix on those DOFs, ``F^`` the unbalance force
(``ssi_kernel.platform.Platform.harmonic_force``), ``G(Omega) = Omega G1`` the gyroscopic
matrix of a six-DOF platform's spinning rotor (``J_p > 0``; zero otherwise).  Between a
table's frequencies ``K`` is a cubic spline of its real and imaginary parts (the stated
interpolation of the table).

Both curves, from the table and from a model, are evaluated on a grid over the table's
band that is **refined at every peak** of either: each local maximum of the amplitude on
a dense grid (:data:`GRID_POINTS`, plus the damped frequencies of the model's coupled
modes in the band, where a resonance narrower than the grid's spacing sits) is refined
by a bounded scalar maximization between its neighbours, so that a resonance between
table rows, or between grid points, is not missed.  :func:`response_check` reports the
peaks over the band and, apart, over the operating range (rotor speeds up to the
profile's top speed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar

#: points of the dense grid over the band, before the refinement at the peaks
GRID_POINTS = 2000


def steady_amplitudes(Kfun, platform, omega, dofs) -> np.ndarray:
    """Amplitudes ``|q^|`` [m], shape (len(omega), n), of the unbalance response
    ``(K(Omega) - Omega^2 J + i Omega^2 G1) q^ = F^`` (module docstring).

    Parameters
    ----------
    Kfun : callable
        ``Kfun(omega)`` -> (m, n, n) dynamic stiffness [N/m] on ``dofs``.
    platform : ssi_kernel.platform.Platform or ssi_kernel.rigid_platform.ScaledPlatform
        With a spinning rotor its gyroscopic matrix ``G(Omega) = Omega G1`` joins.
    omega : ndarray, shape (m,)
        Rotor speeds [rad/s].
    dofs : list of str
    """
    omega = np.atleast_1d(np.asarray(omega, float))
    J = platform.mass_matrix(dofs)
    F = platform.harmonic_force(omega, dofs)
    Z = Kfun(omega) - (omega ** 2)[:, None, None] * J[None]
    if getattr(platform, "gyroscopic_inertia", 0.0) > 0:  # i Omega G(Omega), G = Omega G1
        Z = Z + 1j * (omega ** 2)[:, None, None] * platform.gyroscopic(1.0, dofs)[None]
    return np.abs(np.linalg.solve(Z, F[:, :, None])[:, :, 0])


def table_interpolant(omega, K):
    """``K`` between the table's frequencies: cubic splines of the real and imaginary
    parts, ``omega`` [rad/s] (nf,), ``K`` (nf, n, n) -> a function of rad/s."""
    re = CubicSpline(omega, K.real, axis=0)
    im = CubicSpline(omega, K.imag, axis=0)
    return lambda w: re(w) + 1j * im(w)


def platform_on_soil(model, J):
    """The platform (mass matrix ``J``) on the soil model as ``z' = Ac z + Bc f``,
    ``z = [q, v, x]``::

        Ac = [[0, I, 0], [-J^-1 D0, -J^-1 D1, -J^-1 C], [B, 0, A]],   Bc = [0; J^-1; 0].

    Parameters
    ----------
    model : SoilModel
        n DOFs, nx states.
    J : ndarray, shape (n, n)
        The platform's mass matrix on the model's DOFs [kg].

    Returns
    -------
    Ac : ndarray, shape (2n + nx, 2n + nx) [1/s]
    Bc : ndarray, shape (2n + nx, n) [1/kg]
    """
    Jinv = np.linalg.inv(J)
    n, nx = model.n_dofs, model.n_states
    N = 2 * n + nx
    Ac = np.zeros((N, N))
    Ac[:n, n:2 * n] = np.eye(n)
    Ac[n:2 * n, :n] = -Jinv @ model.D0
    Ac[n:2 * n, n:2 * n] = -Jinv @ model.D1
    Ac[n:2 * n, 2 * n:] = -Jinv @ model.C
    Ac[2 * n:, :n] = model.B
    Ac[2 * n:, 2 * n:] = model.A
    Bc = np.zeros((N, n))
    Bc[n:2 * n] = Jinv
    return Ac, Bc


def model_resonances(model, platform) -> np.ndarray:
    """Damped frequencies ``Im lambda > 0`` [rad/s] of the platform on ``model`` (the
    coupled modes), sorted."""
    Ac, _ = platform_on_soil(model, platform.mass_matrix(model.dofs))
    lam = np.linalg.eigvals(Ac) if Ac.size else np.zeros(0)
    return np.sort(lam.imag[lam.imag > 0])


def refined_peak(amp_fun, grid, values, floor: float = 0.0):
    """The largest value of the scalar function ``amp_fun`` (of rad/s) near the samples
    ``values`` on ``grid``: every local maximum of the samples (at least ``floor`` times
    the largest sample; 0: all) refined by a bounded maximization between its neighbours.
    Returns ``(peak, omega)``."""
    best = (float(values.max()), float(grid[int(np.argmax(values))]))
    inner = np.flatnonzero((values[1:-1] >= values[:-2]) & (values[1:-1] >= values[2:])) + 1
    inner = inner[values[inner] >= floor * values.max()]
    ends = [k for k in (0, len(grid) - 1) if values[k] == values.max()]
    for k in list(inner) + ends:
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        if hi <= lo:
            continue
        res = minimize_scalar(lambda w: -float(amp_fun(w)), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-9 * hi})
        if -res.fun > best[0]:
            best = (float(-res.fun), float(res.x))
    return best


@dataclass
class CurvePeaks:
    """The peak of one DOF's amplitude curve over a range: ``peak`` [m] at ``omega``
    [rad/s]."""

    peak: float
    omega: float


def _curve_grid(lo, hi, hints, points: int = GRID_POINTS) -> np.ndarray:
    hints = np.asarray([h for h in hints if lo <= h <= hi], float)
    return np.unique(np.concatenate([np.linspace(lo, hi, points), hints]))


def curve_peaks(Kfun, platform, dofs, lo: float, hi: float, hints=()) -> list[CurvePeaks]:
    """Per DOF the refined peak of ``|q^|`` over ``[lo, hi]`` rad/s (module docstring);
    ``hints`` are frequencies added to the grid (a model's resonances)."""
    grid = _curve_grid(lo, hi, hints)
    amp = steady_amplitudes(Kfun, platform, grid, dofs)
    out = []
    for i in range(len(dofs)):
        def one(w, i=i):
            return steady_amplitudes(Kfun, platform, np.array([w]), dofs)[0, i]
        out.append(CurvePeaks(*refined_peak(one, grid, amp[:, i])))
    return out


def response_check(omega, K, model, dofs, platform, operating_speed: float | None = None,
                   points: int = GRID_POINTS) -> dict:
    """The steady-state unbalance response from the table and from the model, compared.

    Parameters
    ----------
    omega : ndarray, shape (nf,)
        The table's frequencies [rad/s].
    K : ndarray, shape (nf, n, n)
        The table on ``dofs`` [N/m] (scaled, symmetrized as fitted).
    model : SoilModel
        The model on ``dofs`` (anything with ``frequency_response`` and the state-space
        matrices).
    dofs : list of str
    platform : ssi_kernel.platform.Platform
    operating_speed : float, optional
        The rotor's top speed [rad/s]: the peaks up to it are reported apart.
    points : int
        Points of the dense grid before the refinement.

    Returns
    -------
    dict
        DOF -> ``{"peak_table", "peak_model"}`` [m], ``"omega_table", "omega_model"``
        [rad/s], ``"peak_deviation"`` (model / table - 1), ``"curve_deviation"`` (largest
        ``|model - table|`` on the refined grid / table peak), ``"band"`` [lo, hi] rad/s,
        and with ``operating_speed`` the same peaks and deviation over the operating
        range as ``"operating": {...}``; DOFs the rotor does not load are left out.
    """
    omega = np.asarray(omega, float)
    lo, hi = max(float(omega.min()), 1e-6), float(omega.max())
    Kt = table_interpolant(omega, K)
    Km = model.frequency_response
    hints = model_resonances(model, platform) if hasattr(model, "A") else np.zeros(0)
    grid = _curve_grid(lo, hi, hints, points)
    a_t = steady_amplitudes(Kt, platform, grid, dofs)
    a_m = steady_amplitudes(Km, platform, grid, dofs)
    ranges = {"band": (lo, hi)}
    if operating_speed is not None and operating_speed > lo:
        ranges["operating"] = (lo, min(hi, float(operating_speed)))
    out = {}
    for i, d in enumerate(dofs):
        if not a_t[:, i].max() > 0:
            continue
        entry = {}
        for key, (a, b) in ranges.items():
            sel = (grid >= a) & (grid <= b)
            g = grid[sel]

            def table(w, i=i):
                return steady_amplitudes(Kt, platform, np.array([w]), dofs)[0, i]

            def fitted(w, i=i):
                return steady_amplitudes(Km, platform, np.array([w]), dofs)[0, i]
            pt, wt = refined_peak(table, g, a_t[sel, i])
            pm, wm = refined_peak(fitted, g, a_m[sel, i])
            # the curves on the grid refined at both curves' peaks
            gg = np.unique(np.concatenate([g, [wt, wm]]))
            ct = steady_amplitudes(Kt, platform, gg, dofs)[:, i]
            cm = steady_amplitudes(Km, platform, gg, dofs)[:, i]
            entry[key] = {"peak_table": pt, "omega_table": wt, "peak_model": pm,
                          "omega_model": wm, "peak_deviation": pm / pt - 1.0,
                          "curve_deviation": float(np.abs(cm - ct).max()) / pt,
                          "range": [a, b]}
        top = entry.pop("band")
        out[d] = {**{k: v for k, v in top.items() if k != "range"}, "band": top["range"],
                  **({"operating": entry["operating"]} if "operating" in entry else {})}
    return out


def peak_deviations(omega, K, model, dofs, platform) -> dict:
    """Per DOF: the refined peak of ``|q^|`` from the model over the one from the table,
    minus 1, over the table's band (:func:`response_check`); DOFs the rotor does not load
    are left out."""
    return {d: c["peak_deviation"]
            for d, c in response_check(omega, K, model, dofs, platform).items()}
