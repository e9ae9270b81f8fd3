"""Rigid rotor-platform FMU (FMI 2.0 co-simulation, pythonfmu): a thin wrapper of
PlatformStepper, built by ``cosim build-fmus`` for the DOFs listed in
``resources/platform.json``; the kernel package ``ssi_kernel`` (stepper, speed profiles,
unbalance force, slave base) travels whole and unmodified beside this module as
``<module>_kernel``.

Variables (physical ports q = w, u [m], phi [rad], or six DOFs ux, uy, uz [m], rx, ry, rz
[rad], the DOFs of the build; the stepper runs on them with the scaling length 1, so that
phiL = phi and f_phiL = the moment):
  parameters m_r, J_r, e_r, h_r, m_f, J_f, h_f (the paper's data by default; six DOFs: the
           rigid platform's m_f, c_f_x.., I_f_xx.., m_r, r_x.., a_x, a_y, e_r, I_r_xx.., J_p,
           ssi_kernel.rigid_platform.PLATFORM6_PARAMETERS); profile
           (0 run-up eq. 21, 1 coast-down, 2 constant speed), beta0, t_E, omega0, t_hold;
           max_substep [s] of the rotor-force integration; coupling (0: soil force
           f + df tau over the step, 1: energy-conserving projection, see stepper);
           K_if[i,j], C_if[i,j] interface spring-dashpot carried by the platform;
           SJ[r,c] the soil's interface matrix (coupling = 1)
  inputs   f_q [N; N m for phi] force the platform applies to the soil (it feels -f), df_q [N/s] its
           rate (coupling 0); pf0_q, pf1_q, pf2_q the soil's projected force (coupling 1)
  outputs  q [m], v_q [m/s] (states: no direct feedthrough), omega_r [rad/s], psi [rad],
           fr_q [N] the unbalance force; pv0_q, pv1_q, pv2_q the projected velocity over
           the last step (coupling 1; the soil's input motion)

Misuse is logged with status error and the step returns fmi2Discard (see slavebase).
"""

import importlib
import json
import math
import os

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

try:
    from pythonfmu import DefaultExperiment
except ImportError:  # older pythonfmu
    DefaultExperiment = None

# the kernel ships whole beside this module, as the package <this module's name>_kernel
_KERNEL = __name__ + "_kernel"
FastSlave = importlib.import_module(_KERNEL + ".slavebase").FastSlave
_platform = importlib.import_module(_KERNEL + ".platform")
_speed = importlib.import_module(_KERNEL + ".speed")
_constants = importlib.import_module(_KERNEL + ".constants")
PlatformStepper = importlib.import_module(_KERNEL + ".platform_stepper").PlatformStepper
fmu_layout = importlib.import_module(_KERNEL + ".fmu_layout")
Platform = _platform.Platform
SSIError = importlib.import_module(_KERNEL + ".errors").SSIError
DOF_ORDER, FOREVER, DEFAULT_STEP = (_constants.DOF_ORDER, _constants.FOREVER,
                                    _constants.DEFAULT_STEP)
PORT_OF_DOF, DOF_OF_PORT = _constants.PORT_OF_DOF, _constants.DOF_OF_PORT
DOF6_ORDER = _constants.DOF6_ORDER
_rigid = importlib.import_module(_KERNEL + ".rigid_platform")
#: the parameters of this FMU (no scaling length: its ports are physical); six DOFs: the
#: rigid platform's parameters, then the profile's and the stepper's
FMU_PARAMETERS, FMU6_PARAMETERS = fmu_layout.fmu_parameters(False), fmu_layout.fmu_parameters(True)


class RotorPlatform(FastSlave):
    author = "ssi-cosim"
    description = ("Rigid rotor platform (Cazzani & Ruge 2013, eq. 19-25) with an unbalanced "
                   "rotor running up; exact stepping")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        with open(os.path.join(self.resources, "platform.json")) as fh:
            cfg = json.load(fh)
        self.six = any(PORT_OF_DOF[d] in cfg["dofs"] for d in DOF6_ORDER)
        order = DOF6_ORDER if self.six else DOF_ORDER
        self.ports = [PORT_OF_DOF[d] for d in order if PORT_OF_DOF[d] in cfg["dofs"]]
        self.dofs = [DOF_OF_PORT[p] for p in self.ports]  # the stepper's names
        n = self.n = len(self.dofs)
        params = FMU6_PARAMETERS if self.six else FMU_PARAMETERS
        layout = fmu_layout.PLATFORM6_LAYOUT if self.six else fmu_layout.PLATFORM_LAYOUT
        self.par = {name: float(cfg.get(name, default)) for name, default, _, _ in params}
        self.iparam = {"profile": int(cfg.get("profile", 0)), "coupling": 0}
        self.K_if = np.zeros((n, n))
        self.C_if = np.zeros((n, n))
        self.SJ = np.zeros((3 * n, 3 * n))
        self.inp = np.zeros(5 * n)  # f, df, pf0, pf1, pf2
        self.stepper = None
        self.time = 0.0
        if DefaultExperiment is not None:
            self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=250.0,
                                                        step_size=DEFAULT_STEP)
        # the variables of the layout table (ssi_kernel.fmu_layout: the native FMU's too)
        docs = {name: doc for name, _default, _unit, doc in params}
        first = {}
        for v in fmu_layout.variables(layout, self.ports, docs=docs, python=True):
            b, i, name = v["block"], v["index"], v["name"]
            first.setdefault(b, len(first))
            kw = {"causality": Fmi2Causality[v["causality"]],
                  "variability": Fmi2Variability[v["variability"]],
                  "description": v["description"]}
            if v["type"] == "Integer":  # profile, coupling
                self._ivar(Integer(name, start=self.iparam[name], getter=lambda: 0,
                                   setter=lambda value: None, **kw), name)
                continue
            if v["causality"] in ("input", "parameter"):
                start = self.par[name] if b == "PAR" else v["start"]
                kw.update(start=start, getter=lambda s=start: s, setter=lambda value: None)
            else:
                kw["getter"] = lambda: 0.0
            if b == "PAR":
                where = ("par", name)
            elif b in ("K_IF", "C_IF"):
                where = ("K_if" if b == "K_IF" else "C_if", i)
            elif b == "SJ":
                where = ("SJ", i)
            elif v["causality"] == "input":  # f, df, pf0, pf1, pf2
                where = ("in", (first[b] - first["F"]) * n + i)
            elif b in ("OMEGA_R", "PSI"):
                where = ("rotor", first[b] - first["OMEGA_R"])
            else:  # q, v, fr, pv0, pv1, pv2
                where = ("out", (first[b] - first["Q"]) * n + i)
            self._var(Real(name, **kw), where)
        self._build()

    def _out_position(self, kind, i):
        return i if kind == "out" else (6 * self.n + i if kind == "rotor" else -1)

    def _ivar(self, var, name):
        self._var(var, ("int", name))

    # ------------------------------------------------------------------ model
    def _build(self):
        """Platform, profile and stepper from the parameters; misuse is reported."""
        p = self.par
        try:
            if self.six:  # physical ports: rxL = rx with L = 1
                platform = _rigid.platform_from_parameters(p).scaled(1.0)
            else:
                platform = Platform(p["m_r"], p["J_r"], p["e_r"], p["h_r"], p["m_f"],
                                    p["J_f"], p["h_f"], 1.0)  # physical ports: phiL = phi
            prof_id = self.iparam["profile"]
            if prof_id == 0:
                profile = _speed.run_up(p["beta0"], p["t_E"], FOREVER)
            elif prof_id == 1:
                profile = _speed.coast_down(p["omega0"], p["beta0"], p["t_hold"], FOREVER)
            elif prof_id == 2:
                profile = _speed.constant(p["omega0"], FOREVER)
            else:
                raise _speed.ProfileError(f"profile = {prof_id} must be 0, 1 or 2")
            if self.iparam["coupling"] not in (0, 1):
                raise ValueError(f"coupling = {self.iparam['coupling']} must be 0 or 1")
            old = self.stepper
            self.stepper = PlatformStepper(platform, profile, self.dofs, K_if=self.K_if,
                                           C_if=self.C_if, SJ=self.SJ,
                                           max_substep=p["max_substep"])
            if old is not None:
                st = self.stepper
                st.q, st.v, st.t, st.d = old.q, old.v, old.t, old.d
            self.problems.pop("parameter", None)
            self._out = None
        except (SSIError, ValueError, np.linalg.LinAlgError) as exc:
            self._misuse("parameter", f"invalid parameters: {exc}")

    def _outputs(self):
        """``[q, v, fr, pv0, pv1, pv2, omega_r, psi]`` at the current time (cached)."""
        if self._out is None:
            st = self.stepper
            if st is None:
                self._out = np.zeros(6 * self.n + 2)
            else:
                t_end, F, _ = st.end_force
                if t_end != self.time:
                    F, _ = st.rotor_node(self.time, True)
                w, _, psi = st.profile.scalar_state(self.time)
                self._out = np.concatenate([st.q, st.v, F, st.d, [w, psi]])
        return self._out

    def _get_other(self, kind, i):
        if kind == "par":
            return self.par[i]
        if kind in ("K_if", "C_if", "SJ"):
            return getattr(self, kind).flat[i]
        return 0.0

    def _set_other(self, kind, i, value, name):
        if self.initialized:  # every parameter is fixed
            self._fixed_after_init(name, value)
            return
        if kind == "par":
            self.par[i] = float(value)
        elif kind in ("K_if", "C_if", "SJ"):
            getattr(self, kind).flat[i] = value
        else:
            return
        self._build()

    def get_integer(self, vrs):
        return [int(self.iparam[self._kind[vr][1]]) for vr in vrs]


    def _fixed_after_init(self, name, value):
        self.log(f"'{name}' is a fixed parameter: it cannot be set after initialization "
                 f"(value {value!r} ignored)", Fmi2Status.error)

    def set_integer(self, vrs, values):
        if self.initialized:
            for vr, val in zip(vrs, values):
                self._fixed_after_init(self.vars[vr].name, val)
            return
        for vr, val in zip(vrs, values):
            self.iparam[self._kind[vr][1]] = int(val)
        self._build()

    # ------------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.time = float(start_time)
        self._time_c = 0.0
        self._out = None
        if self.stepper is not None:
            self.stepper.t = self.time

    def do_step(self, current_time, step_size):
        if self._step_refused(current_time, step_size):
            return False
        n = self.n
        st = self.stepper
        before = st.save()
        st.t = self.time  # the platform's own time, not the host's
        with np.errstate(all="ignore"):  # an overflow is refused below, not printed
            st.step(step_size, self.inp[:n], self.inp[n:2 * n], self.iparam["coupling"],
                    self.inp[2 * n:])
        if not math.isfinite(sum(st.q.tolist()) + sum(st.v.tolist()) + sum(st.d.tolist())):
            st.restore(before)  # nothing changed
            self.log("step refused: the platform state would become non-finite (diverging "
                     "coupling?)", Fmi2Status.error)
            return False
        self._advance_time(step_size)
        st.t = self.time
        self._out = None
        return True

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        st = self.stepper
        return {"q": st.q.tolist() if st else [], "v": st.v.tolist() if st else [],
                "d": st.d.tolist() if st else [],
                "inp": self.inp.tolist(), "time": self.time, "time_c": self._time_c,
                "initialized": self.initialized,
                "par": dict(self.par), "iparam": dict(self.iparam), "K_if": self.K_if.tolist(),
                "C_if": self.C_if.tolist(), "SJ": self.SJ.tolist(), "problems": dict(self.problems)}

    def _set_fmu_state(self, state):
        changed = (state["par"] != self.par or state["iparam"] != self.iparam
                   or state["K_if"] != self.K_if.tolist() or state["C_if"] != self.C_if.tolist()
                   or state["SJ"] != self.SJ.tolist())
        self.par = dict(state["par"])
        self.iparam = dict(state["iparam"])
        self.K_if = np.array(state["K_if"], dtype=float).reshape(self.n, self.n)
        self.C_if = np.array(state["C_if"], dtype=float).reshape(self.n, self.n)
        self.SJ = np.array(state["SJ"], dtype=float).reshape(3 * self.n, 3 * self.n)
        if changed or self.stepper is None:
            self._build()
        self.inp = np.array(state["inp"], dtype=float)
        self.time = state["time"]
        self._time_c = state["time_c"]
        self.initialized = state["initialized"]
        self.problems = dict(state["problems"])
        self._out = None
        if self.stepper is not None:
            self.stepper.q = np.array(state["q"], dtype=float)
            self.stepper.v = np.array(state["v"], dtype=float)
            self.stepper.d = np.array(state["d"], dtype=float)
            self.stepper.t = self.time

