"""Gauss-Seidel exchange with zero-order hold."""

from __future__ import annotations

import numpy as np

from .base import Algorithm


class GaussSeidel(Algorithm):
    """Gauss-Seidel with zero-order hold: the platform steps first with the soil force
    ``f_n`` held, then the soil follows the platform's new state along the line through
    ``q_(n+1)`` with slope ``v_(n+1)``: ``q(tau) = q_(n+1) - v_(n+1) (h - tau)``.
    First order, stable for small steps only."""

    name = "gauss-seidel"

    def step(self, soil, plat, qv, rec):
        L, h = self.lay, self.h
        soil.set_inputs(L.motion(qv[L.q], qv[L.v]))
        f = soil.outputs()[L.f]
        plat.set_force(np.concatenate([f, np.zeros(self.n)]))
        plat.do_step(h)
        p = plat.outputs()
        q1, v1 = p[L.q], p[L.v]
        soil.set_inputs(L.motion(q1 - h * v1, v1))
        soil.do_step(h)
        rec[:] = 0.0
        rec[:self.n] = rec[self.n:2 * self.n] = f
        return p
