"""Monolithic reference solution of the coupled platform-soil system (eq. 12-14, 25).

The coupled system ``z' = Ac z + Bc f(t)`` (see :mod:`cosim.coupled`) is advanced
*exactly* over each step h for a forcing that is the cubic Hermite interpolant of ``f``
and ``df/dt`` at the step ends (the rotor force and its derivative are known in closed
form, :mod:`ssi_kernel.platform`), by :mod:`cosim.discrete`: in the modal basis while
its eigenvectors are well conditioned, else in the complex Schur basis (no
eigenvectors: a defective system, e.g. a soil model with a repeated pole, runs as well).
The linear part is thus integrated without error; the only approximation is the Hermite
representation of the unbalance force, whose relative error is about
``(omega_r h)^4 / 384`` (1e-7 at h = 0.5 ms, omega_r = 180 rad/s).  The recursion runs as
first-order IIR filters (``scipy.signal.lfilter``) over chunks of steps, so a 250 s run
at h = 1e-4 s takes about a second.

A spinning rotor (a six-DOF platform with ``J_p > 0``) adds its gyroscopic matrix
``G(omega)`` to the damping; in a run-up ``G`` changes with the speed, and the recursion
holds it at each block's mid speed over blocks short enough for the speed to change by
at most :data:`~ssi_kernel.constants.GYRO_DOMEGA`, each block's exact step interpolated
in the speed (:mod:`cosim.gyroscopic`).

The coupled system must be stable; an unstable one (a non-passive soil model can make a
stable soil model unstable once coupled) is refused unless ``deflate_coupled=True``
shifts its unstable eigenvalues as the paper did (section 7), which is then recorded.
"""

from __future__ import annotations

import numpy as np

from soil_fmu.deflation import deflate
from soil_fmu.model import SoilModel
from ssi_kernel.platform import Platform
from ssi_kernel.speed import SpeedProfile

from .coupled import build_coupled
from .discrete import propagator
from .grid import SimulationError, output_every, step_count
from .gyroscopic import GyroscopicRecursion, varying_gyroscopic
from .results import ResultWriter, RunResult, WindowMax


def simulate_monolithic(model: SoilModel, platform: Platform, profile: SpeedProfile,
                        step: float, *, output_step: float | None = None,
                        deflate_coupled: bool = False, chunk: int = 32768,
                        writer: ResultWriter | None = None, progress: bool = False) -> RunResult:
    """Run-up of the rigid platform on the soil model (exact integration of the linear
    system, :mod:`cosim.discrete`).

    Parameters
    ----------
    model : SoilModel
    platform : Platform
    profile : SpeedProfile
    step : float
        Step h [s]; must divide the run.
    output_step : float, optional
        Rows every ``output_step`` [s], a multiple of ``step`` (default ``step``); peaks
        are taken over every step.
    deflate_coupled : bool
        Shift unstable coupled eigenvalues (the paper's deflation) instead of refusing.
    chunk : int
        Steps per block of the vectorized recursion.
    writer : ResultWriter, optional
        Receives the rows as they are produced.
    progress : bool
        Show a progress bar.

    Returns
    -------
    RunResult
        Histories (rows at ``t = 0, output_step, ...``), peaks [m] and their times [s].

    Raises
    ------
    SimulationError
        Bad step, an unstable coupled system.
    """
    t_end = profile.t_end
    nsteps = step_count(step, t_end)
    every = output_every(output_step, step)
    varying = varying_gyroscopic(profile, platform)
    if varying and deflate_coupled:
        raise SimulationError("`deflate_coupled` shifts the eigenvalues of one coupled "
                              "system; with a spinning rotor in a run-up the system changes "
                              "with the speed: refit a passive soil model instead")
    sys = build_coupled(model, platform, float(profile.speed(0.0))
                        if getattr(platform, "gyroscopic_inertia", 0.0) > 0 else None)
    deflated = []
    if varying:  # G(omega) at each block's mid speed (cosim.gyroscopic)
        prop = GyroscopicRecursion(model, platform, profile, step, nsteps)
        facts = {"coupled_eigenvalues": sys.eigenvalues().tolist(), **prop.facts()}
    else:
        Ac = sys.Ac
        lam = np.linalg.eigvals(Ac)
        if lam.real.max() >= 0:
            if not deflate_coupled:
                bad = lam[lam.real >= 0]
                worst = bad[np.argmax(bad.real)]
                raise SimulationError(
                    f"the coupled platform-soil system is unstable: {len(bad)} eigenvalue(s) "
                    f"with Re >= 0 (largest {worst.real:.4g} 1/s at Im {worst.imag:.4g} "
                    "rad/s); the soil model is probably not passive. Refit with `method=vf` "
                    "(passivity enforced), or pass `deflate_coupled` to shift them as the "
                    "paper did")
            res = deflate(Ac)
            Ac = res.A
            deflated = list(zip(res.original, res.shifted))
        prop, facts = propagator(Ac, sys.Bc, step)
    R = sys.output_matrix()
    dofs = sys.dofs
    n = sys.n

    Rre, Rim = prop.outputs(R)
    Rq_re, Rv_re = np.ascontiguousarray(Rre[:n]), np.ascontiguousarray(Rre[n:2 * n])
    Rq_im, Rv_im = ((None, None) if Rim is None else
                    (np.ascontiguousarray(Rim[:n]), np.ascontiguousarray(Rim[n:2 * n])))
    segments = [(k, min(k + chunk, nsteps)) for k in range(0, nsteps, chunk)]
    # breakpoints of the speed profile: the end-of-step force uses the left limit of beta
    bp_steps = np.round(profile.breakpoints / step).astype(np.int64)
    t_out, q_out, v_out, f_out, fr_out = [], [], [], [], []
    peaks = np.zeros(n)
    peak_t = np.zeros(n)
    vpeaks = np.zeros(n)
    windows = WindowMax(t_end, n)
    ctx = writer if writer is not None else _Null()
    it = segments
    if progress:
        from tqdm import tqdm

        it = tqdm(it, total=len(segments), desc="monolithic",
                  unit="chunk", leave=False)
    with ctx:
        for k0, k1 in it:
            ks = np.arange(k0, k1 + 1)
            tk = ks * step
            F, dF = platform.forces_and_rates(tk, profile, dofs)
            Fl, dFl = F[1:].copy(), dF[1:].copy()
            hit = np.flatnonzero(np.isin(ks[1:], bp_steps)) if bp_steps.size else ()
            if len(hit):
                Fl[hit], dFl[hit] = platform.forces_and_rates(tk[1:][hit], profile, dofs,
                                                              left=True)
            FsT = np.vstack([F[:-1].T, dF[:-1].T, Fl.T, dFl.T])  # (4n, m)
            P = prop.advance(FsT)
            # peaks of q and v over every step; everything else on the output grid
            Yq = _rows(Rq_re, Rq_im, P)  # (n, m) at t_(k0+1..k1)
            Yv = _rows(Rv_re, Rv_im, P)
            vpeaks = np.maximum(vpeaks, np.abs(Yv).max(axis=1))
            absq = np.abs(Yq)
            windows.add(tk[1:], absq.T)
            imax = np.argmax(absq, axis=1)
            for d in range(n):
                if absq[d, imax[d]] > peaks[d]:
                    peaks[d] = absq[d, imax[d]]
                    peak_t[d] = tk[1 + imax[d]]
            sel = np.flatnonzero(ks[1:] % every == 0)
            rows_t = tk[1:][sel]
            Y = _rows(Rre, Rim, P[:, sel]).T  # (len(sel), 3n)
            Fout = Fl[sel]
            if k0 == 0:  # the initial state (at rest)
                rows_t = np.concatenate([[0.0], rows_t])
                Y = np.vstack([np.zeros((1, 3 * n)), Y])
                Fout = np.vstack([F[:1], Fout])
            if len(rows_t):
                rows = (rows_t, Y[:, :n], Y[:, n:2 * n], Y[:, 2 * n:], Fout,
                        profile.speed(rows_t), profile.angle(rows_t))
                t_out.append(rows[0])
                q_out.append(rows[1])
                v_out.append(rows[2])
                f_out.append(rows[3])
                fr_out.append(rows[4])
                if writer is not None:
                    writer.write(*rows)
    t = np.concatenate(t_out)
    meta = {"method": f"monolithic (exact {facts['integrator']} recursion, Hermite forcing)",
            "step": step, "output_step": every * step, **facts,
            "deflated_coupled": [[complex(o), complex(s)] for o, s in deflated],
            "profile": profile.describe()}
    return RunResult(list(dofs), t, np.concatenate(q_out), np.concatenate(v_out),
                     np.concatenate(f_out), np.concatenate(fr_out), profile.speed(t),
                     profile.angle(t), dict(zip(dofs, peaks.tolist())),
                     dict(zip(dofs, peak_t.tolist())), step, meta,
                     peak_velocities=dict(zip(dofs, vpeaks.tolist())),
                     envelope=windows.result(profile.speed))


def _rows(Rre: np.ndarray, Rim: np.ndarray | None, P: np.ndarray) -> np.ndarray:
    """``Re(R V p)`` for the propagator's coordinates ``P`` (columns): ``Rre @ P`` for real
    states (``Rim`` None), else ``Rre @ Re P - Rim @ Im P``."""
    if Rim is None:
        return Rre @ P
    if not P.flags.c_contiguous:
        return Rre @ P.real - Rim @ P.imag
    Pv = P.view(float)  # re, im interleaved
    return (Rre @ Pv)[:, 0::2] - (Rim @ Pv)[:, 1::2]


class _Null:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
