"""Jacobi exchange with zero-order hold (what fmpy's simulate_ssp and libcosim do)."""

from __future__ import annotations

import numpy as np

from .base import Algorithm


class Jacobi(Algorithm):
    """Jacobi with zero-order hold.

    Both sides step in parallel from the values at ``t_n``: the platform holds the soil
    force ``f_n = f(q_n, v_n)`` over the step, the soil moves with
    ``q(tau) = q_n + v_n tau`` (velocity held).  First order; with the soil's stiff
    direct feedthrough stable only for small steps (roughly ``h < 2 c / k``, see
    :mod:`cosim.stability`).
    """

    name = "jacobi"

    def step(self, soil, plat, qv, rec):
        L = self.lay
        soil.set_inputs(L.motion(qv[L.q], qv[L.v]))
        f = soil.outputs()[L.f]
        plat.set_force(np.concatenate([f, np.zeros(self.n)]))
        soil.do_step(self.h)
        plat.do_step(self.h)
        rec[:] = 0.0
        rec[:self.n] = rec[self.n:2 * self.n] = f
        return plat.outputs()
