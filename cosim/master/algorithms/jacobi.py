"""Jacobi exchange with zero-order hold (what fmpy's simulate_ssp and libcosim do)."""

from __future__ import annotations

import numpy as np

from ..fmu_calls import Calls, ChunkCalls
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

    def run_chunk(self, soil, plat, m, P, R):
        """``m`` steps on two FMU sides through their C functions (the calls of
        :meth:`step` on the chunk's rows; see :meth:`.ecp.ECP.run_chunk`)."""
        return JacobiFast.of(soil, plat).run(self, m, P, R, importer=False)


class JacobiFast(ChunkCalls):
    """The calls of the Jacobi chunk loops (:class:`Jacobi`, and with ``importer`` the
    importers' order of :class:`.importer.ImporterJacobi`) on two FMU sides.

    The platform's outputs land in ``Q[i]`` (the Layout order, ``[q, v]`` first), from
    where the soil reads its ``q, v`` for the next step (``a = j = 0`` are set once); the
    soil's outputs land in ``S[i]``, from where the platform reads ``f`` (``df = 0`` set
    once).
    """

    def __init__(self, soil, plat):
        n = self.n = soil.n
        self.s, self.p = Calls(soil.slave), Calls(plat.slave)
        self.s_vr, self.s_n = self.s.refs(soil._out.names)
        self.p_vr, self.p_n = self.p.refs(plat._out.names)
        self.qv_vr, _ = self.s.refs(soil._in.names[:2 * n])
        self.aj_vr, _ = self.s.refs(soil._in.names[2 * n:])
        self.f_vr, _ = self.p.refs(plat._force.names[:n])
        self.df_vr, _ = self.p.refs(plat._force.names[n:])
        self.zeros = np.zeros(2 * n)

    def run(self, alg, m, P, R, importer: bool):
        n, h, L = self.n, alg.h, alg.lay
        sc, pc = self.s.c, self.p.c
        s_get, s_set, s_step = self.s._get, self.s._set, self.s._step
        p_get, p_set, p_step = self.p._get, self.p._set, self.p._step
        s_vr, s_n, p_vr, p_n = self.s_vr, self.s_n, self.p_vr, self.p_n
        qv_vr, f_vr, n2 = self.qv_vr, self.f_vr, 2 * n
        S = np.empty((m + 1, s_n))  # importer: S[i] the soil outputs the platform gets
        Q = np.empty((m + 1, p_n))
        Q[0] = P[0]
        z = self.zeros.ctypes.data
        if s_set(sc, self.aj_vr, n2, z) or p_set(pc, self.df_vr, n, z):
            return 0, self.rewind(0, 0, [0.0], "setting a, j, df = 0 failed")
        s0, s_row, q0, q_row = S.ctypes.data, s_n * 8, Q.ctypes.data, p_n * 8
        times = self.s.slave.step_times(h, m)
        self.p.slave.step_times(h, m)
        done, err = m, None
        if importer:
            if alg.f is None:  # the first exchange: the soil force for the start motion
                if s_set(sc, qv_vr, n2, q0) or s_get(sc, s_vr, s_n, s0):
                    return 0, self.rewind(m, 0, times, "the soil failed")
            else:
                S[0, L.f] = alg.f
        for i in range(m):
            t = times[i]
            srow, qrow, qnext = s0 + i * s_row, q0 + i * q_row, q0 + (i + 1) * q_row
            if importer:  # the force of the last exchange, then the soil's after its step
                if (s_set(sc, qv_vr, n2, qrow) or p_set(pc, f_vr, n, srow)
                        or s_step(sc, t, h, 1) or p_step(pc, t, h, 1)
                        or s_get(sc, s_vr, s_n, srow + s_row) or p_get(pc, p_vr, p_n, qnext)):
                    done, err = i, "an FMU refused the step"
                    break
            elif (s_set(sc, qv_vr, n2, qrow) or s_get(sc, s_vr, s_n, srow)
                  or p_set(pc, f_vr, n, srow) or s_step(sc, t, h, 1) or p_step(pc, t, h, 1)
                  or p_get(pc, p_vr, p_n, qnext)):
                done, err = i, "an FMU refused the step"
                break
        if err is not None:
            err = self.rewind(m, done, times, err)
        P[1:done + 1] = Q[1:done + 1]
        R[:done] = 0.0
        R[:done, :n] = R[:done, n:2 * n] = S[:done, L.f]
        if importer and done:
            alg.f = S[done, L.f].copy()
        return done, err
