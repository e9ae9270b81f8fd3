"""The platform's steady-state unbalance response from an impedance, for fit checks.

At constant rotor speed ``Omega`` the harmonic response of the rigid platform on the
soil's dynamic stiffness ``K(Omega)`` (selectively scaled DOFs) is

    q^ = (K(Omega) - Omega^2 J)^-1 F^(Omega),

``J`` the platform's mass matrix on those DOFs, ``F^`` the unbalance force
(``ssi_kernel.platform.Platform.harmonic_force``).  Between a table's frequencies ``K``
is a cubic spline of its real and imaginary parts.  :func:`peak_deviations` compares the
peaks of ``|q^|`` per DOF from a model with those straight from the table: the check of
every fit report and the criterion of order "auto".
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline


def steady_amplitudes(Kfun, platform, omega, dofs) -> np.ndarray:
    """Amplitudes ``|q^|`` [m], shape (len(omega), n), of the unbalance response.

    Parameters
    ----------
    Kfun : callable
        ``Kfun(omega)`` -> (m, n, n) dynamic stiffness [N/m] on ``dofs``.
    platform : ssi_kernel.platform.Platform
    omega : ndarray, shape (m,)
        Rotor speeds [rad/s].
    dofs : list of str
    """
    omega = np.asarray(omega, float)
    J = platform.mass_matrix(dofs)
    F = platform.harmonic_force(omega, dofs)
    Z = Kfun(omega) - (omega ** 2)[:, None, None] * J[None]
    return np.abs(np.linalg.solve(Z, F[:, :, None])[:, :, 0])


def table_interpolant(omega, K):
    """``K`` between the table's frequencies: cubic splines of the real and imaginary
    parts, ``omega`` [rad/s] (nf,), ``K`` (nf, n, n) -> a function of rad/s."""
    re = CubicSpline(omega, K.real, axis=0)
    im = CubicSpline(omega, K.imag, axis=0)
    return lambda w: re(w) + 1j * im(w)


def peak_deviations(omega, K, model_response, dofs, platform, points: int = 2000) -> dict:
    """Per DOF: the peak of ``|q^|`` from the model over the one from the table, minus 1.

    Parameters
    ----------
    omega : ndarray, shape (nf,)
        The table's frequencies [rad/s].
    K : ndarray, shape (nf, n, n)
        The table on ``dofs`` [N/m] (scaled, symmetrized as fitted).
    model_response : callable
        The model's ``K(i Omega)``, a function of rad/s -> (m, n, n).
    dofs : list of str
    platform : ssi_kernel.platform.Platform
    points : int
        Rotor speeds over the table's band.

    Returns
    -------
    dict
        DOF -> relative deviation of the peak (model / table - 1); DOFs the rotor does not
        load are left out.
    """
    w = np.linspace(max(float(np.min(omega)), 1e-6), float(np.max(omega)), points)
    a_t = steady_amplitudes(table_interpolant(omega, K), platform, w, dofs)
    a_m = steady_amplitudes(model_response, platform, w, dofs)
    out = {}
    for i, d in enumerate(dofs):
        if a_t[:, i].max() > 0:
            out[d] = float(a_m[:, i].max() / a_t[:, i].max() - 1.0)
    return out
