"""Monolithic reference solution of the coupled platform-soil system (eq. 12-14, 25).

The coupled system ``z' = Ac z + Bc f(t)`` (see :mod:`cosim.coupled`) is decoupled by
its eigenvectors, ``Ac = X diag(lambda) X^-1``, ``p = X^-1 z``:

    p_j' = lambda_j p_j + g_j(t),     g = X^-1 Bc f.

Each modal equation is advanced *exactly* over a step h for a forcing that is the cubic
Hermite interpolant of ``f`` and ``df/dt`` at the step ends (the rotor force and its
derivative are known in closed form, :mod:`ssi_kernel.platform`)::

    p_(k+1) = e^(lambda h) p_k + W0 g_k + W1 g'_k + W2 g_(k+1) + W3 g'_(k+1),

with weights from the integrals ``int_0^h e^(lambda (h - tau)) tau^m / m! d tau``
(m = 0..3), computed from the matrix exponential of a 5x5 matrix per mode (exact for any
``lambda h``, also stiff modes).  The linear part is thus integrated without error; the
only approximation is the Hermite representation of the unbalance force, whose relative
error is about ``(omega_r h)^4 / 384`` (1e-7 at h = 0.5 ms, omega_r = 180 rad/s).  The
recursion runs as one first-order IIR filter per mode (``scipy.signal.lfilter``) over
chunks of steps, so a 250 s run at h = 1e-4 s takes about a second.

The coupled system must be stable; an unstable one (a non-passive soil model can make a
stable soil model unstable once coupled) is refused unless ``deflate_coupled=True``
shifts its unstable eigenvalues as the paper did (section 7), which is then recorded.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg, signal

from soil_fmu.deflation import deflate
from soil_fmu.model import SoilModel
from ssi_kernel.platform import Platform
from ssi_kernel.speed import SpeedProfile

from .coupled import build_coupled
from .grid import SimulationError, output_every, step_count
from .results import ResultWriter, RunResult


def hermite_modal_weights(lam: np.ndarray, h: float):
    """Weights of the exact modal step with cubic Hermite forcing.

    Parameters
    ----------
    lam : ndarray, shape (m,)
        Modal eigenvalues [1/s] (complex).
    h : float
        Step [s].

    Returns
    -------
    a, W0, W1, W2, W3 : ndarray, shape (m,)
        ``p_(k+1) = a p_k + W0 g_k + W1 g'_k + W2 g_(k+1) + W3 g'_(k+1)`` for the forcing
        ``g`` and its rate at the step ends, ``a = e^(lam h)``.
    """
    lam = np.asarray(lam, dtype=complex)
    I = np.zeros((len(lam), 4), complex)
    for j, l in enumerate(lam):
        M = np.zeros((5, 5), complex)
        M[0, 0] = l
        M[0, 1] = 1.0
        M[1, 2] = M[2, 3] = M[3, 4] = 1.0
        E = linalg.expm(M * h)
        # E[0, 1:] = int e^{l(h-tau)} [1, tau, tau^2/2, tau^3/6] d tau
        I[j] = E[0, 1:]
    a = np.exp(lam * h)
    J0, J1, J2, J3 = I[:, 0], I[:, 1], 2 * I[:, 2], 6 * I[:, 3]  # int e^{.} tau^m
    # g(tau) = c0 + c1 tau + c2 tau^2 + c3 tau^3, the cubic Hermite through g0, g'0, g1, g'1:
    # c0 = g0, c1 = g'0, c2 = 3 (g1 - g0)/h^2 - (2 g'0 + g'1)/h,
    # c3 = 2 (g0 - g1)/h^3 + (g'0 + g'1)/h^2
    W0 = J0 - 3 * J2 / h ** 2 + 2 * J3 / h ** 3
    W1 = J1 - 2 * J2 / h + J3 / h ** 2
    W2 = 3 * J2 / h ** 2 - 2 * J3 / h ** 3
    W3 = -J2 / h + J3 / h ** 2
    return a, W0, W1, W2, W3


def simulate_monolithic(model: SoilModel, platform: Platform, profile: SpeedProfile,
                        step: float, *, output_step: float | None = None,
                        deflate_coupled: bool = False, chunk: int = 32768,
                        writer: ResultWriter | None = None, progress: bool = False) -> RunResult:
    """Run-up of the rigid platform on the soil model (exact modal integration).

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
        Bad step, an unstable or defective coupled system.
    """
    t_end = profile.t_end
    nsteps = step_count(step, t_end)
    every = output_every(output_step, step)
    sys = build_coupled(model, platform)
    Ac = sys.Ac
    lam = np.linalg.eigvals(Ac)
    deflated = []
    if lam.real.max() >= 0:
        if not deflate_coupled:
            bad = lam[lam.real >= 0]
            worst = bad[np.argmax(bad.real)]
            raise SimulationError(
                f"the coupled platform-soil system is unstable: {len(bad)} eigenvalue(s) with "
                f"Re >= 0 (largest {worst.real:.4g} 1/s at Im {worst.imag:.4g} rad/s); the soil "
                "model is probably not passive. Refit with `method=vf` (passivity enforced), "
                "or pass `deflate_coupled` to shift them as the paper did")
        res = deflate(Ac)
        Ac = res.A
        deflated = list(zip(res.original, res.shifted))
    lam, X = np.linalg.eig(Ac)
    cond = np.linalg.cond(X)
    if not np.isfinite(cond) or cond > 1e10:
        raise SimulationError(
            f"the coupled system is (nearly) defective (eigenvector condition {cond:.2e}); the "
            "modal integrator cannot be used; perturb the model or use another order")
    Xinv = np.linalg.inv(X)
    # a real system: modes come in exact conjugate pairs (LAPACK), and with real forcing
    # z = sum_real x p + 2 Re sum_(Im lambda > 0) x p: propagate one member of each pair
    keep = np.flatnonzero(lam.imag >= 0)
    weight = np.where(lam.imag[keep] > 0, 2.0, 1.0)
    if len(keep) + int(np.sum(lam.imag > 0)) != len(lam):
        keep, weight = np.arange(len(lam)), np.ones(len(lam))
    G = (Xinv @ sys.Bc)[keep]  # (Nk, n)
    R = (sys.output_matrix() @ X)[:, keep] * weight[None, :]  # (3n, Nk)
    a, W0, W1, W2, W3 = hermite_modal_weights(lam[keep], step)
    # one matrix maps the stacked forcing [f_k, f'_k, f_k+1, f'_k+1] to the modal input
    GwT = np.hstack([G * W0[:, None], G * W1[:, None], G * W2[:, None], G * W3[:, None]])
    GwT_re, GwT_im = np.ascontiguousarray(GwT.real), np.ascontiguousarray(GwT.imag)
    dofs = sys.dofs
    n = sys.n
    Nk = len(keep)
    Rq_re, Rq_im = np.ascontiguousarray(R[:n].real), np.ascontiguousarray(R[:n].imag)
    Rv_re, Rv_im = np.ascontiguousarray(R[n:2 * n].real), np.ascontiguousarray(R[n:2 * n].imag)
    p = np.zeros(Nk, complex)
    # breakpoints of the speed profile: the end-of-step force uses the left limit of beta
    bp_steps = np.round(profile.breakpoints / step).astype(np.int64)
    t_out, q_out, v_out, f_out, fr_out = [], [], [], [], []
    peaks = np.zeros(n)
    peak_t = np.zeros(n)
    vpeaks = np.zeros(n)
    ctx = writer if writer is not None else _Null()
    it = range(0, nsteps, chunk)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, total=math.ceil(nsteps / chunk), desc="monolithic", unit="chunk",
                  leave=False)
    with ctx:
        for k0 in it:
            k1 = min(k0 + chunk, nsteps)
            m = k1 - k0
            ks = np.arange(k0, k1 + 1)
            tk = ks * step
            F, dF = platform.forces_and_rates(tk, profile, dofs)
            Fl, dFl = F[1:].copy(), dF[1:].copy()
            hit = np.flatnonzero(np.isin(ks[1:], bp_steps)) if bp_steps.size else ()
            if len(hit):
                Fl[hit], dFl[hit] = platform.forces_and_rates(tk[1:][hit], profile, dofs,
                                                              left=True)
            FsT = np.vstack([F[:-1].T, dF[:-1].T, Fl.T, dFl.T])  # (4n, m)
            b = np.empty((Nk, m), complex)
            b.real[...] = GwT_re @ FsT
            b.imag[...] = GwT_im @ FsT
            P = np.empty((Nk, m), complex)
            for j in range(Nk):
                P[j] = signal.lfilter([1.0], [1.0, -a[j]], b[j], zi=[a[j] * p[j]])[0]
            p = P[:, -1].copy()
            # peaks of q and v over every step; everything else on the output grid
            Pv = P.view(float)  # (Nk, 2m): re, im interleaved
            Yq = (Rq_re @ Pv)[:, 0::2] - (Rq_im @ Pv)[:, 1::2]  # (n, m) at t_(k0+1..k1)
            Yv = (Rv_re @ Pv)[:, 0::2] - (Rv_im @ Pv)[:, 1::2]
            vpeaks = np.maximum(vpeaks, np.abs(Yv).max(axis=1))
            absq = np.abs(Yq)
            imax = np.argmax(absq, axis=1)
            for d in range(n):
                if absq[d, imax[d]] > peaks[d]:
                    peaks[d] = absq[d, imax[d]]
                    peak_t[d] = tk[1 + imax[d]]
            sel = np.flatnonzero(ks[1:] % every == 0)
            rows_t = tk[1:][sel]
            Y = (R @ P[:, sel]).real.T  # (len(sel), 3n)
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
    meta = {"method": "monolithic (exact modal, Hermite forcing)", "step": step,
            "output_step": every * step, "coupled_eigenvalues": lam.tolist(),
            "eigenvector_condition": float(cond),
            "deflated_coupled": [[complex(o), complex(s)] for o, s in deflated],
            "profile": profile.describe()}
    return RunResult(list(dofs), t, np.concatenate(q_out), np.concatenate(v_out),
                     np.concatenate(f_out), np.concatenate(fr_out), profile.speed(t),
                     profile.angle(t), dict(zip(dofs, peaks.tolist())),
                     dict(zip(dofs, peak_t.tolist())), step, meta,
                     peak_velocities=dict(zip(dofs, vpeaks.tolist())))


class _Null:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
