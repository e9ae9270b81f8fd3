"""The interface every coupling algorithm implements."""

from __future__ import annotations

import numpy as np

from ..protocols import Layout, PlatformSide, SoilSide


class Algorithm:
    """One coupling algorithm: how both sides advance over one communication step.

    Parameters
    ----------
    n : int
        Number of interface DOFs.
    h : float
        Communication step [s].
    SJ : ndarray, shape (3n, 3n), optional
        The soil's interface matrix (only :class:`~.ecp.ECP` uses it).

    Notes
    -----
    :meth:`step` advances both sides from the platform state ``qv = [q_n, v_n]``, returns
    the platform outputs at ``t_(n+1)`` and fills the row ``rec`` (4n): the soil force at
    ``t_n`` (for the results) and the Taylor coefficients ``(e0, e1, e2)`` at ``t_n`` of
    the force the platform was given over the step, ``e0 + e1 tau + e2 tau^2 / 2``.  With
    the platform's projected velocity ``d`` (its outputs ``pv``) the master computes the
    work the platform did on the soil exactly, and compares it with the soil's own account
    (its output ``work``, or ``work_memory`` for an algorithm that exchanges only the
    memory force): the interface energy residual.
    """

    name = "base"
    platform_coupling = 0  # the platform FMU's 'coupling' parameter
    carries_feedthrough = False  # platform gets K_if = D0, C_if = D1
    needs_rollback = False  # both FMUs must get and set their state
    soil_work = "work"  # the soil's account of the exchanged work: 'work' or 'work_memory'
    memory_size = 0  # values the algorithm carries from step to step (stability analysis)

    def __init__(self, n: int, h: float, SJ=None):
        self.n, self.h = n, h
        self.lay = Layout(n)
        self.SJ = None if SJ is None else np.asarray(SJ, float)

    def step(self, soil: SoilSide, plat: PlatformSide, qv: np.ndarray,
             rec: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def get_memory(self) -> np.ndarray:
        """What the algorithm carries to the next step (``memory_size`` values)."""
        return np.zeros(0)

    def set_memory(self, mem: np.ndarray) -> None:
        """Set what :meth:`get_memory` returns (for the one-step map)."""
