"""Jacobi with linear extrapolation of force and velocity."""

from __future__ import annotations

import numpy as np

from .base import Algorithm


class JacobiExtrapolated(Algorithm):
    """Jacobi with first-order hold by extrapolation.

    Rates from the last two communication points: the platform sees
    ``f_n + (f_n - f_(n-1)) / h * tau``, the soil moves with
    ``q(tau) = q_n + v_n tau + a tau^2 / 2``, ``a = (v_n - v_(n-1)) / h``.  Second
    order where stable; stable for small steps only.
    """

    name = "jacobi-extrapolated"

    def __init__(self, n, h, SJ=None):
        super().__init__(n, h, SJ)
        self.memory_size = 2 * n
        self.prev = None  # f and v at the previous communication point

    def step(self, soil, plat, qv, rec):
        L, n, h = self.lay, self.n, self.h
        v = qv[L.v]
        a = np.zeros(n) if self.prev is None else (v - self.prev[1]) / h
        soil.set_inputs(L.motion(qv[L.q], v, a))
        f = soil.outputs()[L.f]
        df = np.zeros(n) if self.prev is None else (f - self.prev[0]) / h
        plat.set_force(np.concatenate([f, df]))
        soil.do_step(h)
        plat.do_step(h)
        self.prev = (f, v)
        rec[:] = 0.0
        rec[:n] = rec[n:2 * n] = f
        rec[2 * n:3 * n] = df
        return plat.outputs()

    def get_memory(self):
        if self.prev is None:
            return np.zeros(2 * self.n)
        return np.concatenate(self.prev)

    def set_memory(self, mem):
        self.prev = (mem[:self.n].copy(), mem[self.n:].copy())
