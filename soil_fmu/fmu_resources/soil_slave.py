"""Soil impedance FMU (FMI 2.0 co-simulation, pythonfmu): a thin wrapper of SoilStepper.

Built by ``cosim build-fmus``: the soil model travels as ``resources/model.json`` (the
JSON contract, read by the kernel's loader), the kernel package ``ssi_kernel`` whole and
unmodified beside this module under the name ``<module>_kernel`` (unique per code, so
several different FMUs live in one process).

Variables (only the DOFs of the model, in physical ports q = w, u [m], phi [rad]; the
model's scaled rocking phiL = phi L is converted on loading, see physical_matrices):
  inputs   q, v_q, a_q, j_q: the motion at the start of the step,
           q(tau) = q + v tau + a tau^2/2 + j tau^3/6 over the step (a = j = 0 by default)
  outputs  f_q [N; N m for phi] soil force D0 q + D1 v + C x (direct feedthrough); m_q [N] memory
           force C x; dm_q [N/s] its rate C (A x + B q); pf0_q [N], pf1_q [N/s],
           pf2_q [N/s2] the projected force over the next interface_step for the motion
           that stays at q (Taylor coefficients of its L2 projection onto quadratics);
           work [J] the work done on the soil since the start (int f . dq, exact for the
           input motion) and work_memory [J] its part done by C x
  parameter interface_step [s]; calculated parameters D0[i,j], D1[i,j] (feedthrough) and
           SJ[r,c]: projected force = pf + SJ (v, a, j) for the velocity cubic (v, a, j)

Misuse (doStep before initialization, non-positive step, non-finite inputs, bad
parameters) is logged with status error and the step returns fmi2Discard (see slavebase).
"""

import importlib
import math
import os

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

try:
    from pythonfmu import DefaultExperiment
except ImportError:  # older pythonfmu
    DefaultExperiment = None

# the kernel ships whole beside this module, as the package <this module's name>_kernel
_KERNEL = __name__ + "_kernel"
FastSlave = importlib.import_module(_KERNEL + ".slavebase").FastSlave
SoilStepper = importlib.import_module(_KERNEL + ".soil_stepper").SoilStepper
_contract = importlib.import_module(_KERNEL + ".contract")
read_model, physical_matrices = _contract.read_model, _contract.physical_matrices
DEFAULT_STEP = importlib.import_module(_KERNEL + ".constants").DEFAULT_STEP
fmu_layout = importlib.import_module(_KERNEL + ".fmu_layout")


#: the modelDescription's description; the band the model was fitted on follows it (an
#: instance attribute: pythonfmu prefers a class attribute of that name to the instance's)
DESCRIPTION = ("Frequency-dependent soil impedance of a pile group as a rational model with "
               "internal states (Cazzani & Ruge 2013); exact stepping")


class SoilImpedance(FastSlave):
    author = "ssi-cosim"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        data = read_model(os.path.join(self.resources, "model.json"))  # else: no instance
        band = (data.metadata or {}).get("band") or {}
        self.description = DESCRIPTION
        if "omega_max" in band:  # the band the model was fitted on (soil_fmu.band)
            self.description += (f"; fitted band {band['omega_min']:.6g}-"
                                 f"{band['omega_max']:.6g} rad/s (the table's rows); "
                                 f"{band.get('extrapolation', '')}")
        self.dofs, A, B, C, D0, D1 = physical_matrices(data)
        n = self.n = len(self.dofs)
        self.stepper = SoilStepper(A, B, C, D0, D1, DEFAULT_STEP)
        self.interface_step = DEFAULT_STEP
        self.inp = np.zeros(4 * n)  # q, v, a, j as set
        self.eff = np.zeros(2 * n)  # effective q, v at the current time
        self.time = 0.0
        if DefaultExperiment is not None:
            self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=250.0,
                                                        step_size=DEFAULT_STEP)
        # the variables of the layout table (ssi_kernel.fmu_layout: the native FMU's too)
        first = {}
        for v in fmu_layout.variables(fmu_layout.SOIL_LAYOUT, self.dofs, python=True):
            b, i = v["block"], v["index"]
            first.setdefault(b, len(first))
            kw = {"causality": Fmi2Causality[v["causality"]],
                  "variability": Fmi2Variability[v["variability"]],
                  "description": v["description"], "getter": lambda: 0.0}
            if "initial" in v and v["causality"] != "output":
                kw["initial"] = Fmi2Initial[v["initial"]]
            if v["causality"] in ("input", "parameter"):
                start = DEFAULT_STEP if v["start"] == "parameter" else v["start"]
                kw.update(start=start, getter=lambda s=start: s, setter=lambda value: None)
            if b in ("Q", "V", "A", "J"):
                where = ("in", first[b] * n + i)
            elif b in ("WORK", "WORK_MEMORY"):
                where = ("out", 6 * n + first[b] - first["WORK"])
            elif v["kind"] == "output":  # f, m, dm, pf0, pf1, pf2
                where = ("out", (first[b] - first["F"]) * n + i)
            elif b == "INTERFACE_STEP":
                where = ("h_if", 0)
            elif b in ("D0", "D1"):
                where = ("const", float((D0 if b == "D0" else D1).flat[i]))
            else:  # SJ
                where = ("sj", i)
            self._var(Real(v["name"], **kw), where)

    # ------------------------------------------------------------------ values
    def _outputs(self):
        if self._out is None:
            self._out = self.stepper.outputs(self.eff)
        return self._out

    def _inputs_changed(self):
        self.eff = self.inp[:2 * self.n].copy()
        self._out = None

    def _get_other(self, kind, i):
        if kind == "const":
            return i
        if kind == "sj":
            return self.stepper.interface_jacobian.flat[i]
        return self.interface_step

    def _set_other(self, kind, i, value, name):
        if kind != "h_if":
            self.log(f"'{name}' is a calculated parameter and cannot be set")
            return
        if value <= 0:
            self._misuse("parameter", f"interface_step = {value!r} s must be positive")
            return
        self.problems.pop("parameter", None)
        self.interface_step = float(value)
        self.stepper.set_interface_step(self.interface_step)
        self._out = None

    # ------------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.time = float(start_time)
        self._time_c = 0.0

    def do_step(self, current_time, step_size):
        if self._step_refused(current_time, step_size):
            return False
        st = self.stepper
        before = (st.x.copy(), st.work, st.work_memory, self.eff)
        with np.errstate(all="ignore"):  # an overflow is refused below, not printed
            eff = st.step(step_size, self.inp)
            finite = (np.isfinite(st.x).all() and math.isfinite(st.work + st.work_memory)
                      and np.isfinite(st.outputs(eff)).all())
        if not finite:
            st.x, st.work, st.work_memory, self.eff = before  # nothing changed
            self.log("step refused: the soil state would become non-finite",
                     Fmi2Status.error)
            return False
        self.eff = eff
        self._advance_time(step_size)
        self._out = None
        return True

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        st = self.stepper
        return {"x": st.x.tolist(), "work": [st.work, st.work_memory],
                "inp": self.inp.tolist(), "eff": self.eff.tolist(),
                "time": self.time, "time_c": self._time_c, "initialized": self.initialized,
                "interface_step": self.interface_step, "problems": dict(self.problems)}

    def _set_fmu_state(self, state):
        self.stepper.x = np.array(state["x"], dtype=float)
        self.stepper.work, self.stepper.work_memory = state["work"]
        self.inp = np.array(state["inp"], dtype=float)
        self.eff = np.array(state["eff"], dtype=float)
        self.time = state["time"]
        self._time_c = state["time_c"]
        self.initialized = state["initialized"]
        self.problems = dict(state["problems"])
        if state["interface_step"] != self.interface_step:
            self.interface_step = state["interface_step"]
            self.stepper.set_interface_step(self.interface_step)
        self._out = None
