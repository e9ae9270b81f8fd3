"""Energy-conserving projection coupling (the default)."""

from __future__ import annotations

import numpy as np

from .base import Algorithm


class ECP(Algorithm):
    """Energy-conserving projection coupling.

    At ``t_n`` the soil reports ``pf``: the Taylor coefficients of the L2 projection onto
    quadratics, over the coming step, of its force for the motion held at ``q_n``; with
    its interface matrix ``SJ`` the projected force for a velocity quadratic ``d`` is
    ``e = pf + SJ d`` exactly.  The platform takes ``pf`` (and ``SJ``, a parameter),
    solves its step implicitly with the soil force ``e(tau)`` where ``d`` is the L2
    projection of its own velocity, and returns ``d`` (``pv``); the soil then moves with
    ``q(tau) = q_n + int_0^tau d``, which ends at the platform's ``q_(n+1)``.

    Both sides are exact; force and velocity are projections on the same space, so the
    work ``int e . v = int e . d`` done by the platform equals the work the soil receives
    (its output ``work``) up to round-off, and with a passive soil the scheme is stable
    for any step.  One doStep per FMU per step, no rollback.  Accuracy: the monolithic
    solver's, see ``docs/theory.md``.
    """

    name = "ecp"
    platform_coupling = 1

    def step(self, soil, plat, qv, rec):
        L = self.lay
        y = soil.outputs()
        pf = y[L.pf]
        plat.set_projection(pf)
        plat.do_step(self.h)
        p = plat.outputs()
        d = p[L.pv]
        soil.set_inputs(np.concatenate([qv[L.q], d]))
        soil.do_step(self.h)
        rec[:self.n] = y[L.f]
        rec[self.n:] = pf + self.SJ @ d
        return p
