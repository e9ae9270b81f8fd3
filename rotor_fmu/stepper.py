"""Time stepping of the rigid rotor platform for the rotor-platform FMU (numpy only).

State ``q, v`` (generalized DOFs, m and m/s).  Equation of motion (eq. 23-25)::

    J v' = f_rotor(t) - K_if q - C_if v - f(t),     q' = v,

``f`` = the force the platform applies to the soil (the soil pushes back with ``-f``),
``K_if, C_if`` an optional interface spring-dashpot carried by the platform (a master may
move the soil's instantaneous part ``D0 q + D1 q'`` here; zero by default).  Over a
communication step h the state is advanced *exactly* for

* the rotor force, represented on ``k = ceil(h / max_substep)`` substeps by cubic Hermite
  interpolation of the analytic force and its rate (error ~ (omega_r h_s)^4 / 384), and
* the soil force over the step, given by the inputs according to ``coupling``:

  - ``coupling = 0`` (default): ``f(tau) = f + df tau`` (``df = 0``: zero-order hold, what
    a plain master gives);
  - ``coupling = 1`` (energy-conserving projection, see :mod:`soil_fmu.stepper`): the
    soil force is the quadratic ``e0 + e1 tau + e2 tau^2 / 2`` with ``e = e_free + SJ d``,
    where ``e_free`` are the inputs ``pf0, pf1, pf2``, ``SJ`` the soil's interface matrix,
    and ``d`` the Taylor coefficients of the L2 projection of the platform's own velocity
    onto quadratics over the step.  ``d`` depends on ``e``; the linear equation is solved
    inside the step (implicit coupling without rollback) and ``d`` is output
    (``pv0, pv1, pv2``) for the soil, whose input motion is then
    ``q_n + d0 tau + d1 tau^2 / 2 + d2 tau^3 / 6``.

The velocity moments ``int_0^h (h - tau)^k / k! v d tau`` come from repeated integrators
appended to the platform's state, so everything is one exact linear map per step size.
"""

from __future__ import annotations

import math

import numpy as np

try:  # inside an FMU bundle the modules are copied side by side
    from .lti import hermite_weights, moment_matrix, polynomial_input_maps
except ImportError:  # in the project
    from rotor_fmu.lti import hermite_weights, moment_matrix, polynomial_input_maps

PROJECTION_DEGREE = 2


class PlatformStepper:
    """Exact stepper of the rigid platform (see module docstring)."""

    def __init__(self, platform, profile, dofs, *, K_if=None, C_if=None, SJ=None,
                 max_substep: float = 1e-3):
        self.platform = platform
        self.profile = profile
        self.dofs = list(dofs)
        self._codes = [("w", "u", "phiL").index(d) for d in self.dofs]
        n = self.n = len(self.dofs)
        self.J = platform.mass_matrix(self.dofs)
        self.K_if = np.zeros((n, n)) if K_if is None else np.asarray(K_if, float)
        self.C_if = np.zeros((n, n)) if C_if is None else np.asarray(C_if, float)
        ne = (PROJECTION_DEGREE + 1) * n
        self.SJ = np.zeros((ne, ne)) if SJ is None else np.asarray(SJ, float)
        if not (math.isfinite(max_substep) and max_substep > 0):
            raise ValueError(f"max_substep {max_substep!r} s must be positive")
        self.max_substep = float(max_substep)
        Jinv = np.linalg.inv(self.J)
        # augmented state [q, v, s_1..s_(deg+1)], s_1' = v, s_(k+1)' = s_k: velocity moments
        na = 2 * n + ne
        Aa = np.zeros((na, na))
        Aa[:n, n:2 * n] = np.eye(n)
        Aa[n:2 * n, :n] = -Jinv @ self.K_if
        Aa[n:2 * n, n:2 * n] = -Jinv @ self.C_if
        Aa[2 * n:3 * n, n:2 * n] = np.eye(n)
        for k in range(1, PROJECTION_DEGREE + 1):
            Aa[2 * n + k * n:2 * n + (k + 1) * n, 2 * n + (k - 1) * n:2 * n + k * n] = np.eye(n)
        Ba = np.zeros((na, n))
        Ba[n:2 * n] = Jinv
        self.Aa, self.Ba = Aa, Ba
        self.q = np.zeros(n)
        self.v = np.zeros(n)
        self.d = np.zeros(ne)  # projected velocity of the last step (coupling 1)
        self.t = 0.0
        self.end_force = (None, None, None)  # (time, force, rate) of the last end node
        self._cache = {}

    # ------------------------------------------------------------------ discretization
    def maps(self, h: float):
        """One-step linear maps for step size ``h`` (cached)."""
        key = float(h)
        c = self._cache.get(key)
        if c is not None:
            return c
        if len(self._cache) > 64:
            self._cache.clear()
        n, na = self.n, self.Aa.shape[0]
        k = max(1, int(math.ceil(h / self.max_substep - 1e-9)))
        hs = h / k
        Phi_s, G_s = polynomial_input_maps(self.Aa, self.Ba, hs, 3)
        Ws = hermite_weights(Phi_s, G_s, hs)
        # compose the substeps; node i carries the value and rate of the rotor force
        Wval = np.zeros((k + 1, na, n))
        Wrate = np.zeros((k + 1, na, n))
        P = np.eye(na)  # Phi_s^(k-1-i), built from the last substep backwards
        for i in range(k - 1, -1, -1):
            Wval[i] += P @ Ws[0]
            Wrate[i] += P @ Ws[1]
            Wval[i + 1] += P @ Ws[2]
            Wrate[i + 1] += P @ Ws[3]
            P = P @ Phi_s
        Phi = P[:, :2 * n]  # the moments start at zero
        Wval = Wval.transpose(1, 0, 2).reshape(na, -1)
        Wrate = Wrate.transpose(1, 0, 2).reshape(na, -1)
        _, G = polynomial_input_maps(self.Aa, self.Ba, h, 3)  # soil force, Taylor form
        base = np.hstack([Phi, Wval, Wrate])  # [q; v; F(nodes); dF(nodes)] -> augmented
        # coupling 0:  f(tau) = f + df tau
        M0 = np.hstack([base, -G[0], -G[1]])[:2 * n]
        # coupling 1:  soil force e = e_free + SJ d, d = Hinv mu, mu = moments of v
        deg = PROJECTION_DEGREE
        Hinv = np.kron(np.linalg.inv(moment_matrix(h, deg)), np.eye(n))
        Ge = np.hstack(G[:deg + 1])  # Taylor coefficients of the soil force -> augmented
        # aug = base @ X - Ge (e_free + SJ Hinv mu),  mu = aug[2n:]
        Gmu = Ge[2 * n:]
        Minv = np.linalg.inv(np.eye(na - 2 * n) + Gmu @ self.SJ @ Hinv)
        mu_map = Minv @ np.hstack([base[2 * n:], -Gmu])  # [X; e_free] -> mu
        # end state and projected velocity from [X; e_free]
        X_e = np.hstack([np.eye(base.shape[1]), np.zeros((base.shape[1], Ge.shape[1]))])
        e_map = np.hstack([np.zeros((Ge.shape[1], base.shape[1])), np.eye(Ge.shape[1])]) \
            + self.SJ @ Hinv @ mu_map
        z_map = base[:2 * n] @ X_e - Ge[:2 * n] @ e_map
        M1 = np.vstack([z_map, Hinv @ mu_map])  # -> [q1; v1; d]
        c = {"k": k, "hs": hs, "M0": np.ascontiguousarray(M0), "M1": np.ascontiguousarray(M1)}
        self._cache[key] = c
        return c

    # ------------------------------------------------------------------ stepping
    def rotor_nodes(self, t0: float, hs: float, k: int):
        """Unbalance force values and rates at ``t0 + i hs``, i = 0..k, flattened."""
        if k > 3:
            nodes = t0 + np.arange(k + 1) * hs
            F, dF = self.platform.forces_and_rates(nodes, self.profile, self.dofs)
            return F.reshape(-1).tolist(), dF.reshape(-1).tolist()
        pl = self.platform
        me = pl.m_r * pl.e_r
        r = pl.h_r / pl.L
        F, dF = [], []
        for i in range(k + 1):
            w, b, psi = self.profile.scalar_state(t0 + i * hs)
            s, c = math.sin(psi), math.cos(psi)
            w2 = w * w
            fu, dfu = me * (b * s + w2 * c), me * (3 * b * w * c - w2 * w * s)
            fw, dfw = me * (b * c - w2 * s), me * (-3 * b * w * s - w2 * w * c)
            for code in self._codes:  # 0: w, 1: u, 2: phiL
                if code == 0:
                    F.append(fw)
                    dF.append(dfw)
                elif code == 1:
                    F.append(fu)
                    dF.append(dfu)
                else:
                    F.append(fu * r)
                    dF.append(dfu * r)
        return F, dF

    def step(self, h: float, f, df=None, coupling: int = 0, e_free=None) -> None:
        """Advance by ``h``: ``coupling = 0`` uses ``f + df tau``, ``coupling = 1`` the
        projected soil force ``e_free + SJ d`` (module docstring)."""
        c = self.maps(h)
        n, k = self.n, c["k"]
        t_end, F_end, dF_end = self.end_force
        if k == 1 and t_end == self.t:  # the start node is the last step's end node
            F1, dF1 = self.rotor_nodes(self.t + h, 0.0, 0)
            F, dF = F_end + F1, dF_end + dF1
        else:
            F, dF = self.rotor_nodes(self.t, c["hs"], k)
        self.end_force = (self.t + h, F[-n:], dF[-n:])
        if coupling == 0:
            z = c["M0"] @ np.concatenate([self.q, self.v, F, dF, f, df])
        else:
            y = c["M1"] @ np.concatenate([self.q, self.v, F, dF, e_free])
            z, self.d = y[:2 * n], y[2 * n:]
        self.q, self.v = z[:n], z[n:]
        self.t += h

    def rotor_force(self, t):
        return self.platform.forces(np.atleast_1d(t), self.profile, self.dofs)[0]
