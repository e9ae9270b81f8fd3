"""Feedthrough splitting: the soil's spring-dashpot part carried by the platform."""

from __future__ import annotations

import numpy as np

from ssi_kernel.lti import hermite_to_taylor

from .base import Algorithm


class Splitting(Algorithm):
    """Feedthrough splitting.

    The soil's instantaneous stiffness and damping ``D0, D1`` (calculated parameters of
    the soil FMU) are carried implicitly by the platform (its ``K_if, C_if``); only the
    memory force ``m = C x`` is exchanged, extrapolated linearly with its exact rate
    ``dm``: ``m_n + dm_n tau``.  The soil follows the platform's motion by the cubic
    Hermite interpolant of ``(q_n, v_n, q_(n+1), v_(n+1))``.  The energy check compares
    the exchanged memory part (the soil's ``work_memory``).
    """

    name = "splitting"
    carries_feedthrough = True
    soil_work = "work_memory"

    def step(self, soil, plat, qv, rec):
        L, n, h = self.lay, self.n, self.h
        y = soil.outputs()  # inputs already at (q_n, v_n): the Hermite end of the last step
        m, dm = y[L.m], y[L.dm]
        plat.set_force(np.concatenate([m, dm]))
        plat.do_step(h)
        p = plat.outputs()
        a, j = hermite_to_taylor(qv[L.q], qv[L.v], p[L.q], p[L.v], h)
        soil.set_inputs(L.motion(qv[L.q], qv[L.v], a, j))
        soil.do_step(h)  # effective inputs are now (q1, v1)
        rec[:] = 0.0
        rec[:n] = y[L.f]
        rec[n:2 * n] = m
        rec[2 * n:3 * n] = dm
        return p
