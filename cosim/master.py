"""Co-simulation master: the soil FMU and the rotor-platform FMU coupled with fixed steps.

Algorithms (``ALGORITHMS``), for a step ``h`` from ``t_n`` to ``t_(n+1)``:

``ecp`` (default) -- energy-conserving projection coupling.  The soil FMU reports, at
    ``t_n``, the L2 projection onto quadratics of its force over the coming step for the
    motion held at ``q_n`` (``pf``) and the constant matrix ``SJ`` that adds the effect of
    any velocity quadratic.  The platform FMU takes ``pf`` and ``SJ``, solves its step
    implicitly with the soil force ``pf + SJ d`` where ``d`` is the projection of its own
    velocity, and returns ``d`` (``pv``); the soil then steps with the motion
    ``q_n + int Pi v``.  Both sides are integrated exactly; the force seen by the platform
    and the velocity seen by the soil are projections on the same space, so the work
    exchanged over every step is identical on both sides (zero interface energy residual)
    and with a passive soil model the coupled scheme is stable for any step.  One doStep
    per FMU per step, no rollback.  Error O(h^4); relative peak errors on the paper's
    cases (``bench/cosim_accuracy.py``) at most 6e-7 at h = 1 ms and 1.3e-3 at 5 ms.
``jacobi`` -- both FMUs step in parallel from the values at ``t_n``; the platform holds
    the soil force (zero-order hold); the soil extrapolates the position with the velocity.
``gauss-seidel`` -- the platform steps first with the held soil force, then the soil with
    the platform's new state.
``jacobi-extrapolated`` -- Jacobi with linear extrapolation of the soil force and of the
    velocity (rates from the last two communication points).
``splitting`` -- the soil's instantaneous stiffness and damping ``D0, D1`` (calculated
    parameters of the soil FMU) are carried implicitly by the platform; only the memory
    force ``C x`` is exchanged, extrapolated linearly with its exact rate ``dm``; the soil
    follows the platform's motion by cubic Hermite interpolation.
``iterative`` -- for FMUs without an interface model: first-order hold of force and
    motion over the step, the end force iterated with rollback (get/set FMU state),
    Newton steps on a measured interface Jacobian with Broyden updates; implicit, second
    order, two FMU steps per step for these linear FMUs.

Jacobi and Gauss-Seidel with zero-order hold are what fmpy's ``simulate_ssp`` and libcosim
do; with the stiff direct feedthrough of the soil they are stable only for very small
steps (see :mod:`cosim.stability`).  Divergence (non-finite values, or an interface energy
residual that exceeds half the work done by the rotor) stops the run with a message;
what was written so far stays.

The algorithms are written against two small interfaces (:class:`SoilSide`,
:class:`PlatformSide`), implemented by the FMUs (:class:`FMUSoil`, :class:`FMUPlatform`)
and by the numpy steppers (:class:`StepperSoil`, :class:`StepperPlatform`); the stability
analysis runs the very same algorithm code on the latter.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ssi_kernel.lti import hermite_to_taylor

ALGORITHMS = ("ecp", "jacobi", "gauss-seidel", "jacobi-extrapolated", "splitting", "iterative")
DEFAULT_ALGORITHM = "ecp"


class CosimError(RuntimeError):
    """A co-simulation that cannot run or that diverged."""


# ---------------------------------------------------------------------------- sides
class SoilSide:
    """Inputs ``[q, v, a, j]`` (4n); outputs ``[f, m, dm, pf0, pf1, pf2]`` (6n);
    ``save()`` returns a token that ``restore(token)`` rolls back to (FMU state)."""

    n: int

    def set_inputs(self, u) -> None: ...
    def outputs(self) -> np.ndarray: ...
    def do_step(self, h: float) -> None: ...
    def save(self): ...
    def restore(self, token) -> None: ...


class PlatformSide:
    """Inputs ``[f, df]`` (coupling 0) or ``[pf0, pf1, pf2]`` (coupling 1); outputs
    ``[q, v, fr, pv0, pv1, pv2, omega_r, psi]`` (6n + 2)."""

    n: int

    def set_force(self, u) -> None: ...
    def set_projection(self, e) -> None: ...
    def outputs(self) -> np.ndarray: ...
    def save(self): ...
    def restore(self, token) -> None: ...
    def do_step(self, h: float) -> None: ...


def soil_port_names(dofs):
    return ([d for d in dofs] + [f"v_{d}" for d in dofs] + [f"a_{d}" for d in dofs]
            + [f"j_{d}" for d in dofs])


class FMUSoil(SoilSide):
    def __init__(self, slave, dofs):
        self.slave, self.n = slave, len(dofs)
        self._in = slave.port(soil_port_names(dofs))
        self._out = slave.port([f"{p}_{d}" for p in ("f", "m", "dm", "pf0", "pf1", "pf2")
                                for d in dofs])
        self.set_inputs = self._in.set
        self.outputs = self._out.get
        self.do_step = slave.do_step
        self.save = slave.save
        self.restore = slave.restore


class FMUPlatform(PlatformSide):
    def __init__(self, slave, dofs):
        self.slave, self.n = slave, len(dofs)
        self._force = slave.port([f"{p}_{d}" for p in ("f", "df") for d in dofs])
        self._proj = slave.port([f"{p}_{d}" for p in ("pf0", "pf1", "pf2") for d in dofs])
        self._out = slave.port([f"{p}{d}" for p in ("", "v_", "fr_", "pv0_", "pv1_", "pv2_")
                                for d in dofs] + ["omega_r", "psi"])
        self.set_force = self._force.set
        self.set_projection = self._proj.set
        self.save = slave.save
        self.restore = slave.restore
        self.outputs = self._out.get
        self.do_step = slave.do_step


class StepperSoil(SoilSide):
    """The soil FMU's semantics on :class:`ssi_kernel.soil_stepper.SoilStepper` (for analysis)."""

    def __init__(self, stepper):
        self.st, self.n = stepper, stepper.n
        self.inp = np.zeros(4 * self.n)
        self.eff = np.zeros(2 * self.n)

    def set_inputs(self, u):
        self.inp = np.array(u, dtype=float)
        self.eff = self.inp[:2 * self.n].copy()

    def outputs(self):
        return self.st.outputs(self.eff)

    def do_step(self, h):
        self.eff = self.st.step(h, self.inp)

    def get_state(self):
        """What carries over a step: the state x and the effective q, v (the inputs are
        set anew by every algorithm before the soil steps)."""
        return np.concatenate([self.st.x, self.eff])

    def save(self):
        return (self.st.x.copy(), self.inp.copy(), self.eff.copy())

    def restore(self, token):
        self.st.x, self.inp, self.eff = (a.copy() for a in token)

    def set_state(self, s):
        nx = self.st.nx
        self.st.x = s[:nx].copy()
        self.eff = s[nx:].copy()


class StepperPlatform(PlatformSide):
    """The platform FMU's semantics on :class:`ssi_kernel.platform_stepper.PlatformStepper`."""

    def __init__(self, stepper, coupling: int):
        self.st, self.n, self.coupling = stepper, stepper.n, coupling
        self.inp = np.zeros(5 * self.n)

    def set_force(self, u):
        self.inp[:2 * self.n] = u

    def set_projection(self, e):
        self.inp[2 * self.n:] = e

    def outputs(self):
        st = self.st
        F = np.zeros(self.n) if st.platform.e_r == 0 else st.rotor_force(st.t)
        w, _, psi = st.profile.scalar_state(st.t)
        return np.concatenate([st.q, st.v, F, st.d, [w, psi]])

    def do_step(self, h):
        n = self.n
        self.st.step(h, self.inp[:n], self.inp[n:2 * n], self.coupling, self.inp[2 * n:])

    def get_state(self):
        """What carries over a step: q and v (inputs are set anew every step)."""
        return np.concatenate([self.st.q, self.st.v])

    def save(self):
        st = self.st
        return (st.q.copy(), st.v.copy(), st.d.copy(), st.t, st.end_force, self.inp.copy())

    def restore(self, token):
        st = self.st
        q, v, d, st.t, st.end_force, inp = token
        st.q, st.v, st.d, self.inp = q.copy(), v.copy(), d.copy(), inp.copy()

    def set_state(self, s):
        n = self.n
        self.st.q, self.st.v = s[:n].copy(), s[n:2 * n].copy()


# ---------------------------------------------------------------------------- algorithms
class Algorithm:
    """One coupling algorithm.

    ``step(soil, plat, qv, rec)`` advances both sides by h from the platform state
    ``qv = [q_n, v_n]``, returns the platform outputs at ``t_(n+1)`` and writes into the
    row ``rec`` (length ``5 n``): the soil force at ``t_n``, and for the interface-energy
    bookkeeping the exchanged force the platform assumed at the start (``x0``) and end
    (``xp1``) of the step and the velocities the soil assumed (``vs0``, ``vs1``).  The work
    is then computed with the trapezoidal rule on what each side assumed (platform: its
    force with its own velocities; soil: its own exchanged force, at the start and at the
    next step's start, with its assumed velocities).
    """

    name = "base"
    platform_coupling = 0  # the platform FMU's 'coupling' parameter
    carries_feedthrough = False  # platform gets K_if = D0, C_if = D1
    needs_rollback = False  # both FMUs must get and set their state
    exchanged = 0  # block of the soil outputs that is exchanged: 0 force f, 1 memory C x
    energy_exact = False  # the interface work is the same on both sides by construction

    def __init__(self, n: int, h: float):
        self.n, self.h = n, h

    def step(self, soil: SoilSide, plat: PlatformSide, qv, rec) -> np.ndarray:
        raise NotImplementedError


class ECP(Algorithm):
    name = "ecp"
    platform_coupling = 1
    energy_exact = True  # force and velocity are projections onto the same quadratics

    def step(self, soil, plat, qv, rec):
        n = self.n
        y = soil.outputs()
        plat.set_projection(y[3 * n:])
        plat.do_step(self.h)
        p = plat.outputs()
        soil.set_inputs(np.concatenate([qv[:n], p[3 * n:6 * n]]))
        soil.do_step(self.h)
        rec[:n] = y[:n]
        return p


class Jacobi(Algorithm):
    name = "jacobi"

    def step(self, soil, plat, qv, rec):
        n = self.n
        soil.set_inputs(np.concatenate([qv, np.zeros(2 * n)]))
        f = soil.outputs()[:n]
        plat.set_force(np.concatenate([f, np.zeros(n)]))
        soil.do_step(self.h)
        plat.do_step(self.h)
        # platform: f held; soil: v held (position extrapolated with v)
        rec[:] = np.concatenate([f, f, f, qv[n:], qv[n:]])
        return plat.outputs()


class GaussSeidel(Algorithm):
    name = "gauss-seidel"

    def step(self, soil, plat, qv, rec):
        n, h = self.n, self.h
        soil.set_inputs(np.concatenate([qv, np.zeros(2 * n)]))
        f = soil.outputs()[:n]
        plat.set_force(np.concatenate([f, np.zeros(n)]))
        plat.do_step(h)
        p = plat.outputs()
        q1, v1 = p[:n], p[n:2 * n]
        # the soil follows the new state: the line through q1 with slope v1
        soil.set_inputs(np.concatenate([q1 - h * v1, v1, np.zeros(2 * n)]))
        soil.do_step(h)
        rec[:] = np.concatenate([f, f, f, v1, v1])
        return p


class JacobiExtrapolated(Algorithm):
    name = "jacobi-extrapolated"

    def __init__(self, n, h):
        super().__init__(n, h)
        self.prev = None  # f and v at the previous communication point

    def step(self, soil, plat, qv, rec):
        n, h = self.n, self.h
        v = qv[n:]
        a = np.zeros(n) if self.prev is None else (v - self.prev[1]) / h
        soil.set_inputs(np.concatenate([qv, a, np.zeros(n)]))
        f = soil.outputs()[:n]
        df = np.zeros(n) if self.prev is None else (f - self.prev[0]) / h
        plat.set_force(np.concatenate([f, df]))
        soil.do_step(h)
        plat.do_step(h)
        self.prev = (f, v)
        rec[:] = np.concatenate([f, f, f + h * df, v, v + h * a])
        return plat.outputs()


class Splitting(Algorithm):
    name = "splitting"
    carries_feedthrough = True
    exchanged = 1

    def step(self, soil, plat, qv, rec):
        n, h = self.n, self.h
        y = soil.outputs()  # inputs already at (q_n, v_n): the Hermite end of the last step
        f, m, dm = y[:n], y[n:2 * n], y[2 * n:3 * n]
        plat.set_force(np.concatenate([m, dm]))
        plat.do_step(h)
        p = plat.outputs()
        q1, v1 = p[:n], p[n:2 * n]
        a, j = hermite_to_taylor(qv[:n], qv[n:], q1, v1, h)
        soil.set_inputs(np.concatenate([qv, a, j]))
        soil.do_step(h)  # effective inputs are now (q1, v1)
        # memory part of the work; the spring-dashpot part is exact on the platform side
        rec[:] = np.concatenate([f, m, m + h * dm, qv[n:], v1])
        return p


class Iterative(Algorithm):
    """Implicit first-order-hold coupling by iteration with rollback, for FMUs that offer
    get/set state but no interface model.

    Over the step the platform sees the soil force linear from ``f_n`` to the unknown end
    value ``x``, the soil the motion linear between the platform's positions; the soil's
    force at the end (inputs ``q_(n+1), v_(n+1)``) must equal ``x``.  The map
    ``x -> y(x)`` is evaluated by stepping both FMUs from their saved states; its Jacobian
    ``J`` is measured once by perturbation (``n`` extra evaluations, exact for linear
    FMUs), then every step takes Newton steps ``x += (I - J)^-1 (y - x)`` with Broyden
    updates of ``J`` until ``|y - x| <= tol * max|y|`` (max over the run so far): two
    evaluations per step for these linear FMUs.  Second order in h; stable to a step
    that depends on the soil (``cosim stability``), not for every step like ``ecp``.
    """

    name = "iterative"
    needs_rollback = True

    def __init__(self, n, h, tol: float = 1e-10, max_iter: int = 10):
        super().__init__(n, h)
        self.tol, self.max_iter = tol, max_iter
        self.J = None
        self.prev_f = None
        self.f_scale = 0.0

    def _evaluate(self, soil, plat, tokens, qv, f0, x):
        n, h = self.n, self.h
        s_tok, p_tok = tokens
        plat.restore(p_tok)
        plat.set_force(np.concatenate([f0, (x - f0) / h]))
        plat.do_step(h)
        p = plat.outputs()
        q0, q1, v1 = qv[:n], p[:n], p[n:2 * n]
        soil.restore(s_tok)
        soil.set_inputs(np.concatenate([q0, (q1 - q0) / h, np.zeros(2 * n)]))
        soil.do_step(h)
        soil.set_inputs(np.concatenate([q1, v1, np.zeros(2 * n)]))
        return soil.outputs()[:n], p

    def step(self, soil, plat, qv, rec):
        n, h = self.n, self.h
        soil.set_inputs(np.concatenate([qv, np.zeros(2 * n)]))
        f0 = soil.outputs()[:n]
        tokens = (soil.save(), plat.save())
        x = f0 if self.prev_f is None else 2 * f0 - self.prev_f  # linear predictor
        y, p = self._evaluate(soil, plat, tokens, qv, f0, x)
        if self.J is None:  # the interface Jacobian, by perturbation
            delta = max(1.0, 1e-3 * float(np.abs(np.concatenate([x, y])).max()))
            self.J = np.zeros((n, n))
            for i in range(n):
                e = np.zeros(n)
                e[i] = delta
                yi, _ = self._evaluate(soil, plat, tokens, qv, f0, x + e)
                self.J[:, i] = (yi - y) / delta
        for _ in range(self.max_iter):
            r = y - x
            # relative to the largest interface force so far (the run starts at rest)
            self.f_scale = max(self.f_scale, float(np.linalg.norm(y)))
            if np.linalg.norm(r) <= self.tol * self.f_scale:
                break
            dx = np.linalg.solve(np.eye(n) - self.J, r)
            x_new = x + dx
            y_new, p = self._evaluate(soil, plat, tokens, qv, f0, x_new)
            # Broyden update of J with the secant (x, y) -> (x_new, y_new), skipped when
            # the step is at round-off level (the secant would be noise)
            dd = float(dx @ dx)
            if dd > (1e-12 * max(float(np.linalg.norm(x)), 1.0)) ** 2:
                self.J += np.outer((y_new - y) - self.J @ dx, dx) / dd
            x, y = x_new, y_new
        else:
            raise CosimError(f"the iteration did not converge in {self.max_iter} steps "
                             f"(residual {np.linalg.norm(y - x):.3g} N)")
        self.prev_f = f0
        vq = (p[:n] - qv[:n]) / h
        rec[:] = np.concatenate([f0, f0, x, vq, vq])
        return p


ALGORITHM_CLASSES = {c.name: c for c in (ECP, Jacobi, GaussSeidel, JacobiExtrapolated,
                                         Splitting, Iterative)}


def make_algorithm(name: str, n: int, h: float) -> Algorithm:
    try:
        cls = ALGORITHM_CLASSES[name]
    except KeyError:
        raise CosimError(f"unknown algorithm {name!r}; choose one of {', '.join(ALGORITHMS)}"
                         ) from None
    return cls(n, h)


# ---------------------------------------------------------------------------- run
@dataclass
class CosimResult:
    run: object  # cosim.results.RunResult
    algorithm: str
    step: float
    seconds: float
    energy_residual: float  # J, sum of (platform work - soil work)
    rotor_work: float  # J
    residual_history: list = field(default_factory=list)  # (t, cumulative residual)
    warnings: list = field(default_factory=list)


def platform_parameters(platform, profile) -> dict:
    """Start values of the platform FMU's parameters for a Platform and a profile."""
    from ssi_kernel.speed import SpeedProfile

    par = {k: getattr(platform, k) for k in ("m_r", "J_r", "e_r", "h_r", "m_f", "J_f", "h_f",
                                             "L")}
    if not isinstance(profile, SpeedProfile):
        raise CosimError("profile must be a ssi_kernel.speed.SpeedProfile")
    kind = getattr(profile, "kind", None) or _profile_kind(profile)
    par.update(kind)
    return par


def _profile_kind(profile) -> dict:
    """Map a speed profile onto the platform FMU's profile parameters."""
    t, w = profile.t, profile.omega
    if len(t) == 2 and w[0] == 0.0 and w[1] > 0:
        return {"profile": 0, "beta0": w[1] / t[1], "t_E": t[1]}
    if len(t) == 1:
        return {"profile": 2, "omega0": float(w[0])}
    if len(t) in (2, 3) and w[-1] == 0.0 and w[0] > 0:
        t_hold = t[1] if len(t) == 3 else 0.0
        return {"profile": 1, "omega0": float(w[0]), "beta0": w[0] / (t[-1] - t_hold),
                "t_hold": t_hold}
    raise CosimError("the platform FMU supports run-up, coast-down and constant-speed "
                     f"profiles; '{profile.describe()}' is none of these")


def simulate_cosim(soil_fmu: Path, rotor_fmu: Path, platform, profile, step: float, *,
                   algorithm: str = DEFAULT_ALGORITHM, output_step: float | None = None,
                   writer=None, progress: bool = False,
                   divergence_ratio: float = 0.5) -> CosimResult:
    """Run the co-simulation of the two FMUs over ``profile.t_end`` with step ``step``."""
    from .fmi import Slave
    from .monolithic import check_step
    from .results import RunResult

    nsteps = check_step(step, profile.t_end)
    every = 1 if output_step is None else round(output_step / step)
    if every < 1 or abs(every * step - (output_step or step)) > 1e-9 * step:
        raise CosimError(f"output step {output_step!r} s must be a positive multiple of the "
                         f"step {step:g} s")
    if algorithm not in ALGORITHMS:
        raise CosimError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}")
    soil = Slave(soil_fmu, "soil")
    plat = None
    try:
        plat = Slave(rotor_fmu, "platform")
        sdofs = [d for d in ("w", "u", "phiL") if soil.has(d)]
        pdofs = [d for d in ("w", "u", "phiL") if plat.has(d)]
        if sdofs != pdofs:
            raise CosimError(f"the soil FMU has DOFs {sdofs} but the platform FMU {pdofs}")
        dofs = sdofs
        n = len(dofs)
        soil.initialize(0.0, {"interface_step": step})
        D0 = soil.get([f"D0[{i + 1},{j + 1}]" for i in range(n) for j in range(n)]).reshape(n, n)
        D1 = soil.get([f"D1[{i + 1},{j + 1}]" for i in range(n) for j in range(n)]).reshape(n, n)
        SJ = soil.get([f"SJ[{i + 1},{j + 1}]" for i in range(3 * n)
                       for j in range(3 * n)]).reshape(3 * n, 3 * n)
        alg = make_algorithm(algorithm, n, step)
        if alg.needs_rollback:
            for sl in (soil, plat):
                if not sl.md.coSimulation.canGetAndSetFMUstate:
                    raise CosimError(f"algorithm {algorithm!r} rolls the FMUs back, but "
                                     f"{sl.path.name} cannot get and set its state "
                                     f"(canGetAndSetFMUstate); use --algorithm ecp")
        par = platform_parameters(platform, profile)
        par["coupling"] = alg.platform_coupling
        par["max_substep"] = min(1e-3, step)
        if alg.carries_feedthrough:
            par.update({f"K_if[{i + 1},{j + 1}]": D0[i, j] for i in range(n) for j in range(n)})
            par.update({f"C_if[{i + 1},{j + 1}]": D1[i, j] for i in range(n) for j in range(n)})
        if alg.platform_coupling == 1:
            par.update({f"SJ[{i + 1},{j + 1}]": SJ[i, j] for i in range(3 * n)
                        for j in range(3 * n)})
        plat.initialize(0.0, par)
        s_side, p_side = FMUSoil(soil, dofs), FMUPlatform(plat, dofs)
        # the soil starts at the platform's state (at rest)
        p0 = p_side.outputs()
        s_side.set_inputs(np.concatenate([p0[:2 * n], np.zeros(2 * n)]))
        with warnings.catch_warnings():
            # a diverging run overflows inside the FMUs before they refuse a step; the
            # master reports the divergence itself
            warnings.filterwarnings("ignore", "(overflow|invalid value)", RuntimeWarning)
            return _loop(alg, s_side, p_side, n, dofs, nsteps, step, every, writer, progress,
                         divergence_ratio, RunResult)
    finally:
        soil.close()
        if plat is not None:
            plat.close()


class _Books:
    """Bookkeeping of a run, done with arrays once per chunk of steps: peaks, the work of
    the rotor, the interface energy residual, the output rows and the divergence check."""

    def __init__(self, alg, n, dofs, h, every, writer, divergence_ratio, max_displacement):
        self.alg, self.n, self.dofs, self.h, self.every = alg, n, list(dofs), h, every
        self.writer = writer
        self.divergence_ratio, self.max_displacement = divergence_ratio, max_displacement
        self.cols = [[] for _ in range(7)]  # t, q, v, f, fr, omega_r, psi
        self.peaks = np.zeros(n)
        self.peak_t = np.zeros(n)
        self.resid = 0.0
        self.rotor_work = 0.0
        self.history = []

    def _rows(self, blocks):
        for lst, b in zip(self.cols, blocks):
            lst.append(np.array(b, copy=True))
        if self.writer is not None:
            self.writer.write(*blocks)

    def chunk(self, P, R, y, k0, m):
        """Steps k0 .. k0 + m - 1: platform outputs P[0..m], step rows R[0..m-1], soil
        outputs y at the end.  Returns a divergence message or None."""
        n, h, xi = self.n, self.h, self.alg.exchanged
        Pc = P[:m + 1]
        v, fr = Pc[:, n:2 * n], Pc[:, 2 * n:3 * n]
        self.rotor_work += float(0.5 * h * (np.einsum("ij,ij->i", fr[:-1], v[:-1])
                                            + np.einsum("ij,ij->i", fr[1:], v[1:])).sum())
        if m and not self.alg.energy_exact:
            x0, xp1, vs0, vs1 = (R[:m, (b + 1) * n:(b + 2) * n] for b in range(4))
            # the soil's own exchanged force at t_(n+1): the next row's x0, or the end value
            x1 = np.vstack([x0[1:], y[xi * n:(xi + 1) * n][None]])
            wp = np.einsum("ij,ij->i", x0, v[:m]) + np.einsum("ij,ij->i", xp1, v[1:m + 1])
            ws = np.einsum("ij,ij->i", x0, vs0) + np.einsum("ij,ij->i", x1, vs1)
            self.resid += float(0.5 * h * (wp - ws).sum())
        absq = np.abs(Pc[1:, :n])
        if m:
            imax = np.argmax(absq, axis=0)
            for d in range(n):
                if absq[imax[d], d] > self.peaks[d]:
                    self.peaks[d] = absq[imax[d], d]
                    self.peak_t[d] = (k0 + 1 + imax[d]) * h
        ks = np.arange(k0, k0 + m)
        sel = np.flatnonzero(ks % self.every == 0)
        if sel.size:  # output rows t_k0 .. t_(k0+m-1); the run's end row comes at the end
            self._rows((ks[sel] * h, Pc[sel, :n], Pc[sel, n:2 * n], R[sel, :n],
                        Pc[sel, 2 * n:3 * n], Pc[sel, -2], Pc[sel, -1]))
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
        n = self.n
        self._rows(([t], p[None, :n], p[None, n:2 * n], y[None, :n], p[None, 2 * n:3 * n],
                    p[-2:-1], p[-1:]))

    def result(self, seconds, RunResult) -> CosimResult:
        t, q, v, f, fr, w, psi = (np.concatenate(c) for c in self.cols)
        warnings = []
        if self.resid > 1e-3 * max(abs(self.rotor_work), 1e-12):
            warnings.append(f"positive interface energy residual {self.resid:.4g} J "
                            f"({self.resid / max(abs(self.rotor_work), 1e-300):.2%} of the "
                            "rotor work): the coupling creates energy")
        run = RunResult(self.dofs, t, q, v, f, fr, w, psi,
                        dict(zip(self.dofs, self.peaks.tolist())),
                        dict(zip(self.dofs, self.peak_t.tolist())), self.h,
                        {"method": f"co-simulation ({self.alg.name})", "step": self.h,
                         "energy_residual_J": self.resid, "rotor_work_J": self.rotor_work})
        return CosimResult(run, self.alg.name, self.h, seconds, self.resid, self.rotor_work,
                           self.history, warnings)


def _loop(alg, soil, plat, n, dofs, nsteps, h, every, writer, progress, divergence_ratio,
          RunResult, chunk: int = 250, max_displacement: float = 10.0):
    """The step loop: ``alg.step`` per step, bookkeeping per chunk (:class:`_Books`)."""
    from .fmi import FMUError

    books = _Books(alg, n, dofs, h, every, writer, divergence_ratio, max_displacement)
    P = np.empty((chunk + 1, 6 * n + 2))  # platform outputs at t_k0 .. t_k0+chunk
    R = np.zeros((chunk, 5 * n))  # per step: f, x0, xp1, vs0, vs1
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=nsteps, desc=f"co-simulation ({alg.name})", unit="step",
                   unit_scale=True, leave=False, mininterval=0.5)
    t0 = time.perf_counter()
    p = plat.outputs()
    stop_msg = None
    k0 = 0
    try:
        while k0 < nsteps and stop_msg is None:
            m = min(chunk, nsteps - k0)
            P[0] = p
            i = 0
            try:
                for i in range(m):
                    p = alg.step(soil, plat, p[:2 * n], R[i])
                    P[i + 1] = p
            except FMUError as exc:  # an FMU refused a step: usually the run blew up
                m, p = i, P[i]
                stop_msg = f"an FMU refused the step ({exc})"
            y = soil.outputs()  # at the chunk's end: its force closes the energy balance
            with np.errstate(all="ignore"):  # a diverging run is reported, not warned about
                stop_msg = books.chunk(P, R, y, k0, m) or stop_msg
            k0 += m
            if bar is not None:
                bar.update(m)
    finally:
        if bar is not None:
            bar.close()
    seconds = time.perf_counter() - t0
    if stop_msg is not None:
        tk = k0 * h
        raise CosimDiverged(
            f"co-simulation diverged at t = {tk:.4g} s (algorithm '{alg.name}', step "
            f"h = {h:g} s): {stop_msg}. The results up to t = {tk:.4g} s are kept. Try "
            "--algorithm ecp (stable for any step with a passive soil model) or a smaller "
            "step; 'cosim stability' shows the spectral radius of each algorithm's one-step "
            "map against h.", time=tk, residual=books.resid)
    if nsteps % every == 0:
        books.end_row(p, y, nsteps * h)
    return books.result(seconds, RunResult)


class CosimDiverged(CosimError):
    def __init__(self, msg, time, residual):
        super().__init__(msg)
        self.time = time
        self.residual = residual
