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
  - ``coupling = 1`` (energy-conserving projection, see :mod:`.soil_stepper`): the
    soil force is the quadratic ``e0 + e1 tau + e2 tau^2 / 2`` with ``e = e_free + SJ d``,
    where ``e_free`` are the inputs ``pf0, pf1, pf2``, ``SJ`` the soil's interface matrix,
    and ``d`` the Taylor coefficients of the L2 projection of the platform's own velocity
    onto quadratics over the step.  ``d`` depends on ``e``; the linear equation is solved
    inside the step (implicit coupling without rollback) and ``d`` is output
    (``pv0, pv1, pv2``) for the soil, whose input motion is then
    ``q_n + d0 tau + d1 tau^2 / 2 + d2 tau^3 / 6``.

The velocity moments ``int_0^h (h - tau)^k / k! v d tau`` come from repeated integrators
appended to the platform's state, so everything is one exact linear map per step size.

A spinning rotor (six DOFs, ``J_p > 0``) adds its gyroscopic matrix ``G(omega) = omega G1``
to the damping: exactly at a constant speed; while the speed changes, ``G`` is held over
each step at the step's mid speed rounded to a multiple of
:data:`~ssi_kernel.constants.GYRO_DOMEGA` (:meth:`PlatformStepper.gyro_speed`; the maps are
reused while the speed stays in one bin), as the native platform FMU does.
"""

from __future__ import annotations

import math

import numpy as np

from .constants import DOF_ORDER, GYRO_DOMEGA, MAP_CACHE_SIZE, MAX_SUBSTEP, PROJECTION_DEGREE
from .lti import hermite_weights, moment_matrix, polynomial_input_maps
from .platform import unbalance_forces


class PlatformStepper:
    """Exact stepper of the rigid platform (see module docstring).

    Parameters
    ----------
    platform : ssi_kernel.platform.Platform or ssi_kernel.rigid_platform.ScaledPlatform
        Inertia and unbalance data, planar or six DOFs (a spinning rotor's gyroscopic
        matrix joins the damping, module docstring).
    profile : ssi_kernel.speed.SpeedProfile
        Rotor speed over time.
    dofs : sequence of str
        The platform's DOFs (a subset of ``w, u, phiL`` or of ``ux .. rzL``, in that
        order), n of them.
    K_if, C_if : ndarray, shape (n, n), optional
        Interface stiffness [N/m] and damping [N s/m] carried by the platform.
    SJ : ndarray, shape (3n, 3n), optional
        The soil's interface matrix for ``coupling = 1``.
    max_substep : float
        Largest substep [s] of the rotor-force representation.

    Attributes
    ----------
    q, v : ndarray, shape (n,)
        Displacements [m] and velocities [m/s] at time ``t`` [s].
    d : ndarray, shape (3n,)
        Taylor coefficients (value, rate, 2nd rate) at the step's start of the L2
        projection of the velocity of the last step onto quadratics [m/s, m/s^2, m/s^3];
        the work of any force that is a quadratic over the step is exact with it.
    end_force : tuple
        ``(t, F, dF)``: rotor force [N] and rate [N/s] at the end of the last step (left
        limit at a breakpoint of the speed profile).
    """

    def __init__(self, platform, profile, dofs, *, K_if=None, C_if=None, SJ=None,
                 max_substep: float = MAX_SUBSTEP):
        self.platform = platform
        self.profile = profile
        self.dofs = list(dofs)
        self._planar = all(d in DOF_ORDER for d in self.dofs)
        if not self._planar:
            self._index6 = platform._index(self.dofs)
        if self._planar:
            self._codes = [DOF_ORDER.index(d) for d in self.dofs]
            self._me, self._r = platform.m_r * platform.e_r, platform.h_r / platform.L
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
        # a spinning rotor's J^-1 G1 (G(omega) = omega G1, six DOFs), else None
        self._JG1 = (Jinv @ platform.gyroscopic(1.0, self.dofs)
                     if getattr(platform, "gyroscopic_inertia", 0.0) > 0 else None)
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
        self.end_force = (None, None, None)  # (time, force, rate) at the last end node
        self._start = (None, None, None)  # (time, force, rate) right limit there
        self._cache = {}

    # ------------------------------------------------------------------ discretization
    def gyro_speed(self, t: float, h: float) -> float:
        """The speed [rad/s] at which a step of ``h`` from ``t`` holds the gyroscopic
        matrix: the mid speed, rounded to a multiple of ``GYRO_DOMEGA`` where the speed
        changes (exact on a constant-speed segment); 0 without a spinning rotor."""
        if self._JG1 is None:
            return 0.0
        w, b, _ = self.profile.scalar_state(t + 0.5 * h)
        return float(w) if b == 0 else GYRO_DOMEGA * math.floor(w / GYRO_DOMEGA + 0.5)

    def maps(self, h: float, omega: float = 0.0):
        """One-step linear maps for step size ``h`` with the gyroscopic matrix at the
        speed ``omega`` [rad/s] (:meth:`gyro_speed`; cached).

        With ``k = ceil(h / max_substep)`` substeps of ``hs = h / k``, the rotor force is
        the cubic Hermite interpolant on each substep of its values and rates at the
        substep's start (right limits, nodes 0..k-1) and end (left limits, nodes 1..k), so
        a jump of ``beta_r`` at a breakpoint on a node is represented exactly.

        Returns
        -------
        dict
            ``k``, ``hs``; ``M0`` mapping ``[q, v, Fs, dFs, Fe, dFe, f, df]`` to
            ``[q1, v1, d]`` (coupling 0) and ``M1`` mapping ``[q, v, Fs, dFs, Fe, dFe, e_free]``
            to ``[q1, v1, d]`` (coupling 1); ``Fs, dFs, Fe, dFe`` have ``k n`` entries each
            (node-major).
        """
        key = (float(h), float(omega))
        c = self._cache.get(key)
        if c is not None:
            return c
        if len(self._cache) > MAP_CACHE_SIZE:
            self._cache.clear()
        n, na = self.n, self.Aa.shape[0]
        Aa = self.Aa
        if omega != 0 and self._JG1 is not None:
            Aa = Aa.copy()
            Aa[n:2 * n, n:2 * n] -= omega * self._JG1
        k = max(1, int(math.ceil(h / self.max_substep - 1e-9)))
        hs = h / k
        Phi_s, G_s = polynomial_input_maps(Aa, self.Ba, hs, 3)
        Ws = hermite_weights(Phi_s, G_s, hs)
        # compose the substeps: substep i's data propagate through Phi_s^(k-1-i)
        W = np.zeros((4, k, na, n))  # start value, start rate, end value, end rate
        P = np.eye(na)
        for i in range(k - 1, -1, -1):
            for b in range(4):
                W[b, i] = P @ Ws[b]
            P = P @ Phi_s
        Phi = P[:, :2 * n]  # the moments start at zero
        Wf = W.transpose(2, 0, 1, 3).reshape(na, -1)
        _, G = polynomial_input_maps(Aa, self.Ba, h, 3)  # soil force, Taylor form
        base = np.hstack([Phi, Wf])  # [q; v; Fs; dFs; Fe; dFe] -> augmented state
        deg = PROJECTION_DEGREE
        Hinv = np.kron(np.linalg.inv(moment_matrix(h, deg)), np.eye(n))
        # coupling 0:  f(tau) = f + df tau; d = Hinv mu, mu = the moments of v at the end
        aug0 = np.hstack([base, -G[0], -G[1]])
        M0 = np.vstack([aug0[:2 * n], Hinv @ aug0[2 * n:]])
        # coupling 1:  soil force e = e_free + SJ d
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

    # ------------------------------------------------------------------ rotor force
    def rotor_node(self, t: float, left: bool):
        """Rotor force [N] and rate [N/s] on the DOFs at one time, as lists (fast path);
        ``left`` takes the left limit of ``beta_r`` at a breakpoint of the profile."""
        if not self._planar:
            return self.platform.node(t, self.profile, self._index6, left)
        w, b, psi = self.profile.scalar_state(t, left)
        f = unbalance_forces(self._me, self._r, w, b, psi)
        return [f[c] for c in self._codes], [f[3 + c] for c in self._codes]

    def rotor_nodes(self, t0: float, hs: float, k: int):
        """``(Fs, dFs, Fe, dFe)``: the rotor force and rate at the substep starts
        ``t0 + i hs`` (i = 0..k-1, right limits) and ends (i = 1..k, left limits), each
        flattened node-major to ``k n`` values."""
        nodes = t0 + np.arange(k + 1) * hs
        Fs, dFs = self.platform.forces_and_rates(nodes[:-1], self.profile, self.dofs)
        Fe, dFe = self.platform.forces_and_rates(nodes[1:], self.profile, self.dofs, left=True)
        return Fs.reshape(-1), dFs.reshape(-1), Fe.reshape(-1), dFe.reshape(-1)

    # ------------------------------------------------------------------ stepping
    def step(self, h: float, f, df=None, coupling: int = 0, e_free=None) -> None:
        """Advance by ``h`` [s].

        Parameters
        ----------
        h : float
            Communication step [s].
        f, df : ndarray, shape (n,)
            Coupling 0: soil force ``f + df tau`` over the step [N, N/s].
        coupling : int
            0 or 1 (module docstring).
        e_free : ndarray, shape (3n,)
            Coupling 1: the soil's projected force for the motion held [N, N/s, N/s^2].
        """
        c = self.maps(h, self.gyro_speed(self.t, h))
        n, k = self.n, c["k"]
        t1 = self.t + h
        if k == 1:
            t_s, Fs, dFs = self._start
            if t_s != self.t:
                Fs, dFs = self.rotor_node(self.t, False)
            Fe, dFe = self.rotor_node(t1, True)
            # the next step starts at t1 with the right limit (differs at a breakpoint)
            self._start = (t1, *(self.rotor_node(t1, False)
                                 if self.profile.is_breakpoint(t1) else (Fe, dFe)))
        else:
            Fs, dFs, Fe, dFe = self.rotor_nodes(self.t, c["hs"], k)
        X = [self.q, self.v, Fs, dFs, Fe, dFe]
        self.end_force = (t1, list(Fe[-n:]), list(dFe[-n:]))
        if coupling == 0:
            y = c["M0"] @ np.concatenate(X + [f, df])
        else:
            y = c["M1"] @ np.concatenate(X + [e_free])
        z, self.d = y[:2 * n], y[2 * n:]
        self.q, self.v = z[:n], z[n:]
        self.t = t1

    # ------------------------------------------------------------------ state
    def save(self):
        """The stepper's state, for :meth:`restore` (copies; the maps are not part of it)."""
        return (self.q.copy(), self.v.copy(), self.d.copy(), self.t, self.end_force,
                self._start)

    def restore(self, state) -> None:
        """Set the state saved by :meth:`save` (a refused step changes nothing)."""
        q, v, d, self.t, self.end_force, self._start = state
        self.q, self.v, self.d = q.copy(), v.copy(), d.copy()

    def rotor_force(self, t):
        """Rotor force [N] on the DOFs at time ``t`` [s] (right limit), shape (n,)."""
        return self.platform.forces(np.atleast_1d(t), self.profile, self.dofs)[0]
