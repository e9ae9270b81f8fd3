"""Nominal values (FMI ``nominal``) of the FMUs' states and inputs: the scale of the motion.

A host that scales its absolute tolerance by the nominal (``atol_i = rtol * nominal_i``, as
CVODE-based importers do) integrates a platform moving 1e-4 m far too loosely with the
default nominal 1.  The scale used here is the platform's response to its own unbalance at
high frequency, where inertia dominates the soil::

    J q'' = m_r e_r omega^2 g  ->  |q_i| <= q_nom_i = m_r e_r sum_j |J^-1_ij| g_j,

``g = (1, 1, h_r)`` on ``(w, u, phi)`` (the rocking force is the horizontal one times the
rotor height), ``J`` the inertia in the physical ports; velocities ``q_nom omega_top``,
forces ``m_r e_r omega_top^2 g``, with ``omega_top`` the profile's highest speed.  It does not
depend on the soil, and bounds the response away from resonance; near a resonance the
motion is larger by the dynamic amplification (``1 / (2 zeta)``), well within what a
nominal is for (a magnitude, not a bound).

The soil's internal states get the nominal of their static response to that motion,
``|x| = |A^-1 B q_nom|`` (max over ports), and the work states ``|D0| q_nom q_nom``.
"""

from __future__ import annotations

import numpy as np

#: motion [m, rad] behind the soil FMU's nominals when no platform is known
DEFAULT_MOTION = 1e-3


def platform_inertia(platform, ports) -> np.ndarray:
    """Inertia matrix of the rigid platform in the physical ports (w, u [m], phi [rad]):
    ``[[m_t, 0, 0], [0, m_t, S_t], [0, S_t, J_t]]`` restricted to ``ports``, shape (n, n)
    [kg, kg m, kg m^2]."""
    full = np.array([[platform.m_t, 0.0, 0.0], [0.0, platform.m_t, platform.S_t],
                     [0.0, platform.S_t, platform.J_t]])
    idx = [("w", "u", "phi").index(p) for p in ports]
    return full[np.ix_(idx, idx)]


def top_speed(parameters: dict) -> float:
    """The highest rotor speed [rad/s] of the platform FMU's profile parameters
    (``profile`` 0: run-up to ``beta0 t_E``; 1, 2: ``omega0``)."""
    from .platform import PLATFORM_PARAMETERS

    p = {name: default for name, default, _u, _d in PLATFORM_PARAMETERS}
    p.update(parameters)
    if int(p.get("profile", 0)) == 0:
        return float(p["beta0"]) * float(p["t_E"])
    return float(p["omega0"])


def platform_scales(platform, omega: float, ports) -> dict:
    """Motion, velocity and force scales of the platform (module docstring).

    Parameters
    ----------
    platform : ssi_kernel.platform.Platform or ssi_kernel.rigid_platform.ScaledPlatform
        Planar, or six DOFs (``g = |[F^; r_R x F^]|`` per unit ``m_r e_r omega^2`` and
        ``M`` the 6 x 6 mass matrix, in the physical ports).
    omega : float
        The highest rotor speed [rad/s] (``max(profile.omega)``, or :func:`top_speed`).
    ports : sequence of str
        Subset of ``w, u, phi`` or of ``ux .. rz``.

    Returns
    -------
    dict
        ``q`` [m, rad], ``v`` [m/s, rad/s], ``f`` [N, N m] (arrays, shape (n,)) and
        ``omega`` [rad/s].
    """
    if hasattr(platform, "platform"):  # six DOFs (ScaledPlatform): physical ports
        from .constants import DOF_OF_PORT
        from .rigid_platform import DOFS

        rotor = platform.platform.rotor
        me = rotor.body.mass * rotor.eccentricity
        idx = [DOFS.index(p) for p in ports]
        # the harmonic unbalance per unit m_r e_r omega^2, in the physical ports (L = 1)
        g = np.abs(platform.platform.scaled(1.0).harmonic_force(
            [1.0], [DOF_OF_PORT[p] for p in ports])[0]) / (me if me > 0 else 1.0)
        M = platform.platform.mass_matrix()[np.ix_(idx, idx)]
        q = me * np.abs(np.linalg.inv(M)) @ g
    else:
        me = platform.m_r * platform.e_r
        g = np.array([{"w": 1.0, "u": 1.0, "phi": platform.h_r}[p] for p in ports])
        q = me * np.abs(np.linalg.inv(platform_inertia(platform, ports))) @ g
    q = np.where(q > 0, q, DEFAULT_MOTION)  # no unbalance: a plain default
    omega = float(omega) if omega > 0 else 1.0
    return {"q": q, "v": q * omega, "f": np.maximum(me * omega ** 2 * g, 1e-300),
            "omega": omega}


def soil_state_nominals(A, B, D0, motion) -> np.ndarray:
    """Nominals of the soil FMU's states ``x`` (nx) and ``work, work_memory`` (2).

    ``x``: ``max_j |(A^-1 B)_ij| motion_j``; work: ``max_ij |D0_ij| motion_i motion_j``
    (1 where that is zero or not finite).

    Parameters
    ----------
    A : ndarray, shape (nx, nx)
    B : ndarray, shape (nx, n)
    D0 : ndarray, shape (n, n)
    motion : ndarray, shape (n,)
        Motion scale per port [m, rad].
    """
    motion = np.asarray(motion, float)
    nx = A.shape[0]
    out = np.ones(nx + 2)
    if nx:
        try:
            X = np.abs(np.linalg.solve(A, B)) * motion[None, :]
            out[:nx] = np.where((X.max(axis=1) > 0) & np.isfinite(X.max(axis=1)),
                                X.max(axis=1), 1.0)
        except np.linalg.LinAlgError:
            pass
    w = float(np.max(np.abs(D0) * np.outer(motion, motion)))
    if w > 0 and np.isfinite(w):
        out[nx:] = w
    return out
