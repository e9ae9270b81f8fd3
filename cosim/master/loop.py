"""The step loop of a co-simulation: ``alg.step`` per step, bookkeeping per chunk."""

from __future__ import annotations

import time

import numpy as np

from .books import Books, CosimResult
from .errors import CosimDiverged


def run_loop(alg, soil, plat, dofs, nsteps: int, h: float, every: int, writer,
             progress: bool, divergence_ratio: float, RunResult, chunk: int = 250,
             max_displacement: float = 10.0, interrupt=None, scale=None,
             speed=None) -> CosimResult:
    """Advance ``nsteps`` steps of ``h`` [s] with ``alg`` on the sides ``soil``, ``plat``.

    An FMU that refuses a step, non-finite values, a displacement above
    ``max_displacement`` [m] or an energy residual above ``divergence_ratio`` times the
    rotor's work stop the run with :class:`CosimDiverged`; the rows written so far stay.
    ``interrupt`` (a :class:`cosim.interrupt.DeferredInterrupt`) is checked between
    chunks: a Ctrl-C stops the run there with :class:`cosim.interrupt.Interrupted`.
    ``scale`` converts the sides' physical ports to the model's DOFs (:class:`.books.Books`);
    ``speed`` (the profile's ``speed``, a function of time) gives the run its envelope over
    every step (:class:`cosim.results.WindowMax`).
    """
    from cosim.fmi import FMUError
    from cosim.interrupt import Interrupted

    n = len(dofs)
    books = Books(alg, dofs, h, every, writer, divergence_ratio, max_displacement, scale,
                  t_end=nsteps * h if speed is not None else None)
    L = books.lay
    P = np.empty((chunk + 1, 6 * n + 2))  # platform outputs at t_k0 .. t_k0+chunk
    R = np.zeros((chunk, 4 * n))  # per step: soil force at the start, force seen (3n)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=nsteps, desc=f"co-simulation ({alg.name})", unit="step",
                   unit_scale=True, leave=False, mininterval=0.5)
    t0 = time.perf_counter()
    p = plat.outputs()
    y = soil.outputs()
    stop_msg = None
    k0 = 0
    # two FMUs and an algorithm with a chunk loop through the C functions: that loop
    fast = getattr(alg, "run_chunk", None) if hasattr(soil, "slave") and hasattr(
        plat, "slave") and not (soil.slave.tracing or plat.slave.tracing) else None
    try:
        while k0 < nsteps and stop_msg is None:
            m = min(chunk, nsteps - k0)
            P[0] = p
            if fast is not None:
                done, err = fast(soil, plat, m, P, R)
                if err is not None:
                    stop_msg = f"an FMU refused the step ({err})"
                m, p = done, P[done]
            else:
                i = 0
                try:
                    for i in range(m):
                        p = alg.step(soil, plat, p[L.qv], R[i])
                        P[i + 1] = p
                except FMUError as exc:  # an FMU refused a step: usually the run blew up
                    m, p = i, P[i]
                    stop_msg = f"an FMU refused the step ({exc})"
            y = soil.outputs()  # at the chunk's end: its work closes the energy balance
            with np.errstate(all="ignore"):  # a diverging run is reported, not warned about
                stop_msg = books.chunk(P, R, y, k0, m) or stop_msg
            k0 += m
            if bar is not None:
                bar.update(m)
            if interrupt is not None and interrupt.requested and stop_msg is None:
                raise Interrupted(f"interrupted at t = {k0 * h:.6g} s of {nsteps * h:.6g} s "
                                  f"(step {k0} of {nsteps}); the FMUs are terminated and "
                                  "freed", time=k0 * h)
    finally:
        if bar is not None:
            bar.close()
    seconds = time.perf_counter() - t0
    if stop_msg is not None:
        tk = k0 * h
        raise CosimDiverged(
            f"co-simulation diverged at t = {tk:.6g} s (algorithm '{alg.name}', step "
            f"h = {h:g} s): {stop_msg}. The results up to t = {tk:.6g} s are kept. Try "
            "`algorithm=ecp` (stable for any step with a passive soil model) or a smaller "
            "`step`; the spectral radius of each algorithm's one-step map against h "
            "(`cosim stability`) shows where it is stable.", time=tk, residual=books.resid)
    if nsteps % every == 0:
        books.end_row(p, y, nsteps * h)
    return books.result(seconds, RunResult, speed)
