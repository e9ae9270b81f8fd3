"""Soil impedance FMU (FMI 2.0 co-simulation, pythonfmu): a thin wrapper of SoilStepper.

Built by ``cosim build-fmus``: the soil model travels as ``resources/model.json`` (the
JSON contract), the stepper and its numpy kernel in the package ``__BUNDLE__`` beside
this module (unique names, so several different FMUs live in one process).

Variables (only the DOFs of the model; q = w, u, phiL):
  inputs   q [m], v_q [m/s], a_q [m/s2], j_q [m/s3]: the motion at the start of the step,
           q(tau) = q + v tau + a tau^2/2 + j tau^3/6 over the step (a = j = 0 by default)
  outputs  f_q [N] soil force D0 q + D1 v + C x (direct feedthrough); m_q [N] memory
           force C x; dm_q [N/s] its rate C (A x + B q); pf0_q [N], pf1_q [N/s],
           pf2_q [N/s2] the projected force over the next interface_step for the motion
           that stays at q (Taylor coefficients of its L2 projection onto quadratics)
  parameter interface_step [s]; calculated parameters D0[i,j], D1[i,j] (feedthrough) and
           SJ[r,c]: projected force = pf + SJ (v, a, j) for the velocity cubic (v, a, j)

Misuse (doStep before initialization, non-positive step, non-finite inputs, bad
parameters) is logged with status error and the step returns fmi2Discard: pythonfmu turns
a raised Python exception into fmi2Fatal, which would end the simulation.
"""

import math
import os

import numpy as np
from __BUNDLE__.stepper import SoilStepper, load_model
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

try:
    from pythonfmu import DefaultExperiment
except ImportError:  # older pythonfmu
    DefaultExperiment = None

DOF_ORDER = ("w", "u", "phiL")


class SoilImpedance(Fmi2Slave):
    author = "ssi-cosim"
    description = ("Frequency-dependent soil impedance of a pile group as a rational model with "
                   "internal states (Cazzani & Ruge 2013); exact stepping")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        path = os.path.join(self.resources, "model.json")
        data = load_model(path)  # a missing or malformed resource stops instantiation
        self.dofs = [d for d in DOF_ORDER if d in data["dofs"]]
        n = self.n = len(self.dofs)
        self.stepper = SoilStepper(data["A"], data["B"], data["C"], data["D0"], data["D1"],
                                   1e-3)
        self.interface_step = 1e-3
        self.inp = np.zeros(4 * n)  # q, v, a, j as set
        self.eff = np.zeros(2 * n)  # effective q, v at the current time
        self.time = 0.0
        self.initialized = False
        self.problems = {}  # kind ('input', 'parameter', 'state') -> message; blocks stepping
        self._out = None
        if DefaultExperiment is not None:
            self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=250.0,
                                                        step_size=1e-3)
        self._kind = []  # per value reference: (kind, index)
        self._in_cache = {}  # value references of a setReal call -> input positions
        self._out_cache = {}  # value references of a getReal call -> output positions
        for k, prefix in enumerate(("q", "v", "a", "j")):
            for i, d in enumerate(self.dofs):
                name = d if prefix == "q" else f"{prefix}_{d}"
                self._var(Real(name, causality=Fmi2Causality.input,
                               variability=Fmi2Variability.continuous, start=0.0,
                               description=f"{unit_doc(prefix)} of {d} at the start of the step",
                               getter=lambda: 0.0, setter=lambda v: None), ("in", k * n + i))
        outs = (("f", "soil force (the platform applies it; it feels -f)"),
                ("m", "memory force C x"), ("dm", "rate of the memory force"),
                ("pf0", "projected force over the next step (motion held), value"),
                ("pf1", "projected force over the next step (motion held), rate"),
                ("pf2", "projected force over the next step (motion held), 2nd rate"))
        for k, (prefix, doc) in enumerate(outs):
            for i, d in enumerate(self.dofs):
                self._var(Real(f"{prefix}_{d}", causality=Fmi2Causality.output,
                               variability=Fmi2Variability.continuous, description=f"{doc}, {d}",
                               getter=lambda: 0.0), ("out", k * n + i))
        self._var(Real("interface_step", causality=Fmi2Causality.parameter,
                       variability=Fmi2Variability.tunable, start=1e-3,
                       description="communication step of the projected-force outputs and SJ",
                       getter=lambda: 1e-3, setter=lambda v: None), ("h_if", 0))
        for name, mat in (("D0", data["D0"]), ("D1", data["D1"])):
            for i in range(n):
                for j in range(n):
                    self._var(Real(f"{name}[{i + 1},{j + 1}]",
                                   causality=Fmi2Causality.calculatedParameter,
                                   variability=Fmi2Variability.fixed,
                                   initial=Fmi2Initial.calculated,
                                   description=f"{name} entry (f_{self.dofs[i]}, {self.dofs[j]})",
                                   getter=lambda: 0.0), ("const", float(mat[i, j])))
        rows = [f"pf{k}_{d}" for k in range(3) for d in self.dofs]
        cols = [f"{p}_{d}" for p in ("v", "a", "j") for d in self.dofs]
        for r in range(3 * n):
            for c in range(3 * n):
                self._var(Real(f"SJ[{r + 1},{c + 1}]", causality=Fmi2Causality.calculatedParameter,
                               variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated,
                               description=f"d {rows[r]} / d {cols[c]}",
                               getter=lambda: 0.0), ("sj", r * 3 * n + c))

    def _var(self, var, kind):
        self.register_variable(var, nested=False)
        self._kind.append(kind)
        self._in_index = [i if k == "in" else -1 for k, i in self._kind]
        self._out_index = [i if k == "out" else -1 for k, i in self._kind]

    # ------------------------------------------------------------------ values
    def _outputs(self):
        if self._out is None:
            self._out = self.stepper.outputs(self.eff)
        return self._out

    def get_real(self, vrs):
        key = tuple(vrs)
        idx = self._out_cache.get(key)
        if idx is None:
            idx = [self._out_index[vr] for vr in vrs]
            idx = _as_slice(idx) if min(idx) >= 0 else False
            self._out_cache[key] = idx
        if idx is not False:  # fast path: outputs only
            return self._outputs()[idx].tolist()
        out = []
        for vr in vrs:
            kind, i = self._kind[vr]
            if kind == "out":
                out.append(float(self._outputs()[i]))
            elif kind == "in":
                out.append(float(self.inp[i]))
            elif kind == "const":
                out.append(i)
            elif kind == "sj":
                out.append(float(self.stepper.interface_jacobian.flat[i]))
            else:
                out.append(self.interface_step)
        return out

    def set_real(self, vrs, values):
        key = tuple(vrs)
        idx = self._in_cache.get(key)
        if idx is None:
            idx = [self._in_index[vr] for vr in vrs]
            idx = _as_slice(idx) if min(idx) >= 0 else False
            self._in_cache[key] = idx
        if idx is not False and math.isfinite(sum(values)):  # fast path: finite inputs
            self.inp[idx] = values
            if self.problems:
                self.problems.pop("input", None)
            self.eff = self.inp[:2 * self.n].copy()
            self._out = None
            return
        touched = bad = False
        for vr, val in zip(vrs, values):
            kind, i = self._kind[vr]
            name = self.vars[vr].name
            if not math.isfinite(val):
                self._misuse("input", f"non-finite value {val!r} for '{name}' ignored; the "
                             "next step is refused until it is set to a finite value")
                bad = True
                continue
            if kind == "in":
                self.inp[i] = val
                touched = True
            elif kind == "h_if":
                if val <= 0:
                    self._misuse("parameter", f"interface_step = {val!r} s must be positive")
                    continue
                self.problems.pop("parameter", None)
                self.interface_step = float(val)
                self.stepper.set_interface_step(self.interface_step)
                self._out = None
            else:
                self.log(f"'{name}' is not settable (calculated parameter or output)",
                         Fmi2Status.warning)
        if touched:
            if not bad:
                self.problems.pop("input", None)
            self.eff = self.inp[:2 * self.n].copy()
            self._out = None

    def _misuse(self, kind, msg):
        self.problems[kind] = msg
        self.log(msg, Fmi2Status.error)

    # ------------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.time = float(start_time)

    def exit_initialization_mode(self):
        self.initialized = True

    def do_step(self, current_time, step_size):
        if not self.initialized:
            self.log("doStep called before initialization (call enterInitializationMode and "
                     "exitInitializationMode first)", Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0):
            self.log(f"communication step {step_size!r} s must be positive", Fmi2Status.error)
            return False
        if self.problems:
            self.log("step refused: " + "; ".join(self.problems.values()), Fmi2Status.error)
            return False
        self.eff = self.stepper.step(step_size, self.inp)
        self.time = current_time + step_size
        self._out = None
        if not math.isfinite(sum(self.eff.tolist())):
            self._misuse("state", "the soil state became non-finite")
            return False
        return True

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        return {"x": self.stepper.x.tolist(), "inp": self.inp.tolist(), "eff": self.eff.tolist(),
                "time": self.time, "initialized": self.initialized,
                "interface_step": self.interface_step, "problems": dict(self.problems)}

    def _set_fmu_state(self, state):
        self.stepper.x = np.array(state["x"], dtype=float)
        self.inp = np.array(state["inp"], dtype=float)
        self.eff = np.array(state["eff"], dtype=float)
        self.time = state["time"]
        self.initialized = state["initialized"]
        self.problems = dict(state["problems"])
        if state["interface_step"] != self.interface_step:
            self.interface_step = state["interface_step"]
            self.stepper.set_interface_step(self.interface_step)
        self._out = None


def unit_doc(prefix):
    return {"q": "displacement", "v": "velocity", "a": "acceleration", "j": "jerk"}[prefix]


def _as_slice(idx):
    """A slice for consecutive indices (faster assignment), else the index list."""
    if idx == list(range(idx[0], idx[0] + len(idx))):
        return slice(idx[0], idx[0] + len(idx))
    return idx
