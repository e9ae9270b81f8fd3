"""Jacobi as a generic importer runs the SSP (fmpy's ``simulate_ssp``, libcosim)."""

from __future__ import annotations

import numpy as np

from .base import Algorithm


class ImporterJacobi(Algorithm):
    """Jacobi with zero-order hold in the importers' order of calls.

    Every FMU gets the inputs of the last exchange, steps, and its outputs *after* the
    step are passed on: the platform's ``q, v`` to the soil, and the soil's force after
    its step (for the soil's own end motion ``q_n + v_n h``, velocity held) to the
    platform, which holds it over the next step.  Unlike :class:`~.jacobi.Jacobi` the
    force the platform sees is thus not the one for its own state at the step's start.
    The stability analysis of this scheme gives the step written into the SSP and the
    FMUs' default experiment (:func:`cosim.stability.plain_importer_step`).
    """

    name = "jacobi-importer"

    def __init__(self, n, h, SJ=None):
        super().__init__(n, h, SJ)
        self.memory_size = n
        self.f = None  # the soil force of the last exchange

    def step(self, soil, plat, qv, rec):
        L, n = self.lay, self.n
        soil.set_inputs(L.motion(qv[L.q], qv[L.v]))
        f = soil.outputs()[L.f] if self.f is None else self.f
        plat.set_force(np.concatenate([f, np.zeros(n)]))
        soil.do_step(self.h)
        plat.do_step(self.h)
        self.f = soil.outputs()[L.f].copy()
        rec[:] = 0.0
        rec[:n] = rec[n:2 * n] = f
        return plat.outputs()

    def run_chunk(self, soil, plat, m, P, R):
        """``m`` steps on two FMU sides through their C functions
        (:class:`.jacobi.JacobiFast`)."""
        from .jacobi import JacobiFast

        return JacobiFast.of(soil, plat).run(self, m, P, R, importer=True)

    def get_memory(self):
        return np.zeros(self.n) if self.f is None else self.f.copy()

    def set_memory(self, mem):
        self.f = np.array(mem, float)
