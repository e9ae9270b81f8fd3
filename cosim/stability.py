"""Stability of the co-simulation algorithms: the spectral radius of the one-step map.

Without rotor forcing, one communication step of any algorithm of :mod:`cosim.master`
is a linear map ``s_(n+1) = T(h) s_n`` of everything the two FMUs and the algorithm carry
(platform ``q, v`` and projected velocity, soil states ``x`` and held inputs, the
algorithm's memory).  :func:`one_step_matrix` builds ``T(h)`` column by column by running
the *same* algorithm code as the master on the numpy steppers the FMUs wrap
(:mod:`cosim.master.stepper_sides`), so the
analysis and the co-simulation cannot drift apart.  The co-simulation is stable iff the
spectral radius ``rho(T) < 1`` (a coupled system without the rotor decays).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soil_fmu.model import SoilModel
from ssi_kernel.constants import FOREVER, MAX_SUBSTEP
from ssi_kernel.platform import Platform
from ssi_kernel.platform_stepper import PlatformStepper
from ssi_kernel.soil_stepper import SoilStepper
from ssi_kernel.speed import constant

from .master import ALGORITHMS, make_algorithm
from .master.stepper_sides import StepperPlatform, StepperSoil


def _sides(model: SoilModel, platform: Platform, algorithm: str, h: float):
    st = SoilStepper(model.A, model.B, model.C, model.D0, model.D1, h)
    alg = make_algorithm(algorithm, model.n_dofs, h, st.interface_jacobian)
    pl = (platform.unforced() if hasattr(platform, "unforced")  # six DOFs
          else Platform(**{**platform.__dict__, "e_r": 0.0}))
    kw = {}
    if alg.carries_feedthrough:
        kw = {"K_if": model.D0, "C_if": model.D1}
    if alg.platform_coupling == 1:
        kw["SJ"] = st.interface_jacobian
    ps = PlatformStepper(pl, constant(0.0, FOREVER), model.dofs,
                         max_substep=min(MAX_SUBSTEP, h), **kw)
    return alg, StepperSoil(st), StepperPlatform(ps, alg.platform_coupling)


def one_step_matrix(model: SoilModel, platform: Platform, algorithm: str, h: float):
    """The one-step map ``T(h)`` of ``algorithm`` (no rotor forcing).

    Parameters
    ----------
    model : SoilModel
    platform : Platform
    algorithm : str
        One of ``cosim.master.ALGORITHMS``.
    h : float
        Communication step [s].

    Returns
    -------
    ndarray, shape (N, N)
        ``s_(n+1) = T s_n`` for the state ``s`` = platform ``[q, v]``, soil ``[x, q, v]``
        and the algorithm's memory; stable iff its spectral radius is below 1.
    """
    alg, soil, plat = _sides(model, platform, algorithm, h)
    n = model.n_dofs
    ns, npl, nm = len(soil.get_state()), len(plat.get_state()), alg.memory_size
    N = npl + ns + nm
    T = np.zeros((N, N))
    rec = np.zeros(4 * n)
    for i in range(N):
        e = np.zeros(N)
        e[i] = 1.0
        plat.set_state(e[:npl])
        soil.set_state(e[npl:npl + ns])
        if nm:
            alg.set_memory(e[npl + ns:])
        alg.step(soil, plat, plat.outputs()[alg.lay.qv], rec)
        T[:, i] = np.concatenate([plat.get_state(), soil.get_state(), alg.get_memory()])
    return T


def spectral_radius(model: SoilModel, platform: Platform, algorithm: str, h: float) -> float:
    """Spectral radius of ``T(h)`` (:func:`one_step_matrix`); below 1: stable."""
    return float(np.abs(np.linalg.eigvals(one_step_matrix(model, platform, algorithm, h))).max())


@dataclass
class StabilityMap:
    """Spectral radius ``rho[i, j]`` of algorithm i at step ``steps[j]`` [s]."""

    steps: np.ndarray
    algorithms: list[str]
    rho: np.ndarray  # (len(algorithms), len(steps))

    def limit(self, algorithm: str) -> float | None:
        """Largest step of the grid below which every step is stable (None: none stable)."""
        r = self.rho[self.algorithms.index(algorithm)]
        ok = r < 1.0
        if not ok[0]:
            return None
        bad = np.flatnonzero(~ok)
        return float(self.steps[-1] if not bad.size else self.steps[bad[0] - 1])

    def to_csv(self, path) -> None:
        with open(path, "w") as fh:
            fh.write("h," + ",".join(self.algorithms) + "\n")
            for j, h in enumerate(self.steps):
                fh.write(f"{h:.6g}," + ",".join(f"{self.rho[i, j]:.8g}"
                                                 for i in range(len(self.algorithms))) + "\n")


def stability_map(model: SoilModel, platform: Platform, algorithms=ALGORITHMS,
                  steps=None) -> StabilityMap:
    """Spectral radius of each algorithm over the steps.

    Parameters
    ----------
    model : SoilModel
    platform : Platform
    algorithms : sequence of str
    steps : array_like, optional
        Steps [s]; default 25 log-spaced from 0.1 ms to 20 ms.

    Returns
    -------
    StabilityMap
    """
    steps = np.geomspace(1e-4, 2e-2, 25) if steps is None else np.asarray(steps, float)
    rho = np.array([[spectral_radius(model, platform, a, h) for h in steps]
                    for a in algorithms])
    return StabilityMap(steps, list(algorithms), rho)


def plot_stability(maps: dict, path) -> None:
    """Per case: the spectral radius rho(h) of every algorithm (log-log, the line rho = 1),
    and below it the stability margin 1 - rho where rho < 1 (the stable algorithms lie
    close to rho = 1, where the first panel cannot tell them apart)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(maps), figsize=(5.4 * len(maps), 7.2), squeeze=False,
                             sharex="col")
    styles = ("o-", "s--", "^:", "v-.", "D-", "x--")
    for j, (case, sm) in enumerate(maps.items()):
        top, bottom = axes[0, j], axes[1, j]
        for i, a in enumerate(sm.algorithms):
            kw = {"ms": 4 + (i % 3), "mfc": "none", "lw": 1.0, "label": a}
            top.loglog(sm.steps * 1e3, np.maximum(sm.rho[i], 1e-3), styles[i % 6], **kw)
            margin = np.where(sm.rho[i] < 1.0, 1.0 - sm.rho[i], np.nan)
            if np.any(np.isfinite(margin)):
                bottom.loglog(sm.steps * 1e3, margin, styles[i % 6], **kw)
        top.axhline(1.0, color="k", lw=0.8)
        top.set_ylim(bottom=0.5 * min(1.0, float(sm.rho.min())))
        top.set(ylabel="spectral radius rho of the step map", title=f"{case} (rho < 1: stable)")
        bottom.set(xlabel="communication step h [ms]", ylabel="stability margin 1 - rho")
        for ax in (top, bottom):
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def critical_step(model: SoilModel, platform: Platform, algorithm: str = "jacobi",
                  h_min: float = 1e-6, h_max: float = 0.1, tol: float = 0.01) -> float:
    """The largest step ``h_c`` [s] below which ``algorithm`` is stable from ``h_min`` up:
    the first crossing of ``rho(T(h)) = 1``, bracketed on a log grid and bisected to a
    relative width ``tol``.  ``h_max`` if it is stable up to there; 0 if not even at
    ``h_min``."""
    def stable(h):
        return spectral_radius(model, platform, algorithm, h) < 1.0

    if not stable(h_min):
        return 0.0
    grid = np.geomspace(h_min, h_max, 21)
    lo = h_min
    for h in grid[1:]:
        if not stable(h):
            hi = h
            break
        lo = h
    else:
        return float(h_max)
    while hi / lo > 1 + tol:
        mid = np.sqrt(lo * hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return float(lo)


def plain_importer_step(model: SoilModel, platform: Platform, margin: float = 0.8) -> float:
    """The step [s] for plain importers (Jacobi with zero-order hold in the order of calls
    of fmpy's ``simulate_ssp`` and libcosim, ``jacobi-importer``): the largest of
    1, 2, 2.5, 4, 5 x 10^k at most ``margin`` times its :func:`critical_step`, so that runs of
    whole seconds take whole numbers of steps.  0 if it is never stable."""
    h_c = critical_step(model, platform, "jacobi-importer")
    if h_c <= 0:
        return 0.0
    target = margin * h_c
    k = int(np.floor(np.log10(target)))
    best = 0.0
    for e in (k - 1, k):
        for m in (1.0, 2.0, 2.5, 4.0, 5.0):
            h = m * 10.0 ** e
            if h <= target * (1 + 1e-12) and h > best:
                best = h
    return float(best)
