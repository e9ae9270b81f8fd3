"""Accuracy of a co-simulation scheme at a step: its steady unbalance response, exactly.

At constant rotor speed ``Omega`` one communication step of any algorithm of
:mod:`cosim.master` is an affine map of everything the two FMUs and the algorithm carry::

    s_(k+1) = T(h) s_k + Re(g e^(i Omega k h)),

``T`` the one-step matrix of :mod:`cosim.stability` and ``g`` the step's response to the
rotor force from rest (the rotor angle is ``Omega t``; one step from ``t = 0`` gives
``Re g``, one from ``t = pi / (2 Omega)`` gives ``-Im g``).  Both come from running the
*same* algorithm code as the master on the numpy steppers the FMUs wrap.  The periodic
steady state is ``s_k = Re(S e^(i Omega k h))`` with

    S = (e^(i Omega h) I - T)^-1 g,

so the platform's motion at the communication points is ``Re(S_q e^(i Omega t_k))``, to
be compared with the continuous system's ``Re(q^ e^(i Omega t))``,
``(K(i Omega) - Omega^2 J) q^ = F^(Omega)`` (:func:`cosim.spectra.steady_state_from_model`).

The run-up of the paper (``beta = 1 rad/s^2``) passes its resonances slowly, so its peaks
are those of the steady amplitude curves ``|S_q(Omega)|`` and ``|q^(Omega)|``: the relative
difference of their peaks is the scheme's error on the run-up's peaks (checked against
whole run-ups in ``tests/test_accuracy.py`` and ``bench/hosts.py``).  It sets the step
written into the FMUs and the SSP (:func:`accurate_step`): the largest round step at which
the plain importers' schemes (:data:`PLAIN_SCHEMES`) keep every peak within ``tol`` (1 %) of
the exact one -- stability alone is not enough (at the stability-based step the importers
are 7-11 % off).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from soil_fmu.model import SoilModel
from soil_fmu.response import model_resonances, refined_peak
from ssi_kernel.constants import FOREVER, MAX_SUBSTEP
from ssi_kernel.platform import Platform
from ssi_kernel.platform_stepper import PlatformStepper
from ssi_kernel.soil_stepper import SoilStepper
from ssi_kernel.speed import SpeedProfile, constant

from .grid import round_steps
from .master import make_algorithm
from .master.stepper_sides import StepperPlatform, StepperSoil
from .spectra import steady_state_from_model
from .stability import one_step_matrix, plain_importer_step

#: the peaks of a run-up's steady amplitude curves are to be within this of the exact ones
PEAK_TOL = 0.01
#: points of the speed grid (plus the coupled modes' frequencies), refined at the peaks
GRID = 400
#: the largest condition number of the one-step map's eigenvectors for which the steady
#: response is taken in them (:func:`peak_errors`)
EIGEN_CONDITION = 1e8


def _forced_sides(model: SoilModel, platform: Platform, algorithm: str, h: float,
                  omega: float):
    st = SoilStepper(model.A, model.B, model.C, model.D0, model.D1, h)
    alg = make_algorithm(algorithm, model.n_dofs, h, st.interface_jacobian)
    kw = {}
    if alg.carries_feedthrough:
        kw = {"K_if": model.D0, "C_if": model.D1}
    if alg.platform_coupling == 1:
        kw["SJ"] = st.interface_jacobian
    ps = PlatformStepper(platform, constant(omega, FOREVER), model.dofs,
                         max_substep=min(MAX_SUBSTEP, h), **kw)
    return alg, StepperSoil(st), StepperPlatform(ps, alg.platform_coupling)


class _Forcing:
    """The sides of one step size, reused for every speed (the steppers' maps depend on
    the step only; the algorithm is made anew, so no memory carries over)."""

    def __init__(self, model, platform, algorithm, h):
        self.model, self.algorithm, self.h = model, algorithm, h
        alg, self.soil, self.plat = _forced_sides(model, platform, algorithm, h, 1.0)
        self.SJ = self.soil.st.interface_jacobian

    def vector(self, omega: float) -> np.ndarray:
        """The complex ``g`` of ``s_(k+1) = T s_k + Re(g e^(i Omega k h))`` (module
        docstring), shape (N,) in the layout of :func:`cosim.stability.one_step_matrix`."""
        n = self.model.n_dofs
        soil, plat = self.soil, self.plat
        plat.st.profile = constant(omega, FOREVER)
        out = []
        for t0 in (0.0, 0.5 * math.pi / omega):
            alg = make_algorithm(self.algorithm, n, self.h, self.SJ)
            soil.set_state(np.zeros(len(soil.get_state())))
            soil.inp = np.zeros(4 * n)
            plat.set_state(np.zeros(2 * n))
            plat.st.d = np.zeros_like(plat.st.d)
            plat.st.t = t0
            plat.st.end_force = plat.st._start = (None, None, None)
            plat.inp = np.zeros_like(plat.inp)
            if alg.memory_size:
                alg.set_memory(np.zeros(alg.memory_size))
            alg.step(soil, plat, plat.outputs()[alg.lay.qv], np.zeros(4 * n))
            out.append(np.concatenate([plat.get_state(), soil.get_state(), alg.get_memory()]))
        return out[0] - 1j * out[1]


def forcing_vector(model: SoilModel, platform: Platform, algorithm: str, h: float,
                   omega: float) -> np.ndarray:
    """The complex ``g`` of ``s_(k+1) = T s_k + Re(g e^(i Omega k h))`` (module docstring),
    shape (N,) in the layout of :func:`cosim.stability.one_step_matrix`."""
    return _Forcing(model, platform, algorithm, h).vector(omega)


def _steady_response(T: np.ndarray, h: float, n: int):
    """``(w, g) -> S[:n]``, ``S = (e^(i w h) I - T)^-1 g`` (module docstring): in ``T``'s
    eigenvectors, O(N^2) per speed, while they are well conditioned
    (:data:`EIGEN_CONDITION`: their round-off cond(V) eps stays below 1e-7 of the 1 % the
    peaks are held to); else a solve per speed."""
    lam, V = np.linalg.eig(T)
    with np.errstate(all="ignore"):
        cond = float(np.linalg.cond(V))
    if np.isfinite(cond) and cond <= EIGEN_CONDITION:
        Vq, Vinv = V[:n], np.linalg.inv(V)
        return lambda w, g: Vq @ ((Vinv @ g) / (np.exp(1j * w * h) - lam))
    eye = np.eye(T.shape[0])
    return lambda w, g: np.linalg.solve(np.exp(1j * w * h) * eye - T, g)[:n]


def scheme_amplitudes(model: SoilModel, platform: Platform, algorithm: str, h: float,
                      omega) -> np.ndarray:
    """Complex steady amplitudes ``S_q`` [m] of the platform's DOFs at the communication
    points, for the rotor speeds ``omega`` [rad/s], shape (len(omega), n)."""
    response = _steady_response(one_step_matrix(model, platform, algorithm, h), h,
                                model.n_dofs)
    forcing = _Forcing(model, platform, algorithm, h)
    return np.array([response(w, forcing.vector(float(w)))
                     for w in np.atleast_1d(np.asarray(omega, float))])


@dataclass
class PeakErrors:
    """Per DOF: the exact steady peak [m] at ``omega`` [rad/s], the scheme's peak and the
    relative difference (``error``), at the step ``h`` [s]."""

    h: float
    dofs: list
    exact: np.ndarray
    omega: np.ndarray
    scheme: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """Relative peak errors; 0 for a DOF the rotor does not load (its exact peak
        below 1e-12 of the largest: a six-DOF platform whose rotor leaves DOFs at rest)."""
        loaded = self.exact > 1e-12 * float(np.max(self.exact, initial=0.0))
        return np.where(loaded, np.abs(self.scheme - self.exact)
                        / np.where(loaded, self.exact, 1.0), 0.0)

    @property
    def worst(self) -> float:
        return float(self.error.max())


def speed_range(profile: SpeedProfile) -> tuple[float, float]:
    """The speeds [rad/s] a profile passes, ``(lowest, highest)`` (the lowest at least 1 %
    of the highest: the unbalance force vanishes as ``Omega^2``)."""
    top = float(np.max(profile.omega))
    return max(float(np.min(profile.omega)), 0.01 * top), top


#: the local maxima refined for the peak: those of at least this share of the largest
#: sample (the grid with the model's resonances added resolves a maximum's height to far
#: better than this; a six-DOF model's many small wiggles cost minutes otherwise)
REFINE_FLOOR = 0.5


@dataclass
class ExactPeaks:
    """The continuous system's steady peaks over a profile's speeds, which every step and
    scheme is held against (:func:`exact_peaks`): the speed ``grid`` [rad/s], the
    amplitudes on it ``amp`` (len(grid), n) [m], and per DOF the refined ``peak`` [m] at
    ``omega`` [rad/s]."""

    grid: np.ndarray
    amp: np.ndarray
    peak: np.ndarray
    omega: np.ndarray

    @property
    def at_rest(self) -> np.ndarray:
        """Per DOF: the rotor leaves it at rest (its amplitude below 1e-12 of the largest;
        its error counts 0, :attr:`PeakErrors.error`), so its round-off wiggles are not
        refined."""
        return self.amp.max(axis=0) <= 1e-12 * float(self.amp.max(initial=0.0))


def exact_peaks(model: SoilModel, platform: Platform, profile: SpeedProfile) -> ExactPeaks:
    """:class:`ExactPeaks` over :func:`speed_range` (:data:`GRID` points and the model's
    resonances, every local maximum of at least :data:`REFINE_FLOOR` of the largest
    refined; a DOF the rotor leaves at rest is not refined)."""
    lo, hi = speed_range(profile)
    hints = [w for w in model_resonances(model, platform) if lo <= w <= hi]
    grid = np.unique(np.concatenate([np.linspace(lo, hi, GRID), hints]))
    amp = steady_state_from_model(model, platform, grid)
    out = ExactPeaks(grid, amp, amp.max(axis=0), grid[np.argmax(amp, axis=0)])
    for i in np.flatnonzero(~out.at_rest):
        out.peak[i], out.omega[i] = refined_peak(lambda w, i=i: steady_state_from_model(
            model, platform, np.array([w]))[0, i], grid, amp[:, i], REFINE_FLOOR)
    return out


def peak_errors(model: SoilModel, platform: Platform, profile: SpeedProfile, h: float,
                algorithm: str = "jacobi-importer", exact: ExactPeaks | None = None
                ) -> PeakErrors:
    """The scheme's steady peaks against the exact ones over the profile's speeds
    (:func:`speed_range`), refined at every local maximum of at least
    :data:`REFINE_FLOOR` of the largest (module docstring); ``exact`` (from
    :func:`exact_peaks` of the same model, platform and profile) saves computing them
    again for another step or scheme."""
    exact = exact_peaks(model, platform, profile) if exact is None else exact
    grid = exact.grid
    n = model.n_dofs
    response = _steady_response(one_step_matrix(model, platform, algorithm, h), h, n)
    forcing = _Forcing(model, platform, algorithm, h)

    def scheme(w):
        return np.abs(response(w, forcing.vector(float(w))))

    scheme_amp = np.array([scheme(w) for w in grid])
    sc = scheme_amp.max(axis=0)
    for i in np.flatnonzero(~exact.at_rest):
        sc[i] = refined_peak(lambda w, i=i: scheme(w)[i], grid, scheme_amp[:, i],
                             REFINE_FLOOR)[0]
    return PeakErrors(h, list(model.dofs), exact.peak, exact.omega, sc)


@dataclass
class DeclaredStep:
    """The step for plain importers: ``h`` [s] (accurate and stable), ``h_stable`` [s]
    (stable only, the former choice), the peak errors at each (``errors``,
    ``stable_errors``) and ``tol``."""

    h: float
    h_stable: float
    errors: PeakErrors | None
    tol: float
    stable_errors: PeakErrors | None = None


#: the plain importers' orders of calls: fmpy's simulate_ssp and libcosim pass on the soil
#: force after the soil's own step (``jacobi-importer``); OMSimulator's fixed-step master
#: propagates outputs along the dependency graph after all steps, so the platform gets the
#: force for its new motion (``jacobi``).  The declared step serves both.
PLAIN_SCHEMES = ("jacobi-importer", "jacobi")


def worst_peak_errors(model: SoilModel, platform: Platform, profile: SpeedProfile, h: float,
                      algorithms=PLAIN_SCHEMES, exact: ExactPeaks | None = None) -> PeakErrors:
    """:func:`peak_errors` of each scheme, the worst per DOF (``scheme`` its peak)."""
    exact = exact_peaks(model, platform, profile) if exact is None else exact
    per = [peak_errors(model, platform, profile, h, a, exact) for a in algorithms]
    worst = np.argmax(np.array([p.error for p in per]), axis=0)
    first = per[0]
    return PeakErrors(h, first.dofs, first.exact, first.omega,
                      np.array([per[k].scheme[i] for i, k in enumerate(worst)]))


def accurate_step(model: SoilModel, platform: Platform, profile: SpeedProfile,
                  algorithms=PLAIN_SCHEMES, tol: float = PEAK_TOL,
                  h_min: float = 1e-6) -> DeclaredStep:
    """The largest round step (:func:`round_steps`) at most the stability-based one
    (:func:`cosim.stability.plain_importer_step`) at which each of ``algorithms`` keeps every
    steady peak over the profile's speeds within ``tol`` of the exact one.  ``h = 0`` when
    none down to ``h_min`` does (or the scheme is never stable)."""
    h_stable = plain_importer_step(model, platform)
    if h_stable <= 0:
        return DeclaredStep(0.0, 0.0, None, tol)
    steps = round_steps(h_stable, h_min)
    known = {}
    exact = exact_peaks(model, platform, profile)  # the same for every step and scheme

    def errors(i):
        if i not in known:
            known[i] = worst_peak_errors(model, platform, profile, steps[i], algorithms,
                                         exact)
        return known[i]

    # the scheme is first order (error ~ h): start at the step that predicts, then walk
    first = errors(0)
    if first.worst <= tol:
        return DeclaredStep(steps[0], h_stable, first, tol, first)
    guess = steps[0] * tol / first.worst
    i = next((k for k, h in enumerate(steps) if h <= guess), len(steps) - 1)
    while i > 1 and errors(i - 1).worst <= tol:  # a larger step is fine as well
        i -= 1
    while i < len(steps) and errors(i).worst > tol:  # too large: smaller ones
        i += 1
    if i == len(steps):
        return DeclaredStep(0.0, h_stable, errors(len(steps) - 1), tol, first)
    return DeclaredStep(steps[i], h_stable, errors(i), tol, first)
