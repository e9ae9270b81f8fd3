"""Time stepping of the soil model for the soil FMU (numpy only, no scipy).

The soil model ``x' = A x + B q``, ``f = D0 q + D1 q' + C x`` is advanced *exactly* over
a communication step ``h`` for an input motion that is the cubic given by the inputs at
the start of the step::

    q(tau) = q + v tau + a tau^2 / 2 + j tau^3 / 6,     q'(tau) = v + a tau + j tau^2 / 2,

(``a = j = 0`` by default: position extrapolated with the velocity, velocity held).  After
a step the *effective* inputs are the cubic's end values, until new inputs are set.

Outputs at a communication point (N, N/s, ..., J), for the effective ``q, v``:

* ``f = D0 q + D1 v + C x``  the soil force (direct feedthrough);
* ``m = C x``  the memory force and ``dm = C (A x + B q)`` its rate: the part of ``f``
  that is not the instantaneous spring-dashpot ``D0 q + D1 v``;
* the *projected force* ``e_free = (e0, e1, e2)``: the Taylor coefficients (value, rate,
  second rate at the start) of the L2 projection onto quadratics, over the next step of
  length ``h_if``, of the soil force for the motion that stays at ``q`` (``v = a = j = 0``),
  and the constant interface matrix ``SJ`` with which the projected force for any
  velocity cubic ``d = (v, a, j)`` is ``e = e_free + SJ d`` -- exactly;
* ``work = int f . q' dt`` [J], the work done on the soil since the start, and
  ``work_memory = int (C x) . q' dt``, its memory part: exact for the cubic motion, they
  let a master check the energy exchanged by a coupling against the soil's own account.

The projection outputs serve the energy-conserving coupling of :mod:`cosim.master`: the
platform receives the projected force, the soil the projected velocity, and since the
L2 projection is self-adjoint the power exchanged over each step is the same on both
sides; with a passive soil the co-simulation is stable for any step.

The moments ``int_0^h (h - tau)^k / k! f(tau) d tau`` (k = 0, 1, 2) come from the same
matrix exponential as the state: repeated integrators of ``f`` are appended to the
system (:func:`.lti.moment_matrix` turns moments into projection coefficients).
"""

from __future__ import annotations

import math

import numpy as np

from .constants import DEFAULT_STEP, MAP_CACHE_SIZE, PROJECTION_DEGREE
from .errors import SSIError
from .lti import expm_balanced, moment_matrix


class SoilStepperError(SSIError, ValueError):
    """A bad argument of the soil stepper (a non-positive interface step)."""


def force_moment_maps(A, B, C, D0, D1, h: float, degree: int = PROJECTION_DEGREE):
    """Exact end state and force moments for the cubic input motion.

    Returns ``(S, F)`` with ``x(h) = S @ [x; q; v; a; j]`` and
    ``mu = F @ [x; q; v; a; j]``, ``mu_k = int_0^h (h - tau)^k / k! f(tau) d tau``.
    """
    n, nx = D0.shape[0], A.shape[0]
    na = (degree + 1) * n  # force integrators
    nu = 4 * n  # input chain q, v, a, j
    N = nx + na + nu
    M = np.zeros((N, N))
    ia, iu = nx, nx + na
    M[:nx, :nx] = A
    M[:nx, iu:iu + n] = B
    M[ia:ia + n, :nx] = C
    M[ia:ia + n, iu:iu + n] = D0
    M[ia:ia + n, iu + n:iu + 2 * n] = D1
    for k in range(1, degree + 1):
        M[ia + k * n:ia + (k + 1) * n, ia + (k - 1) * n:ia + k * n] = np.eye(n)
    for k in range(3):
        M[iu + k * n:iu + (k + 1) * n, iu + (k + 1) * n:iu + (k + 2) * n] = np.eye(n)
    E = expm_balanced(M * h)
    cols = np.r_[0:nx, iu:N]
    return E[:nx][:, cols], E[ia:iu][:, cols]


class SoilStepper:
    """Exact stepper of the soil model with cubic input motion (see module docstring).

    Parameters
    ----------
    A, B, C, D0, D1 : array_like
        The model of the contract, shapes (nx, nx), (nx, n), (n, nx), (n, n), (n, n).
    interface_step : float
        Length ``h_if`` [s] of the step over which the projected-force outputs and ``SJ``
        are defined; must equal the communication step of the energy-conserving coupling.

    Attributes
    ----------
    x : ndarray, shape (nx,)
        Internal states [m s].
    work, work_memory : float
        Work [J] done on the soil since the start, ``int f . q' dt``, and its part done by
        the memory force, ``int (C x) . q' dt``, both exact for the cubic input motion.
    interface_jacobian : ndarray, shape (3n, 3n)
        ``SJ``: the projected force for the velocity cubic ``d = (v, a, j)`` is
        ``e_free + SJ d``.
    """

    def __init__(self, A, B, C, D0, D1, interface_step: float = DEFAULT_STEP):
        self.A = np.asarray(A, float)
        self.B = np.asarray(B, float)
        self.C = np.asarray(C, float)
        self.D0 = np.asarray(D0, float)
        self.D1 = np.asarray(D1, float)
        self.n = self.D0.shape[0]
        self.nx = self.A.shape[0]
        self.x = np.zeros(self.nx)
        self.work = 0.0
        self.work_memory = 0.0
        self._maps = {}
        self.CA = self.C @ self.A
        self.CB = self.C @ self.B
        self.set_interface_step(interface_step)

    # ------------------------------------------------------------------ discretization
    def maps(self, h: float):
        """Step matrices for step size ``h`` (cached).

        Returns
        -------
        M : ndarray, shape (nx + 6n, nx + 4n)
            ``M @ [x; q; v; a; j]`` stacks the end state ``x(h)``, the force moments
            ``mu_k = int_0^h (h - tau)^k / k! f(tau) d tau`` and the same moments of the
            memory force ``C x`` (k = 0, 1, 2; ``n`` values each).
        E : ndarray, shape (4n, 4n)
            ``[q(h); q'(h); -q''(h); j] = E @ [q; v; a; j]`` (the end of the input motion
            and the weights of the force moments in the work, below).
        """
        key = float(h)
        m = self._maps.get(key)
        if m is None:
            if len(self._maps) > MAP_CACHE_SIZE:
                self._maps.clear()
            n = self.n
            S, F = force_moment_maps(self.A, self.B, self.C, self.D0, self.D1, h)
            Z = np.zeros((n, n))
            _, Fm = force_moment_maps(self.A, self.B, self.C, Z, Z, h)
            I = np.eye(n)
            # [q(h); q'(h)] and the weights of the work, [q'(h); -q''(h); j], from [q; v; a; j]
            E = np.block([[I, h * I, h * h / 2 * I, h ** 3 / 6 * I],
                          [Z, I, h * I, h * h / 2 * I],
                          [Z, Z, -I, -h * I],
                          [Z, Z, Z, I]])
            m = (np.ascontiguousarray(np.vstack([S, F, Fm])), np.ascontiguousarray(E))
            self._maps[key] = m
        return m

    def set_interface_step(self, h: float) -> None:
        """Projected-force outputs and interface matrix for the communication step ``h``."""
        if not (math.isfinite(h) and h > 0):
            raise SoilStepperError(f"interface step {h!r} s must be positive")
        self.h_if = float(h)
        n, nx = self.n, self.nx
        _, F = force_moment_maps(self.A, self.B, self.C, self.D0, self.D1, h)
        Hinv = np.kron(np.linalg.inv(moment_matrix(h, PROJECTION_DEGREE)), np.eye(n))
        P = Hinv @ F  # projection coefficients e = P @ [x; q; v; a; j]
        self.interface_jacobian = np.ascontiguousarray(P[:, nx + n:])  # d e / d (v, a, j)
        # all outputs in one product: [f; m; dm; e_free] = O @ [x; q; v]
        O = np.zeros((6 * n, nx + 2 * n))
        O[:n, :nx] = self.C
        O[:n, nx:nx + n] = self.D0
        O[:n, nx + n:] = self.D1
        O[n:2 * n, :nx] = self.C
        O[2 * n:3 * n, :nx] = self.CA
        O[2 * n:3 * n, nx:nx + n] = self.CB
        O[3 * n:, :nx + n] = P[:, :nx + n]
        self.output_matrix = np.ascontiguousarray(O)

    # ------------------------------------------------------------------ stepping
    def step(self, h: float, u) -> np.ndarray:
        """Advance the state by ``h`` [s] for the input motion ``u = [q, v, a, j]``.

        The work over the step follows from the force moments by parts:
        ``int_0^h f . q' d tau = q'(h) . mu_0 - q''(h) . mu_1 + j . mu_2``.

        Returns
        -------
        ndarray, shape (2n,)
            The effective ``[q, v]`` at the end of the step.
        """
        M, E = self.maps(h)
        n, nx = self.n, self.nx
        y = M @ np.concatenate([self.x, u])
        end = E @ u
        self.x = y[:nx]
        dw, dwm = (y[nx:].reshape(2, 3 * n) @ end[n:]).tolist()
        self.work += dw
        self.work_memory += dwm
        return end[:2 * n]

    def outputs(self, qv) -> np.ndarray:
        """``[f, m, dm, e0, e1, e2]`` (each n values) for the effective ``[q, v]``, then
        ``work, work_memory`` [J]."""
        return np.concatenate([self.output_matrix @ np.concatenate([self.x, qv]),
                               [self.work, self.work_memory]])
