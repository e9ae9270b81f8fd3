"""Implicit first-order-hold coupling by iteration with rollback."""

from __future__ import annotations

import numpy as np

from ..errors import CosimError
from .base import Algorithm


class Iterative(Algorithm):
    """Implicit first-order-hold coupling by iteration with rollback, for FMUs that offer
    get/set state but no interface model.

    Over the step the platform sees the soil force linear from ``f_n`` to the unknown end
    value ``x``, ``f_n + (x - f_n) tau / h``; the soil the motion linear between the
    platform's positions, ``q_n + (q_(n+1) - q_n) tau / h``.  The soil's force at the end
    (inputs ``q_(n+1), v_(n+1)``) must equal ``x``.  The map ``x -> y(x)`` is evaluated
    by stepping both FMUs from their saved states; its Jacobian ``J`` is measured once by
    perturbation (``n`` extra evaluations, exact for linear FMUs), then every step takes
    Newton steps ``x += (I - J)^-1 (y - x)`` with Broyden updates of ``J`` until
    ``|y - x| <= tol max|y|`` (max over the run so far): two evaluations per step for
    these linear FMUs.  Second order in h; stable up to a step that depends on the soil
    (``cosim stability``), not for every step like ``ecp``.

    Parameters
    ----------
    tol : float
        Relative tolerance of the interface force.
    max_iter : int
        Newton steps per communication step before the run is stopped.
    """

    name = "iterative"
    needs_rollback = True

    def __init__(self, n, h, SJ=None, tol: float = 1e-10, max_iter: int = 10):
        super().__init__(n, h, SJ)
        self.tol, self.max_iter = tol, max_iter
        self.J = None
        self.prev_f = None
        self.f_scale = 0.0

    def _evaluate(self, soil, plat, tokens, qv, f0, x):
        L, h = self.lay, self.h
        s_tok, p_tok = tokens
        plat.restore(p_tok)
        plat.set_force(np.concatenate([f0, (x - f0) / h]))
        plat.do_step(h)
        p = plat.outputs()
        q0, q1, v1 = qv[L.q], p[L.q], p[L.v]
        soil.restore(s_tok)
        soil.set_inputs(L.motion(q0, (q1 - q0) / h))
        soil.do_step(h)
        soil.set_inputs(L.motion(q1, v1))
        return soil.outputs()[L.f], p

    def step(self, soil, plat, qv, rec):
        L, n, h = self.lay, self.n, self.h
        soil.set_inputs(L.motion(qv[L.q], qv[L.v]))
        f0 = soil.outputs()[L.f]
        tokens = (soil.save(), plat.save())
        x = f0 if self.prev_f is None else 2 * f0 - self.prev_f  # linear predictor
        y, p = self._evaluate(soil, plat, tokens, qv, f0, x)
        if self.J is None:  # the interface Jacobian, by perturbation
            delta = max(1.0, 1e-3 * float(np.abs(np.concatenate([x, y])).max()))
            self.J = np.zeros((n, n))
            for i in range(n):
                e = np.zeros(n)
                e[i] = delta
                yi, _ = self._evaluate(soil, plat, tokens, qv, f0, x + e)
                self.J[:, i] = (yi - y) / delta
        for _ in range(self.max_iter):
            r = y - x
            # relative to the largest interface force so far (the run starts at rest)
            self.f_scale = max(self.f_scale, float(np.linalg.norm(y)))
            if np.linalg.norm(r) <= self.tol * self.f_scale:
                break
            dx = np.linalg.solve(np.eye(n) - self.J, r)
            x_new = x + dx
            y_new, p = self._evaluate(soil, plat, tokens, qv, f0, x_new)
            # Broyden update of J with the secant (x, y) -> (x_new, y_new), skipped when
            # the step is at round-off level (the secant would be noise)
            dd = float(dx @ dx)
            if dd > (1e-12 * max(float(np.linalg.norm(x)), 1.0)) ** 2:
                self.J += np.outer((y_new - y) - self.J @ dx, dx) / dd
            x, y = x_new, y_new
        else:
            raise CosimError(f"the iteration did not converge in {self.max_iter} steps "
                             f"(residual {np.linalg.norm(y - x):.3g} N)")
        self.prev_f = f0
        rec[:] = 0.0
        rec[:n] = rec[n:2 * n] = f0
        rec[2 * n:3 * n] = (x - f0) / h
        return p
