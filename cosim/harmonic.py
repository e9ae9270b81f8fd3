"""Harmonic check of a soil FMU against its model: drive, closed form, amplitude and phase.

The FMU is driven by ``q(t) = Re(Q e^{i W t})`` [m, rad] with the exact cubic Hermite data
of the sinusoid on every step, starting at rest in its internal states.  Its force then is,
in closed form, ``f(t) = Re(K(iW) Q e^{iWt}) - Re(C e^{At} x_ss(0))`` [N, N m] with
``x_ss(0) = (iW - A)^-1 B Q``: the harmonic part plus the decaying transient of the states.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from ssi_kernel.lti import hermite_to_taylor


def drive_soil_fmu(slave, dofs, Q, W: float, h: float, n_steps: int):
    """Step an initialised soil ``Slave`` through ``q = Re(Q e^{iWt})``; returns ``(t, F)``
    with ``F[k]`` the force output at ``t[k] = k h`` (``n_steps + 1`` rows)."""
    n = len(dofs)
    inp = slave.port(list(dofs) + [f"{p}_{d}" for p in ("v", "a", "j") for d in dofs])
    out = slave.port([f"f_{d}" for d in dofs])
    t = np.arange(n_steps + 1) * h
    z = np.asarray(Q)[None] * np.exp(1j * W * t[:, None])
    q, v = z.real, (1j * W * z).real
    F = np.zeros((n_steps + 1, n))
    for k in range(n_steps):
        a, j = hermite_to_taylor(q[k], v[k], q[k + 1], v[k + 1], h)
        inp.set(np.concatenate([q[k], v[k], a, j]))
        F[k] = out.get()
        slave.do_step(h)
    inp.set(np.concatenate([q[n_steps], v[n_steps], np.zeros(2 * n)]))
    F[n_steps] = out.get()
    return t, F


def closed_form_force(model, Q, W: float, t):
    """``(exact, transient)`` at the times ``t``: the force of the model started at rest,
    and the transient ``Re(C e^{At} x_ss(0))`` it contains (with a minus sign)."""
    Q = np.asarray(Q, dtype=float)
    xss0 = np.linalg.solve(1j * W * np.eye(model.n_states) - model.A, model.B @ Q)
    transient = np.array([(model.C @ linalg.expm(model.A * tk) @ xss0).real for tk in t])
    K = model.frequency_response([W])[0]
    exact = ((K @ Q)[None] * np.exp(1j * W * np.asarray(t)[:, None])).real - transient
    return exact, transient


def harmonic_amplitude(t, F, transient, W: float, t_from: float):
    """Complex amplitude ``c`` of ``F + transient ~ Re(c e^{iWt})`` for ``t > t_from``, by
    least squares (to compare with ``K(iW) Q``)."""
    sel = np.asarray(t) > t_from
    E = np.exp(1j * W * np.asarray(t)[sel])
    c = np.linalg.lstsq(np.column_stack([E.real, -E.imag]), F[sel] + transient[sel],
                        rcond=None)[0]
    return c[0] + 1j * c[1]
