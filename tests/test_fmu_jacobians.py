"""The native FMUs' directional derivatives, ModelStructure, nominals and time events.

* ``fmi2GetDirectionalDerivative`` against the model JSON's matrices (``A, B, C, D0, D1``,
  the platform's inertia and interface matrices) and against central differences of the
  FMU's own outputs and derivatives (the model is linear in the states and inputs, the
  work rate bilinear: central differences are exact up to round-off);
* every ``ModelStructure`` dependency list equals the non-zero pattern of that Jacobian
  at a random point (nothing missing, nothing extra);
* ``fmi2GetNominalsOfContinuousStates`` equals the ``nominal`` attributes, and the
  platform's vertical nominal is the closed form ``m_r e_r / (m_r + m_f)``;
* model exchange: the platform announces a time event at every breakpoint of its speed
  profile.
"""

from __future__ import annotations

import ctypes
import dataclasses

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu, soil_scales
from cosim.master import platform_parameters
from cosim.nativebuild import find_compiler
from ssi_kernel.contract import parse_model, physical_matrices
from ssi_kernel.platform import Platform
from ssi_kernel.speed import coast_down, run_up

pytestmark = [pytest.mark.skipif(find_compiler() is None, reason="no C compiler"),
              pytest.mark.slow]

PORTS = ["w", "u", "phi"]
#: directional derivatives against the matrices: round-off of one matrix product
#: (measured below 1e-15, 2026-12-17)
EXACT = 1e-14
#: against central differences of the outputs, relative to the output's value (measured
#: 4.4e-14, 2026-12-17)
FD = 5e-13


@pytest.fixture(scope="module")
def fmus(tmp_path_factory, stratum_vf):
    model, _ = stratum_vf
    d = tmp_path_factory.mktemp("jac")
    pl, prof = Platform(), run_up()
    return {"model": model, "platform": pl,
            "soil": build_soil_fmu(model, d / "SoilImpedance.fmu", backend="native",
                                   scales=soil_scales(model, pl, prof)),
            "rotor": build_rotor_fmu(model.dofs, d / "RotorPlatform.fmu",
                                     platform_parameters(pl, prof), backend="native"),
            "coast": build_rotor_fmu(model.dofs, d / "Coast.fmu",
                                     platform_parameters(pl, coast_down(180.0, 1.0, 20.0)),
                                     backend="native")}


class Instance:
    """An fmpy instance (ME or CS) with value references by name."""

    def __init__(self, path, kind="me", start=None):
        md = self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        iface = md.modelExchange if kind == "me" else md.coSimulation
        cls = FMU2Model if kind == "me" else FMU2Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=extract(str(path)),
                       modelIdentifier=iface.modelIdentifier, instanceName=kind)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if start:
            self.set(start)
        self.fmu.exitInitializationMode()
        self.kind = kind
        if kind == "me":
            self.events = self.fmu.newDiscreteStates()
            self.fmu.enterContinuousTimeMode()
        self.nx = md.numberOfContinuousStates

    def set(self, values: dict):
        self.fmu.setReal([self.vr[k] for k in values], list(values.values()))

    def get(self, names):
        return np.array(self.fmu.getReal([self.vr[k] for k in names]))

    def _arr(self, x=None):
        a = np.zeros(self.nx) if x is None else np.ascontiguousarray(x, float)
        return a, a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def states(self):
        x, p = self._arr()
        self.fmu.getContinuousStates(p, self.nx)
        return x

    def set_states(self, x):
        x, p = self._arr(x)
        self.fmu.setContinuousStates(p, self.nx)

    def derivatives(self):
        dx, p = self._arr()
        self.fmu.getDerivatives(p, self.nx)
        return dx

    def nominals(self):
        x, p = self._arr()
        self.fmu.getNominalsOfContinuousStates(p, self.nx)
        return x

    def jacobian(self, unknowns, knowns):
        """d unknowns / d knowns by directional derivatives, one unit seed per known."""
        vu = [self.vr[k] for k in unknowns]
        return np.column_stack([self.fmu.getDirectionalDerivative(vu, [self.vr[k]], [1.0])
                                for k in knowns])

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def state_names(md):
    """The continuous states in the order of ModelStructure/Derivatives."""
    return [d.variable.derivative.name for d in md.derivatives]


def declared(md):
    """{unknown name: set of known names} from ModelStructure (outputs, derivatives)."""
    out = {}
    for u in list(md.outputs) + list(md.derivatives):
        out[u.variable.name] = {d.name for d in (u.dependencies or [])}
    return out


def soil_matrices(model):
    ports, A, B, C, D0, D1 = physical_matrices(parse_model(model.to_dict(), "model"))
    return ports, A, B, C, D0, D1


def random_point(inst, rng, inputs, scale):
    """Random states (on their nominals) and inputs (on ``scale``)."""
    inst.set_states(rng.standard_normal(inst.nx) * inst.nominals())
    inst.set({k: float(s * rng.standard_normal()) for k, s in zip(inputs, scale)})


# ---------------------------------------------------------------- soil
def test_soil_directional_derivatives_are_the_model_matrices(fmus):
    """ME: d der(x)/d(x, q) = (A, B); d f/d(x, q, v) = (C, D0, D1); d m/dx = C;
    d dm/d(x, q) = (C A, C B) -- the JSON's matrices to round-off."""
    ports, A, B, C, D0, D1 = soil_matrices(fmus["model"])
    nx = A.shape[0]
    me = Instance(fmus["soil"], "me")
    try:
        random_point(me, np.random.default_rng(1), ports + [f"v_{p}" for p in ports],
                     [1e-4] * 6)
        xs = [f"x[{k + 1}]" for k in range(nx)]
        der = [f"der({x})" for x in xs]
        q, v = ports, [f"v_{p}" for p in ports]
        f, m, dm = ([f"{g}_{p}" for p in ports] for g in ("f", "m", "dm"))
        cases = [(der, xs, A), (der, q, B), (der, v, 0 * B), (f, xs, C), (f, q, D0),
                 (f, v, D1), (m, xs, C), (m, q, 0 * D0), (dm, xs, C @ A), (dm, q, C @ B)]
        for unk, kn, exact in cases:
            got = me.jacobian(unk, kn)
            err = np.abs(got - exact).max() / max(np.abs(exact).max(), 1e-300)
            assert err < EXACT or np.abs(exact).max() == 0 == np.abs(got).max(), (unk[0],
                                                                                  kn[0], err)
    finally:
        me.free()


def test_soil_jacobian_equals_central_differences_and_model_structure(fmus):
    """ME and CS: every output and derivative against central differences of the FMU's own
    values in every state and input; the declared dependencies are exactly the non-zero
    columns (a force depends on its own block only)."""
    ports, A, *_ = soil_matrices(fmus["model"])
    nx = A.shape[0]
    rng = np.random.default_rng(2)
    inputs = [f"{p}{d}" for p in ("", "v_", "a_", "j_") for d in ports]
    in_scale = [1e-4 * 180.0 ** k for k in range(4) for _ in ports]
    me = Instance(fmus["soil"], "me")
    try:
        random_point(me, rng, inputs, in_scale)
        xs = state_names(me.md)
        assert xs[:nx] == [f"x[{k + 1}]" for k in range(nx)]
        dep = declared(me.md)
        outs = [u.variable.name for u in me.md.outputs if u.variable.name not in xs]
        ders = [f"der({x})" for x in xs]
        x0, nom = me.states(), me.nominals()
        u0 = me.get(inputs)
        worst = 0.0
        for col, name in enumerate(xs + inputs):
            dd = me.jacobian(outs + ders, [name])[:, 0]
            h = nom[col] if col < len(xs) else in_scale[col - len(xs)]
            vals = []
            for sgn in (1, -1):
                if col < len(xs):
                    x = x0.copy()
                    x[col] += sgn * h
                    me.set_states(x)
                else:
                    me.set({name: float(u0[col - len(xs)] + sgn * h)})
                vals.append(np.concatenate([me.get(outs), me.derivatives()]))
            me.set_states(x0)
            me.set(dict(zip(inputs, u0.tolist())))
            fd = (vals[0] - vals[1]) / (2 * h)
            rows = np.maximum(np.abs(np.concatenate([me.get(outs), me.derivatives()])), 1e-300)
            err = np.abs(dd - fd) * h / rows
            worst = max(worst, float(err.max()))
            for unk, d in zip(outs + ders, dd):
                assert (d != 0) == (name in dep[unk]), (unk, name, d)
        assert worst < FD, worst
    finally:
        me.free()
    # co-simulation: the outputs against the inputs, between steps
    cs = Instance(fmus["soil"], "cs")
    try:
        cs.set({k: float(s * rng.standard_normal()) for k, s in zip(inputs, in_scale)})
        cs.fmu.doStep(0.0, 1e-3)
        outs_cs = [o for o in outs if o not in ("work", "work_memory")]
        u0 = cs.get(inputs)
        for col, name in enumerate(inputs):
            dd = cs.jacobian(outs_cs, [name])[:, 0]
            h = in_scale[col]
            vals = []
            for sgn in (1, -1):
                cs.set({name: float(u0[col] + sgn * h)})
                vals.append(cs.get(outs_cs))
            cs.set({name: float(u0[col])})
            fd = (vals[0] - vals[1]) / (2 * h)
            err = np.abs(dd - fd) * h / np.maximum(np.abs(cs.get(outs_cs)), 1e-300)
            assert err.max() < FD, (name, err.max())
    finally:
        cs.free()


def test_soil_nominals_are_on_the_scale_of_the_motion(fmus):
    """The states' nominals the FMU reports are its modelDescription's; the inputs' are
    the platform's motion scale (the vertical one m_r e_r / m_t)."""
    me = Instance(fmus["soil"], "me")
    try:
        by_name = {v.name: v for v in me.md.modelVariables}
        xs = state_names(me.md)
        assert np.array_equal(me.nominals(), [float(by_name[x].nominal) for x in xs])
        pl = fmus["platform"]
        assert float(by_name["w"].nominal) == pytest.approx(pl.m_r * pl.e_r / pl.m_t,
                                                            rel=1e-15)
        assert float(by_name["v_w"].nominal) == pytest.approx(
            pl.m_r * pl.e_r / pl.m_t * 180.0, rel=1e-15)
    finally:
        me.free()


# ---------------------------------------------------------------- platform
def test_platform_directional_derivatives_closed_form_and_structure(fmus):
    """d der(v)/d(f, q, v) = -J^-1 (I, K_if, C_if) with the physical inertia J and an
    interface spring-dashpot set as parameters; d der(q)/dv = I; against central
    differences of getDerivatives; ModelStructure exactly the non-zero pattern."""
    rng = np.random.default_rng(3)
    R = rng.standard_normal((3, 3))
    K_if, C_if = 1e8 * (R @ R.T + 3 * np.eye(3)), 1e6 * (R.T @ R + np.eye(3))
    start = {f"{name}[{i + 1},{j + 1}]": float(M[i, j]) for name, M in
             (("K_if", K_if), ("C_if", C_if)) for i in range(3) for j in range(3)}
    me = Instance(fmus["rotor"], "me", start)
    try:
        pl1 = dataclasses.replace(fmus["platform"], L=1.0)
        Jinv = np.linalg.inv(pl1.mass_matrix(["w", "u", "phiL"]))
        xs = state_names(me.md)
        assert xs == PORTS + [f"v_{p}" for p in PORTS]
        random_point(me, rng, [f"f_{p}" for p in PORTS], [1e5] * 3)
        dv = [f"der(v_{p})" for p in PORTS]
        dq = [f"der({p})" for p in PORTS]
        cases = [(dv, [f"f_{p}" for p in PORTS], -Jinv), (dv, PORTS, -Jinv @ K_if),
                 (dv, [f"v_{p}" for p in PORTS], -Jinv @ C_if),
                 (dq, [f"v_{p}" for p in PORTS], np.eye(3)), (dq, PORTS, np.zeros((3, 3)))]
        for unk, kn, exact in cases:
            got = me.jacobian(unk, kn)
            assert np.abs(got - exact).max() <= EXACT * max(np.abs(exact).max(), 1.0), unk
        dep = declared(me.md)
        x0, nom = me.states(), me.nominals()
        knowns = xs + [f"{p}_{d}" for p in ("f", "df", "pf0", "pf1", "pf2") for d in PORTS]
        u0 = me.get(knowns[6:])
        for col, name in enumerate(knowns):
            dd = me.jacobian(dq + dv, [name])[:, 0]
            h = nom[col] if col < 6 else 1e3
            vals = []
            for sgn in (1, -1):
                if col < 6:
                    x = x0.copy()
                    x[col] += sgn * h
                    me.set_states(x)
                else:
                    me.set({name: float(u0[col - 6] + sgn * h)})
                vals.append(me.derivatives())
            me.set_states(x0)
            me.set(dict(zip(knowns[6:], u0.tolist())))
            fd = (vals[0] - vals[1]) / (2 * h)
            scale = np.maximum(np.abs(me.derivatives()), 1e-300)
            assert (np.abs(dd - fd) * h / scale).max() < FD, name
            for unk, d in zip(dq + dv, dd):
                assert (d != 0) == (name in dep[unk]), (unk, name, d)
    finally:
        me.free()


def test_platform_nominals_closed_form_and_reported(fmus):
    """The vertical nominal is m_r e_r / m_t (w decouples in J), its velocity times the
    top speed; the FMU reports the modelDescription's values, and recomputes them for
    parameters set before initialization."""
    pl = fmus["platform"]
    me = Instance(fmus["rotor"], "me")
    try:
        by_name = {v.name: v for v in me.md.modelVariables}
        xs = state_names(me.md)
        assert np.allclose(me.nominals(), [float(by_name[x].nominal) for x in xs],
                           rtol=1e-15, atol=0)
        assert me.nominals()[0] == pytest.approx(pl.m_r * pl.e_r / pl.m_t, rel=1e-15)
        assert me.nominals()[3] == pytest.approx(pl.m_r * pl.e_r / pl.m_t * 180.0, rel=1e-15)
    finally:
        me.free()
    me = Instance(fmus["rotor"], "me", {"m_r": 3000.0, "e_r": 1e-3, "t_E": 60.0})
    try:
        m_t = 3000.0 + pl.m_f
        assert me.nominals()[0] == pytest.approx(3.0 / m_t, rel=1e-15)
        assert me.nominals()[3] == pytest.approx(3.0 / m_t * 60.0, rel=1e-15)
    finally:
        me.free()


def test_platform_announces_time_events_at_the_profile_breakpoints(fmus):
    """Model exchange: nextEventTime is the next breakpoint of the speed profile (run-up:
    t_E; coast-down with a hold: t_hold, then the stop) and none after the last."""
    for key, expected in (("rotor", [180.0]), ("coast", [20.0, 200.0])):
        me = Instance(fmus[key], "me")
        try:
            got = []
            ev = me.events
            while ev[4]:  # nextEventTimeDefined
                got.append(ev[5])
                me.fmu.setTime(ev[5])
                me.fmu.enterEventMode()
                ev = me.fmu.newDiscreteStates()
                me.fmu.enterContinuousTimeMode()
                assert len(got) <= len(expected)
            assert got == pytest.approx(expected, rel=1e-15), key
        finally:
            me.free()
