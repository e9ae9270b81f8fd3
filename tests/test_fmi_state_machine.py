"""The native FMUs' FMI 2.0 state machine against the standard's tables, call by call.

FMI 2.0.4, section 3.2.3 (Model Exchange) and 4.2.4 (Co-Simulation) say in which state
each ``fmi2`` function may be called.  ``STANDARD`` below transcribes them for the states
these FMUs reach (a step is synchronous and a refused one is rolled back: no Step In
Progress, Step Failed, Step Canceled or Error).  A ctypes host drives a fresh instance of
each native FMU (soil and platform, planar) into every state of each interface by legal
calls, calls one function there with valid arguments, and reads the FMU's log: a call the
table forbids must be refused with fmi2Error and a message naming the function and the
state; a call it allows must not be refused by the state machine (and return fmi2OK,
but for the status queries that have nothing to report).
"""

from __future__ import annotations

import ctypes
import zipfile
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import pytest
from conftest import network_model
from fmpy import read_model_description

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.master import platform_parameters
from cosim.nativebuild import find_compiler
from ssi_kernel.platform import Platform
from ssi_kernel.speed import run_up

pytestmark = pytest.mark.skipif(find_compiler() is None,
                                reason="no C compiler: no native FMU to test")

INST, INIT, EVENT, CONT, STEP, TERM = ("Instantiated", "Initialization Mode", "Event Mode",
                                       "Continuous-Time Mode", "Step Complete", "Terminated")
ME_STATES = (INST, INIT, EVENT, CONT, TERM)
CS_STATES = (INST, INIT, STEP, TERM)
ALL = set(ME_STATES) | set(CS_STATES)
GET = {INIT, EVENT, CONT, STEP, TERM}  # the getters: initialized or terminated

#: per function, the states in which the standard allows it (ME and CS states in one set:
#: their names differ but for Instantiated, Initialization Mode and Terminated), and the
#: interfaces that have it
STANDARD = {
    "fmi2SetDebugLogging": (ALL, "me cs"),
    "fmi2SetupExperiment": ({INST}, "me cs"),
    "fmi2EnterInitializationMode": ({INST}, "me cs"),
    "fmi2ExitInitializationMode": ({INIT}, "me cs"),
    "fmi2Terminate": ({EVENT, CONT, STEP}, "me cs"),
    "fmi2Reset": (ALL, "me cs"),
    "fmi2GetReal": (GET, "me cs"),
    "fmi2GetInteger": (GET, "me cs"),
    "fmi2GetBoolean": (GET, "me cs"),
    "fmi2GetString": (GET, "me cs"),
    "fmi2SetReal": ({INST, INIT, EVENT, CONT, STEP}, "me cs"),
    "fmi2SetInteger": ({INST, INIT, EVENT, STEP}, "me cs"),
    "fmi2SetBoolean": ({INST, INIT, EVENT, STEP}, "me cs"),
    "fmi2SetString": ({INST, INIT, EVENT, STEP}, "me cs"),
    "fmi2GetFMUstate": (ALL, "me cs"),
    "fmi2SetFMUstate": (ALL, "me cs"),
    "fmi2FreeFMUstate": (ALL, "me cs"),
    "fmi2SerializedFMUstateSize": (ALL, "me cs"),
    "fmi2SerializeFMUstate": (ALL, "me cs"),
    "fmi2DeSerializeFMUstate": (ALL, "me cs"),
    "fmi2GetDirectionalDerivative": (GET, "me cs"),
    "fmi2EnterEventMode": ({EVENT, CONT}, "me"),
    "fmi2NewDiscreteStates": ({EVENT}, "me"),
    "fmi2EnterContinuousTimeMode": ({EVENT}, "me"),
    "fmi2CompletedIntegratorStep": ({CONT}, "me"),
    "fmi2SetTime": ({EVENT, CONT}, "me"),
    "fmi2SetContinuousStates": ({CONT}, "me"),
    "fmi2GetDerivatives": ({EVENT, CONT, TERM}, "me"),
    "fmi2GetEventIndicators": ({INIT, EVENT, CONT, TERM}, "me"),
    "fmi2GetContinuousStates": ({INIT, EVENT, CONT, TERM}, "me"),
    "fmi2GetNominalsOfContinuousStates": ({INST, EVENT, CONT, TERM}, "me"),
    "fmi2SetRealInputDerivatives": ({INST, INIT, STEP}, "cs"),
    "fmi2GetRealOutputDerivatives": ({STEP, TERM}, "cs"),
    "fmi2DoStep": ({STEP}, "cs"),
    "fmi2CancelStep": (set(), "cs"),  # Step In Progress only, which a synchronous step never is
    "fmi2GetStatus": ({STEP, TERM}, "cs"),
    "fmi2GetRealStatus": ({STEP, TERM}, "cs"),
    "fmi2GetIntegerStatus": ({STEP, TERM}, "cs"),
    "fmi2GetBooleanStatus": ({STEP, TERM}, "cs"),
    "fmi2GetStringStatus": ({STEP, TERM}, "cs"),
}
#: allowed, but with nothing to report (no asynchronous step): fmi2Error with a message
NOTHING_TO_REPORT = {"fmi2GetStatus", "fmi2GetIntegerStatus", "fmi2GetStringStatus"}
OK, ERROR = 0, 3
LOGGER = ctypes.CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", c_void_p), ("freeMemory", c_void_p),
                ("stepFinished", c_void_p), ("componentEnvironment", c_void_p)]


class EventInfo(ctypes.Structure):
    _fields_ = [("newDiscreteStatesNeeded", c_int), ("terminateSimulation", c_int),
                ("nominalsOfContinuousStatesChanged", c_int),
                ("valuesOfContinuousStatesChanged", c_int), ("nextEventTimeDefined", c_int),
                ("nextEventTime", c_double)]


class Host:
    """A bare ctypes host of one native FMU (its linux64 binary)."""

    def __init__(self, fmu: Path, dest: Path):
        with zipfile.ZipFile(fmu) as z:
            z.extractall(dest)
        md = read_model_description(str(fmu))
        self.guid = md.guid.encode()
        self.uri = (dest / "resources").as_uri().encode()
        (so,) = (dest / "binaries").glob("linux64/*.so")
        self.lib = ctypes.CDLL(str(so))
        self.nx = md.numberOfContinuousStates
        self.vr_in = next(v.valueReference for v in md.modelVariables
                          if v.causality == "input")
        self.vr_out = next(v.valueReference for v in md.modelVariables
                           if v.causality == "output")
        self.log: list[tuple[int, str]] = []
        self._logger = LOGGER(lambda env, name, status, cat, msg:
                              self.log.append((status, msg.decode())))
        self.callbacks = Callbacks(self._logger, None, None, None, None)
        self.lib.fmi2Instantiate.restype = c_void_p
        self.lib.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p,
                                             POINTER(Callbacks), c_int, c_int]
        for name in STANDARD:
            getattr(self.lib, name).restype = c_int
        self.lib.fmi2FreeInstance.argtypes = [c_void_p]

    def instantiate(self, interface: str) -> int:
        c = self.lib.fmi2Instantiate(b"probe", 0 if interface == "me" else 1, self.guid,
                                     self.uri, byref(self.callbacks), 0, 1)
        assert c, self.log
        return c

    def enter(self, interface: str, state: str) -> int:
        """A new instance driven into ``state`` by the calls the standard prescribes."""
        lib, c = self.lib, c_void_p(self.instantiate(interface))
        path = [lambda: lib.fmi2SetupExperiment(c, 0, c_double(0), c_double(0), 0, c_double(0)),
                lambda: lib.fmi2EnterInitializationMode(c),
                lambda: lib.fmi2ExitInitializationMode(c)]
        steps = {INST: 0, INIT: 2, EVENT: 3, STEP: 3, CONT: 3, TERM: 3}[state]
        for call in path[:steps]:
            assert call() == OK, self.log
        if state == CONT:
            assert lib.fmi2EnterContinuousTimeMode(c) == OK, self.log
        if state == TERM:
            assert lib.fmi2Terminate(c) == OK, self.log
        return c

    def call(self, name: str, c) -> int:
        """``name`` with valid arguments (a state of the instance where one is needed)."""
        lib = self.lib
        f = getattr(lib, name)
        vin, vout = (c_uint * 1)(self.vr_in), (c_uint * 1)(self.vr_out)
        one, buf = (c_double * 1)(0.0), (c_double * max(self.nx, 1))()
        state, size = c_void_p(), c_size_t()
        if name in ("fmi2SetFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
                    "fmi2DeSerializeFMUstate"):
            assert lib.fmi2GetFMUstate(c, byref(state)) == OK, self.log
            assert lib.fmi2SerializedFMUstateSize(c, state, byref(size)) == OK, self.log
        calls = {
            "fmi2SetDebugLogging": lambda: f(c, 1, c_size_t(0), None),
            "fmi2SetupExperiment": lambda: f(c, 0, c_double(0), c_double(0), 0, c_double(0)),
            "fmi2GetReal": lambda: f(c, vout, c_size_t(1), one),
            "fmi2SetReal": lambda: f(c, vin, c_size_t(1), one),
            "fmi2GetFMUstate": lambda: f(c, byref(state)),
            "fmi2SetFMUstate": lambda: f(c, state),
            "fmi2FreeFMUstate": lambda: f(c, byref(c_void_p())),
            "fmi2SerializedFMUstateSize": lambda: f(c, state, byref(size)),
            "fmi2GetDirectionalDerivative": lambda: f(c, vout, c_size_t(1), vin, c_size_t(1),
                                                      (c_double * 1)(1.0), one),
            "fmi2NewDiscreteStates": lambda: f(c, byref(EventInfo())),
            "fmi2CompletedIntegratorStep": lambda: f(c, 1, byref(c_int()), byref(c_int())),
            "fmi2SetTime": lambda: f(c, c_double(0.0)),
            "fmi2SetContinuousStates": lambda: f(c, buf, c_size_t(self.nx)),
            "fmi2GetDerivatives": lambda: f(c, buf, c_size_t(self.nx)),
            "fmi2GetEventIndicators": lambda: f(c, None, c_size_t(0)),
            "fmi2GetContinuousStates": lambda: f(c, buf, c_size_t(self.nx)),
            "fmi2GetNominalsOfContinuousStates": lambda: f(c, buf, c_size_t(self.nx)),
            "fmi2SetRealInputDerivatives": lambda: f(c, vin, c_size_t(1), (c_int * 1)(1), one),
            "fmi2GetRealOutputDerivatives": lambda: f(c, None, c_size_t(0), None, None),
            "fmi2DoStep": lambda: f(c, c_double(0.0), c_double(1e-3), 1),
            "fmi2GetStatus": lambda: f(c, 0, byref(c_int())),
            "fmi2GetRealStatus": lambda: f(c, 2, byref(c_double())),  # LastSuccessfulTime
            "fmi2GetIntegerStatus": lambda: f(c, 0, byref(c_int())),
            "fmi2GetBooleanStatus": lambda: f(c, 3, byref(c_int())),  # fmi2Terminated
            "fmi2GetStringStatus": lambda: f(c, 0, byref(c_char_p())),
        }
        if name == "fmi2SerializeFMUstate":
            data = (ctypes.c_char * size.value)()
            status = f(c, state, data, size)
        elif name == "fmi2DeSerializeFMUstate":
            data = (ctypes.c_char * size.value)()
            assert lib.fmi2SerializeFMUstate(c, state, data, size) == OK, self.log
            new = c_void_p()
            status = f(c, data, size, byref(new))
            lib.fmi2FreeFMUstate(c, byref(new))
        elif name in ("fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetInteger",
                      "fmi2SetBoolean", "fmi2SetString"):
            status = f(c, None, c_size_t(0), None)
        elif name in calls:
            status = calls[name]()
        else:  # the transitions without arguments
            status = f(c)
        if state:
            lib.fmi2FreeFMUstate(c, byref(state))
        return status


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    d = tmp_path_factory.mktemp("state_machine")
    model = network_model(3, 2)[0]
    soil = build_soil_fmu(model, d / "Soil.fmu", backend="native")
    rotor = build_rotor_fmu(model.dofs, d / "Rotor.fmu",
                            platform_parameters(Platform(), run_up()), backend="native")
    return {"soil": Host(soil, d / "soil"), "platform": Host(rotor, d / "platform")}


def refusal(name: str, log) -> str | None:
    """The state machine's refusal of ``name`` in the log, if any."""
    for status, msg in log:
        if status == ERROR and (msg.startswith(f"{name} called ") or
                                msg.startswith(f"{name} is a ") or
                                msg.startswith(f"{name}: no asynchronous step is ever")):
            return msg
    return None


@pytest.mark.parametrize("kind", ["soil", "platform"])
def test_every_function_in_every_state_as_the_standard_says(hosts, kind):
    """Each of the 40 functions with an instance in each of the 5 Model Exchange and 4
    Co-Simulation states: 360 calls per FMU, refused exactly where the standard forbids."""
    host = hosts[kind]
    counts = {"allowed": 0, "refused": 0}
    for interface, states in (("me", ME_STATES), ("cs", CS_STATES)):
        for state in states:
            for name, (where, interfaces) in STANDARD.items():
                c = host.enter(interface, state)
                host.log.clear()
                status = host.call(name, c)
                refused = refusal(name, host.log)
                expect = interface in interfaces.split() and state in where
                what = f"{kind} {interface} {name} in {state}: status {status}, log {host.log}"
                if expect:
                    assert refused is None, what
                    assert status == (ERROR if name in NOTHING_TO_REPORT else OK), what
                    counts["allowed"] += 1
                else:
                    assert status == ERROR and refused is not None, what
                    assert state in refused or " is a " in refused or "ever" in refused, what
                    counts["refused"] += 1
                # a refusal changes nothing: the instance answers a call of its state
                assert host.lib.fmi2SetDebugLogging(c, 1, c_size_t(0), None) == OK
                host.lib.fmi2FreeInstance(c)
    # every function in every state (180 allowed, 180 refused per FMU, 2026-12-25)
    assert sum(counts.values()) == len(STANDARD) * (len(ME_STATES) + len(CS_STATES)) == 360


def test_a_refused_call_leaves_the_state_and_states_do_not_cross_interfaces(hosts):
    """Model Exchange: a second fmi2EnterContinuousTimeMode is refused and the instance is
    still in Continuous-Time Mode (fmi2CompletedIntegratorStep is taken); fmi2Terminate in
    Initialization Mode is refused and fmi2ExitInitializationMode then works.  An FMU
    state saved in Event Mode is refused by a Co-Simulation instance (no such state
    there); one saved in Instantiated is taken."""
    host, lib = hosts["soil"], hosts["soil"].lib
    c = host.enter("me", CONT)
    assert lib.fmi2EnterContinuousTimeMode(c) == ERROR
    flag = c_int()
    assert lib.fmi2CompletedIntegratorStep(c, 1, byref(flag), byref(flag)) == OK
    lib.fmi2FreeInstance(c)
    c = host.enter("me", INIT)
    assert lib.fmi2Terminate(c) == ERROR
    assert lib.fmi2ExitInitializationMode(c) == OK
    me_state = c_void_p()
    assert lib.fmi2GetFMUstate(c, byref(me_state)) == OK  # Event Mode
    early = host.enter("me", INST)
    inst_state = c_void_p()
    assert lib.fmi2GetFMUstate(early, byref(inst_state)) == OK
    cs = host.enter("cs", STEP)
    host.log.clear()
    assert lib.fmi2SetFMUstate(cs, me_state) == ERROR
    assert any("not a state of this FMU" in m for _, m in host.log), host.log
    assert lib.fmi2DoStep(cs, c_double(0.0), c_double(1e-3), 1) == OK  # still Step Complete
    assert lib.fmi2SetFMUstate(cs, inst_state) == OK
    assert lib.fmi2DoStep(cs, c_double(0.0), c_double(1e-3), 1) == ERROR  # Instantiated now
    for inst, st in ((c, me_state), (early, inst_state)):
        lib.fmi2FreeFMUstate(inst, byref(st))
    for inst in (c, early, cs):
        lib.fmi2FreeInstance(inst)
