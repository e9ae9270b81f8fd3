"""Bookkeeping of a co-simulation run, done with arrays once per chunk of steps: peaks,
the rotor's work, the interface energy residual, the output rows, divergence."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ssi_kernel.constants import PROJECTION_DEGREE

from ..results import WindowMax
from .protocols import Layout


@dataclass
class CosimResult:
    """A finished co-simulation.

    Attributes
    ----------
    run : cosim.results.RunResult
        Time histories and peaks.
    algorithm : str
    step : float
        Communication step [s].
    seconds : float
        Wall time of the exchange loop [s].
    energy_residual : float
        Energy created by the coupling [J]: the work the soil received by its own
        account minus the work the platform did on it (exact for the exchanged
        polynomials); zero to round-off for ``ecp``.
    rotor_work : float
        Work of the unbalance force [J] (trapezoidal rule on the communication points).
    residual_history : list of (float, float)
        ``(t, energy_residual)`` at the end of every chunk.
    warnings : list of str
    """

    run: object
    algorithm: str
    step: float
    seconds: float
    energy_residual: float
    rotor_work: float
    residual_history: list = field(default_factory=list)
    warnings: list = field(default_factory=list)


def work_weights(h: float, degree: int = PROJECTION_DEGREE) -> np.ndarray:
    """``W[a, b] = int_0^h tau^a / a! * tau^b / b! d tau = h^(a+b+1) / ((a+b+1) a! b!)``:
    the work of a force with Taylor coefficients ``e`` along a velocity with Taylor
    coefficients ``d`` is ``sum_ab e_a . d_b W[a, b]``."""
    k = np.arange(degree + 1)
    fact = np.array([math.factorial(i) for i in k], float)
    s = k[:, None] + k[None, :] + 1
    return h ** s / (s * fact[:, None] * fact[None, :])


class Books:
    """Per-chunk bookkeeping (see module docstring).

    Parameters
    ----------
    alg : Algorithm
    dofs : list of str
    h : float
        Communication step [s].
    every : int
        Output every ``every``-th communication point.
    writer : cosim.results.ResultWriter or None
    divergence_ratio : float
        Stop when ``|energy residual|`` exceeds this fraction of the rotor's work.
    max_displacement : float
        Stop when a displacement exceeds this [m].
    scale : array_like, shape (n,), optional
        The sides exchange physical ports (w, u [m], phi [rad]); the rows, peaks and
        results are in the model's DOFs ``dofs`` with ``q = scale * q_port`` and
        ``f = f_port / scale`` (``scale = L`` for ``phiL = L phi``, else 1).
    """

    def __init__(self, alg, dofs, h, every, writer, divergence_ratio, max_displacement,
                 scale=None, t_end=None):
        self.alg, self.dofs, self.h, self.every = alg, list(dofs), h, every
        self.n = n = len(dofs)
        self.qs = np.ones(n) if scale is None else np.asarray(scale, float)
        self.lay = Layout(n)
        self.writer = writer
        self.divergence_ratio, self.max_displacement = divergence_ratio, max_displacement
        self.W = work_weights(h)
        self.cols = [[] for _ in range(7)]  # t, q, v, f, fr, omega_r, psi
        self.peaks = np.zeros(n)
        self.peak_t = np.zeros(n)
        self.vpeaks = np.zeros(n)
        self.windows = WindowMax(t_end, n) if t_end else None
        self.platform_work = 0.0  # work the platform did on the soil [J]
        self.resid = 0.0
        self.rotor_work = 0.0
        self.history = []

    def _rows(self, blocks):
        for lst, b in zip(self.cols, blocks):
            lst.append(np.array(b, copy=True))
        if self.writer is not None:
            self.writer.write(*blocks)

    def chunk(self, P, R, y, k0, m):
        """Steps ``k0 .. k0 + m - 1``.

        Parameters
        ----------
        P : ndarray, shape (>= m + 1, 6n + 2)
            Platform outputs at ``t_k0 .. t_(k0+m)``.
        R : ndarray, shape (>= m, 4n)
            The algorithm's step rows (soil force at the start, force seen by the
            platform).
        y : ndarray, shape (6n + 2,)
            Soil outputs at the chunk's end (its cumulative work).

        Returns
        -------
        str or None
            Why the run must stop, or None.
        """
        L, n, h = self.lay, self.n, self.h
        Pc = P[:m + 1]
        v, fr = Pc[:, L.v], Pc[:, L.fr]
        self.rotor_work += float(0.5 * h * (np.einsum("ij,ij->i", fr[:-1], v[:-1])
                                            + np.einsum("ij,ij->i", fr[1:], v[1:])).sum())
        if m:
            e = R[:m, n:].reshape(m, 3, n)
            d = Pc[1:, L.pv].reshape(m, 3, n)
            self.platform_work += float(np.einsum("kai,ab,kbi->", e, self.W, d))
        soil_work = y[getattr(L, self.alg.soil_work)]
        self.resid = float(soil_work) - self.platform_work
        qs = self.qs
        absq = np.abs(Pc[1:, L.q]) * qs
        if m:
            if self.windows is not None:
                self.windows.add((k0 + 1 + np.arange(m)) * h, absq)
            self.vpeaks = np.maximum(self.vpeaks, (np.abs(Pc[1:, L.v]) * qs).max(axis=0))
            imax = np.argmax(absq, axis=0)
            for j in range(n):
                if absq[imax[j], j] > self.peaks[j]:
                    self.peaks[j] = absq[imax[j], j]
                    self.peak_t[j] = (k0 + 1 + imax[j]) * h
        ks = np.arange(k0, k0 + m)
        sel = np.flatnonzero(ks % self.every == 0)
        if sel.size:  # output rows t_k0 .. t_(k0+m-1); the run's end row comes at the end
            self._rows((ks[sel] * h, Pc[sel, L.q] * qs, Pc[sel, L.v] * qs, R[sel, :n] / qs,
                        Pc[sel, L.fr] / qs, Pc[sel, L.omega_r], Pc[sel, L.psi]))
        self.history.append(((k0 + m) * h, self.resid))
        if not (np.all(np.isfinite(absq)) and math.isfinite(self.resid)
                and math.isfinite(self.rotor_work)):
            return "non-finite values in the coupled state"
        if m and absq.max() > self.max_displacement:
            return f"a displacement of {absq.max():.3g} m exceeds {self.max_displacement:g} m"
        if abs(self.resid) > max(1e-3, self.divergence_ratio * abs(self.rotor_work)):
            return (f"the interface energy residual {self.resid:.4g} J exceeds "
                    f"{self.divergence_ratio:g} x the work of the rotor "
                    f"({self.rotor_work:.4g} J)")
        return None

    def end_row(self, p, y, t):
        """The run's last row at ``t`` from the platform outputs ``p`` and soil's ``y``."""
        L, qs = self.lay, self.qs
        self._rows(([t], p[None, L.q] * qs, p[None, L.v] * qs, y[None, L.f] / qs,
                    p[None, L.fr] / qs, p[L.omega_r:L.omega_r + 1], p[L.psi:L.psi + 1]))

    def result(self, seconds, RunResult, speed=None) -> CosimResult:
        t, q, v, f, fr, w, psi = (np.concatenate(c) for c in self.cols)
        warnings = []
        scale = max(abs(self.rotor_work), 1e-12)
        if self.resid > 1e-3 * scale:
            warnings.append(f"positive interface energy residual {self.resid:.4g} J "
                            f"({self.resid / scale:.2%} of the rotor work): the coupling "
                            "creates energy")
        run = RunResult(self.dofs, t, q, v, f, fr, w, psi,
                        dict(zip(self.dofs, self.peaks.tolist())),
                        dict(zip(self.dofs, self.peak_t.tolist())), self.h,
                        {"method": f"co-simulation ({self.alg.name})", "step": self.h,
                         "energy_residual_J": self.resid, "rotor_work_J": self.rotor_work},
                        peak_velocities=dict(zip(self.dofs, self.vpeaks.tolist())),
                        envelope=(self.windows.result(speed) if self.windows is not None
                                  and speed is not None else None))
        return CosimResult(run, self.alg.name, self.h, seconds, self.resid, self.rotor_work,
                           self.history, warnings)
