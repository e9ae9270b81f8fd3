"""Energy-conserving projection coupling (the default)."""

from __future__ import annotations

import ctypes

import numpy as np

from ..fmu_calls import Calls, ChunkCalls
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

    def run_chunk(self, soil, plat, m, P, R):
        """``m`` steps on two FMU sides straight through the FMUs' C functions.

        The same calls as :meth:`step` (soil getReal, platform setReal of ``pf``, doStep,
        getReal, soil setReal of ``[q, d]``, doStep) on ctypes buffers that the two FMUs
        share without copies: the soil's ``pf`` outputs are the platform's inputs in
        place, and the platform's outputs are read in the order ``[q, pv, ...]`` that is
        the soil's input vector.  The rows for the books are stored per step and
        rearranged once per chunk.

        Parameters
        ----------
        soil, plat : FMUSoil, FMUPlatform
        m : int
            Steps.
        P : ndarray, shape (>= m + 1, 6n + 2)
            ``P[0]``: the platform outputs at the start (in); ``P[1:m+1]`` (out).
        R : ndarray, shape (>= m, 4n)
            Per step: the soil force at the start and the force the platform saw.

        Returns
        -------
        int, str or None
            Steps done, and why the last one failed (None: all done).
        """
        fast = _EcpFast.of(soil, plat)
        return fast.run(self, m, P, R)


#: what stopped a chunk's steps (the C loop's ``failed``, the Python loop's the same)
FAILURES = {1: "the soil's fmi2GetReal failed", 2: "the platform refused the step",
            3: "the soil refused the step"}
#: run the exchange loop in C when a compiler is there (False: the Python loop always)
USE_C_LOOP = True
_C_LOOP = []  # the loaded library (or None: not available), once per process


def c_loop():
    """The compiled exchange loop (``ecp_loop`` of ``cosim/master/c/ecp_loop.c``, built
    once and cached by :func:`cosim.nativebuild.compile_engine`), or None without a C
    compiler (or with :data:`USE_C_LOOP` false): then the Python loop runs, the same
    calls at about twice the cost per step."""
    if not USE_C_LOOP:
        return None
    if not _C_LOOP:
        from ...nativebuild import NativeBuildError, compile_engine

        try:
            lib = ctypes.CDLL(str(compile_engine("ecp-loop")))
        except (NativeBuildError, OSError):
            lib = None
        if lib is not None:
            f = lib.ecp_loop
            f.restype = ctypes.c_int
            f.argtypes = ([ctypes.c_void_p] * 8 + [ctypes.c_void_p, ctypes.c_size_t,
                                                   ctypes.c_void_p, ctypes.c_void_p,
                                                   ctypes.c_size_t, ctypes.c_void_p,
                                                   ctypes.c_size_t]
                          + [ctypes.c_void_p] * 4 + [ctypes.c_double, ctypes.c_int,
                                                     ctypes.c_void_p])
        _C_LOOP.append(lib)
    return _C_LOOP[0]


class _EcpFast(ChunkCalls):
    """The calls and buffers of :meth:`ECP.run_chunk` for two FMU sides.

    Through :class:`~cosim.master.fmu_calls.Calls` the soil's outputs land straight in
    the chunk's row ``S[i]``, the platform reads its ``pf`` inputs from there, and the
    platform's outputs land in ``Q[i]`` in the order ``[pv0, pv1, pv2, q, v, fr, omega_r,
    psi]``; the soil's input motion ``[q_n, d]`` is assembled in a small buffer by two
    memory moves.
    """

    def __init__(self, soil, plat):
        n = self.n = soil.n
        self.s, self.p = Calls(soil.slave), Calls(plat.slave)
        self.s_vr, self.s_n = self.s.refs(soil._out.names)  # the Layout order
        self.proj_vr, _ = self.p.refs(plat._proj.names)
        names = plat._out.names  # [q, v, fr, pv0..2, omega_r, psi] (the Layout order)
        order = (list(range(3 * n, 6 * n)) + list(range(0, 3 * n))
                 + [6 * n, 6 * n + 1])  # -> [pv, q, v, fr, omega_r, psi]
        self.p_vr, self.p_n = self.p.refs([names[i] for i in order])
        self.perm = np.argsort(order)  # back to the Layout order
        self.in_vr, _ = self.s.refs(soil._in.names)  # [q, v, a, j] = [q, d0, d1, d2]
        self.B = np.zeros(4 * n)  # [q_n, d]

    def run(self, alg, m, P, R):
        n, h, L = self.n, alg.h, alg.lay
        S = np.empty((m, self.s_n))
        Q = np.empty((m, self.p_n))
        self.B[:n] = P[0][L.q]
        times = self.s.slave.step_times(h, m)
        self.p.slave.step_times(h, m)
        lib = c_loop()
        if lib is not None:
            done, failed = self._steps_in_c(lib, h, m, S, Q, times)
        else:
            done, failed = self._steps_in_python(h, m, S, Q, times)
        err = self.rewind(m, done, times, FAILURES[failed]) if failed else None
        P[1:done + 1] = Q[:done, self.perm]
        R[:done, :n] = S[:done, L.f]
        R[:done, n:] = S[:done, L.pf] + Q[:done, :3 * n] @ alg.SJ.T
        return done, err

    def _steps_in_c(self, lib, h, m, S, Q, times) -> tuple[int, int]:
        """The steps in C (cosim/master/c/ecp_loop.c): ``(steps done, FAILURES key or
        0)``."""
        T = np.ascontiguousarray(times, dtype=float)
        failed = ctypes.c_int(0)
        done = lib.ecp_loop(self.s.addr["get"], self.s.addr["set"], self.s.addr["step"],
                            self.s.c, self.p.addr["set"], self.p.addr["step"],
                            self.p.addr["get"], self.p.c, self.s_vr, self.s_n, self.proj_vr,
                            self.p_vr, self.p_n, self.in_vr, self.n, S.ctypes.data,
                            Q.ctypes.data, self.B.ctypes.data, T.ctypes.data, h, m,
                            ctypes.byref(failed))
        return done, failed.value

    def _steps_in_python(self, h, m, S, Q, times) -> tuple[int, int]:
        """The same calls from Python, for a machine without a C compiler."""
        n = self.n
        sc, pc = self.s.c, self.p.c
        s_get, s_set, s_step = self.s._get, self.s._set, self.s._step
        p_get, p_set, p_step = self.p._get, self.p._set, self.p._step
        s_vr, s_n, p_vr, p_n = self.s_vr, self.s_n, self.p_vr, self.p_n
        proj_vr, in_vr, n3, n4 = self.proj_vr, self.in_vr, 3 * n, 4 * n
        move = ctypes.memmove
        b0 = self.B.ctypes.data
        b_d, d_bytes, q_bytes = b0 + n * 8, n3 * 8, n * 8
        s0, s_row, pf_off = S.ctypes.data, s_n * 8, n3 * 8
        q0, q_row, q_off = Q.ctypes.data, p_n * 8, n3 * 8
        for i in range(m):
            t = times[i]
            srow, qrow = s0 + i * s_row, q0 + i * q_row
            if s_get(sc, s_vr, s_n, srow):
                return i, 1
            if (p_set(pc, proj_vr, n3, srow + pf_off) or p_step(pc, t, h, 1)
                    or p_get(pc, p_vr, p_n, qrow)):
                return i, 2
            move(b_d, qrow, d_bytes)
            if s_set(sc, in_vr, n4, b0) or s_step(sc, t, h, 1):
                return i, 3
            move(b0, qrow + q_off, q_bytes)
        return m, 0

