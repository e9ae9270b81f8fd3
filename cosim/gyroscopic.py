"""The exact recursion of a run-up with a spinning rotor: the step as a function of speed.

A rotor with a polar inertia ``J_p > 0`` adds its gyroscopic matrix ``G(omega)`` to the
coupled system's damping, so ``Ac(omega) = A0 + omega A1`` changes with the rotor speed.
The monolithic solver holds ``G`` at each block's mid speed over blocks in which the
speed changes by at most :data:`~ssi_kernel.constants.GYRO_DOMEGA` (the midpoint rule;
:func:`gyroscopic_block`), which takes thousands of blocks in a run-up (5,000 in the
paper's 250 s).  Decomposing each block's system costs milliseconds; instead

* the exact Hermite step ``(Phi(omega), H(omega))`` (:func:`cosim.discrete.hermite_step`)
  is an entire function of ``omega``, and over the run's speeds it is a polynomial of low
  degree to round-off (``omega A1 h`` is a small perturbation of ``A0 h``).
  :class:`SpeedInterpolant` takes it at Chebyshev nodes (6, 8, 12, ... up to
  :data:`NODES`) until the interpolant, checked against the exact step between the
  nodes, agrees to :data:`INTERPOLATION_TOL`; each block's step is then a sum of a few
  matrices;
* each block is stepped by the direct real recursion
  ``z_(k+1) = Phi z_k + H [f_k; f'_k; f_(k+1); f'_(k+1)]`` (:class:`GyroscopicRecursion`),
  one matrix-vector product per step.

So the spinning run-up costs about what the resting one does, and it is the same
midpoint rule as before: the blocks, their mid speeds and their error against a
converged solution are unchanged.
"""

from __future__ import annotations

import numpy as np

from soil_fmu.model import SoilModel
from ssi_kernel.constants import GYRO_DOMEGA
from ssi_kernel.speed import SpeedProfile

from .coupled import build_coupled
from .discrete import hermite_step
from .grid import SimulationError

#: the interpolant's largest difference from the exact step between the nodes, relative
#: to the step's largest entry (round-off of the exponential is about 1e-15 of it)
INTERPOLATION_TOL = 1e-12
#: the Chebyshev node counts tried in turn; beyond, every block's step is computed exactly
NODES = (6, 8, 12, 16, 24, 32, 48, 64)
#: speeds at which the coupled system's stability is checked, across the run's range
STABILITY_SPEEDS = 9
#: steps per group of the recursion, and blocks per call of the interpolant
#: (:meth:`GyroscopicRecursion.advance`: 8 blocks' steps of a 70-state system fit in
#: the cache)
LIFT = 10
GROUP = 8


def gyroscopic_block(profile: SpeedProfile, step: float) -> int:
    """Steps per block of the frozen gyroscopic matrix: the speed changes by at most
    :data:`~ssi_kernel.constants.GYRO_DOMEGA` over a block at the profile's largest
    acceleration (blocks of 50 ms at the paper's 1 rad/s^2), never shorter than one step
    nor longer than 0.1 s.  The midpoint rule's error falls with the block's square: at
    20 rad/s^2 on the fully coupled test soil, blocks of 0.4 / 0.2 / 0.1 / 0.05 rad/s leave
    1.4e-5, 9.2e-7, 1.6e-7, 4.5e-8 of the peaks against ``solve_ivp`` (the Hermite
    forcing's floor there 3.4e-8; tests/test_monolithic_six_dof.py)."""
    t, w = np.asarray(profile.t, float), np.asarray(profile.omega, float)
    beta = float(np.abs(np.diff(w) / np.diff(t)).max()) if len(t) > 1 else 0.0
    seconds = min(0.1, GYRO_DOMEGA / beta) if beta > 0 else 0.1
    return max(1, int(seconds / step + 1e-9))


def varying_gyroscopic(profile: SpeedProfile, platform) -> bool:
    """True when the gyroscopic matrix changes during the run (``J_p > 0`` and the speed
    not constant); ``platform`` scaled (``gyroscopic_inertia``) or not (``rotor``), planar
    (never)."""
    jp = getattr(platform, "gyroscopic_inertia", None)
    if jp is None:
        jp = getattr(getattr(platform, "rotor", None), "polar_inertia", 0.0)
    return jp > 0 and np.ptp(np.asarray(profile.omega, float)) > 0


class SpeedInterpolant:
    """``(Phi(omega), H(omega))``, the exact step of the coupled system at the rotor speed
    ``omega`` [rad/s], and ``Phi(omega)^lift``, as a Chebyshev interpolant over
    ``[w_lo, w_hi]`` (module docstring).

    Parameters
    ----------
    model : SoilModel
    platform : ssi_kernel.rigid_platform.ScaledPlatform
        With a spinning rotor (``J_p > 0``).
    h : float
        Step [s].
    w_lo, w_hi : float
        The speeds [rad/s] the run asks for.

    Attributes
    ----------
    nodes : int
        Chebyshev nodes used (0: none converged, every call computes the exact step).
    error : float
        The interpolant's largest difference from the exact step at the check speeds,
        relative to the step's largest entry.
    """

    def __init__(self, model: SoilModel, platform, h: float, w_lo: float, w_hi: float,
                 lift: int = LIFT):
        self.model, self.platform, self.h, self.lift = model, platform, h, lift
        self.lo, self.hi = float(w_lo), float(max(w_hi, w_lo + 1e-9))
        self.nodes, self.error, self.coef = 0, float("nan"), None
        for n in NODES:
            x = np.cos(np.pi * (np.arange(n) + 0.5) / n)  # Chebyshev points of the 1st kind
            vals = np.stack([self.exact(self._speed(xi)) for xi in x])  # (n, N, N + 4 m)
            k = np.arange(n)[:, None]
            T = np.cos(k * np.arccos(x)[None, :])  # T_k(x_j), (n, n)
            coef = (2.0 / n) * np.tensordot(T, vals, axes=(1, 0))
            coef[0] *= 0.5
            # check between the nodes, where an interpolant is worst: the midpoints of
            # the outermost and the central node gaps
            xs = np.array([0.5 * (x[0] + x[1]), 0.5 * (x[n // 2 - 1] + x[n // 2]),
                           0.5 * (x[-2] + x[-1])])
            scale = np.abs(vals).max()
            err = max(float(np.abs(self._evaluate(coef, xi) - self.exact(self._speed(xi)))
                            .max()) for xi in xs) / scale
            if err <= INTERPOLATION_TOL:
                self.nodes, self.error, self.coef = n, err, coef
                return

    def _speed(self, x: float) -> float:
        return 0.5 * (self.lo + self.hi) + 0.5 * (self.hi - self.lo) * x

    @staticmethod
    def _evaluate(coef: np.ndarray, x) -> np.ndarray:
        """The interpolant at ``x`` in [-1, 1] (a scalar, or an array: stacked)."""
        x = np.clip(np.asarray(x, float), -1.0, 1.0)
        T = np.cos(np.arccos(x)[..., None] * np.arange(len(coef)))  # (..., K)
        return np.tensordot(T, coef, axes=(-1, 0))

    def exact(self, w: float) -> np.ndarray:
        """``[Phi | Phi^lift | H]`` at ``w`` [rad/s] from the exponential, shape
        (N, 2 N + 4 n)."""
        sys = build_coupled(self.model, self.platform, float(w))
        Phi, H = hermite_step(sys.Ac, sys.Bc, self.h)
        return np.hstack([Phi, np.linalg.matrix_power(Phi, self.lift), H])

    def __call__(self, w) -> np.ndarray:
        """``[Phi | Phi^lift | H]`` at ``w`` [rad/s], shape (N, 2 N + 4 n); for an array
        of speeds, stacked: shape (len(w), N, 2 N + 4 n)."""
        w = np.asarray(w, float)
        if self.coef is None:
            return (np.stack([self.exact(wi) for wi in w]) if w.ndim else self.exact(w))
        return self._evaluate(self.coef, (2.0 * w - self.lo - self.hi) / (self.hi - self.lo))


class GyroscopicRecursion:
    """The run-up's recursion with the gyroscopic matrix at each block's mid speed
    (module docstring), on the physical state; the interface of
    :class:`cosim.discrete.ModalPropagator` (``advance``, ``outputs``, ``state``) with real
    states.

    Parameters
    ----------
    model : SoilModel
    platform : ssi_kernel.rigid_platform.ScaledPlatform
    profile : SpeedProfile
    h : float
        Step [s].
    nsteps : int
        Steps of the run.

    Raises
    ------
    SimulationError
        The coupled system is unstable at one of the run's speeds (checked at
        :data:`STABILITY_SPEEDS` speeds across its range).
    """

    kind = "direct real, gyroscopic blocks"

    def __init__(self, model: SoilModel, platform, profile: SpeedProfile, h: float,
                 nsteps: int):
        self.block, self.h = gyroscopic_block(profile, h), h
        starts = np.arange(0, nsteps, self.block)
        ends = np.minimum(starts + self.block, nsteps)
        self.mid_speeds = np.asarray(profile.speed(0.5 * (starts + ends) * h), float)
        lo, hi = float(self.mid_speeds.min()), float(self.mid_speeds.max())
        for w in np.linspace(lo, hi, STABILITY_SPEEDS):
            lam = build_coupled(model, platform, float(w)).eigenvalues()
            if lam.real.max() >= 0:
                raise SimulationError(
                    f"the coupled system is unstable at the rotor speed {w:.4g} rad/s "
                    "(gyroscopic terms): an eigenvalue with Re >= 0; the soil model is "
                    "probably not passive")
        # steps per group: LIFT, or half a block for blocks shorter than two groups
        self.lift = LIFT if self.block >= 2 * LIFT else max(1, self.block // 2)
        self.steps = SpeedInterpolant(model, platform, h, lo, hi, self.lift)
        N = 2 * model.n_dofs + model.n_states
        self.N = N
        self.z = np.zeros(N)
        self.k = 0  # steps taken

    def advance(self, FsT: np.ndarray) -> np.ndarray:
        """The states after each of the next ``m`` steps, shape (N, m).

        The blocks go :data:`GROUP` at a time (their steps from the interpolant in one
        call), and within each block the steps in groups of :data:`LIFT`: the groups'
        starts by ``z_(k+L) = Phi^L z_k + y_L`` with ``y_1 = c_k``,
        ``y_(j+1) = Phi y_j + c_(k+j)`` (``c_k = H [f_k; f'_k; f_(k+1); f'_(k+1)]``),
        then the steps of all groups of all blocks at once from their starts: the
        arithmetic of one step at a time (twice), in a few Python steps per block."""
        m = FsT.shape[1]
        Zt = np.empty((m, self.N))  # the states as rows: every block's write is contiguous
        # the blocks met, as (block, first column, end column), in runs of equal length
        segs, j = [], 0
        while j < m:
            b = (self.k + j) // self.block
            j1 = min(m, (b + 1) * self.block - self.k)
            segs.append((b, j, j1))
            j = j1
        i = 0
        while i < len(segs):
            mb = segs[i][2] - segs[i][1]
            e = i + 1
            while e < len(segs) and e - i < GROUP and segs[e][2] - segs[e][1] == mb:
                e += 1
            self._advance_blocks(segs[i:e], mb, FsT, Zt)
            i = e
        self.k += m
        return Zt.T

    def _advance_blocks(self, run, mb: int, FsT: np.ndarray, Zt: np.ndarray) -> None:
        """Blocks ``run`` of ``mb`` steps each (consecutive), their states into the rows
        of ``Zt``, in the row form ``z_(k+1)^T = z_k^T Phi^T + c_k^T``."""
        N, G, L = self.N, len(run), self.lift
        S = self.steps(self.mid_speeds[[b for b, _, _ in run]])  # (G, N, 2N + 4n)
        # contiguous: numpy's stacked matmul calls BLAS only on contiguous matrices
        Phi = np.ascontiguousarray(S[:, :, :N])
        PhiT = np.ascontiguousarray(Phi.transpose(0, 2, 1))
        PhiL = np.ascontiguousarray(S[:, :, N:2 * N])
        HT = np.ascontiguousarray(S[:, :, 2 * N:].transpose(0, 2, 1))  # (G, 4n, N)
        j0, j1 = run[0][1], run[-1][2]
        Ct = np.ascontiguousarray(FsT[:, j0:j1].T).reshape(G, mb, -1) @ HT  # (G, mb, N)
        g = mb // L if L >= 2 and mb == self.block else 0  # else one step at a time
        first = j0 + mb * np.arange(G)  # each block's first row in Zt
        z = self.z
        if g:
            Cg = np.ascontiguousarray(Ct[:, :g * L].reshape(G, g, L, N).transpose(2, 0, 1, 3))
            y = Cg[0]  # y_1 of every group of every block, then y_2 .. y_L: (G, g, N)
            for i in range(1, L):
                y = y @ PhiT + Cg[i]
            starts = np.empty((G, g, N))
        for bi in range(G):  # the one sequential part: the groups' starts
            if g:
                PL, yb, sb = PhiL[bi], y[bi], starts[bi]
                for gi in range(g):
                    sb[gi] = z
                    z = PL @ z + yb[gi]
            P1, cb = Phi[bi], Ct[bi]
            for t in range(g * L, mb):
                z = P1 @ z + cb[t]
                Zt[first[bi] + t] = z
        if g:
            x = starts
            rows = first[:, None] + L * np.arange(g)[None, :]  # (G, g): the groups' starts
            for i in range(L):
                x = x @ PhiT + Cg[i]
                Zt[rows + i] = x
        self.z = z

    def outputs(self, Rz: np.ndarray):
        """``(Rz, None)``: the states are physical and real."""
        return np.ascontiguousarray(Rz), None

    def state(self) -> np.ndarray:
        return self.z.copy()

    def set_state(self, z) -> None:
        self.z = np.asarray(z, float).copy()

    def facts(self) -> dict:
        """For the run's metadata: the blocks and the interpolant."""
        return {"gyroscopic_blocks": {"seconds": self.block * self.h,
                                      "count": len(self.mid_speeds)},
                "gyroscopic_interpolant": {"nodes": self.steps.nodes,
                                           "error": self.steps.error},
                "integrator": self.kind}
