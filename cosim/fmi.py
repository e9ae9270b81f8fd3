"""Low-level access to an FMI 2.0 co-simulation FMU: the master's one adapter to fmpy.

:class:`Slave` loads an FMU with fmpy's public API (``read_model_description``,
``extract``, ``FMU2Slave`` and its methods), resolves variable names once and binds
*ports* (fixed lists of real variables) to preallocated ctypes arrays; set/get of a port
and doStep call the FMU's C functions directly, through prototypes of our own on the
loaded library (``FMU2Slave.dll``), without fmpy's per-call argument conversion, logging
hooks and exception wrapping, which dominate the cost of a tight co-simulation loop.  A
status other than OK raises :class:`FMUError` carrying the FMU's last log messages.

``cosim/master`` reaches fmpy only through this module.  What it relies on of fmpy is
checked once (:func:`check_fmpy`): an fmpy whose parts moved gets a clear error naming
what is missing and the tested version (:data:`FMPY_TESTED`), not a traceback deep in a
run.  With a trace (:class:`Trace`, ``cosim simulate --trace-fmi FILE``) every FMI call
goes through fmpy's logging wrappers and is written with its arguments and status.
"""

from __future__ import annotations

import ctypes
import shutil
from pathlib import Path

import numpy as np

from ssi_kernel.errors import SSIError

from . import pythonfmu_exit

STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}
#: the fmpy release the adapter was tested with, and the range pyproject.toml admits
FMPY_TESTED = "0.3.32"
FMPY_RANGE = ">=0.3.20,<0.4"
#: what the adapter uses of fmpy: module -> names
FMPY_USES = {"fmpy": ("read_model_description", "extract", "calloc", "free"),
             "fmpy.fmi2": ("FMU2Slave", "fmi2CallbackFunctions", "fmi2CallbackLoggerTYPE",
                           "fmi2CallbackAllocateMemoryTYPE", "fmi2CallbackFreeMemoryTYPE",
                           "fmi2FMUstate", "fmi2Real", "fmi2ValueReference"),
             "fmpy.fmi1": ("FMICallException",)}
#: the attributes of an instantiated FMU2Slave it reads
FMPY_ATTRIBUTES = ("dll", "component")
#: the FMU2Slave methods it calls
FMPY_METHODS = ("instantiate", "setupExperiment", "enterInitializationMode",
                "exitInitializationMode", "terminate", "freeInstance", "setReal", "getReal",
                "setInteger", "getFMUstate", "setFMUstate", "freeFMUstate",
                "serializeFMUstate", "deSerializeFMUstate")


class FMUError(SSIError, RuntimeError):
    """An FMU call returned a status other than OK (the FMU's log is in the message)."""


class Port:
    """A fixed list of real variables bound to ctypes arrays for fast set/get."""

    def __init__(self, slave: Slave, names):
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        self.slave = slave
        self.names = list(names)
        self.n = len(self.names)
        self._vr = (fmi2ValueReference * self.n)(*[slave.vr(nm) for nm in self.names])
        self._buf = (fmi2Real * self.n)()
        self._np = np.ctypeslib.as_array(self._buf) if self.n else np.zeros(0)

    def set(self, values) -> None:
        if not self.n:
            return
        self._np[:] = values
        s = self.slave
        status = s._set_real(s._c, self._vr, self.n, self._buf)
        if status:
            s._raise("fmi2SetReal", status)

    def get(self) -> np.ndarray:
        if not self.n:
            return np.zeros(0)
        s = self.slave
        status = s._get_real(s._c, self._vr, self.n, self._buf)
        if status:
            s._raise("fmi2GetReal", status)
        return self._np.copy()


#: set once an FMU binary has been loaded into this process (see cosim.entry)
FMU_LOADED = False
pythonfmu_exit.install()  # any pythonfmu binary loaded, by whoever: a safe exit
_FMPY_CHECKED = False


def check_fmpy(modules=None) -> None:
    """Check that fmpy has what this adapter uses (:data:`FMPY_USES`, the FMU2Slave
    methods :data:`FMPY_METHODS`); raise :class:`FMUError` naming what is missing, the
    installed fmpy and the tested range otherwise.  ``modules`` (name -> module) replaces
    the imported ones (a test's stand-in)."""
    import importlib

    if modules is None:
        modules = {name: importlib.import_module(name) for name in FMPY_USES}
    missing = [f"{mod}.{name}" for mod, names in FMPY_USES.items() for name in names
               if not hasattr(modules[mod], name)]
    slave = getattr(modules["fmpy.fmi2"], "FMU2Slave", None)
    if slave is not None:
        missing += [f"FMU2Slave.{m}" for m in FMPY_METHODS if not hasattr(slave, m)]
    if missing:
        _fmpy_moved(getattr(modules["fmpy"], "__version__", "?"), missing)


def _fmpy_moved(version: str, missing) -> None:
    raise FMUError(f"fmpy {version} lacks what ssi-cosim's FMU adapter (cosim/fmi.py) "
                   f"uses: {', '.join(missing)}; the adapter was tested with fmpy "
                   f"{FMPY_TESTED}: install it (pip install 'fmpy{FMPY_RANGE}')")


class Trace:
    """Every FMI call of the instances given it, one line each, to ``path``: fmpy's own
    call log (function, arguments, status) for the calls through its wrappers, and the
    same form for the adapter's direct calls, which then go through fmpy's wrappers too.

    ``with Trace(path) as trace: simulate_cosim(..., trace=trace)``."""

    def __init__(self, path):
        self.path = Path(path)
        self._fh = None

    def __enter__(self):
        from soil_fmu.files import named

        try:
            self._fh = open(self.path, "w")
        except OSError as exc:
            raise named(exc, self.path) from exc
        self._fh.write("# FMI calls, one per line: [instance] function(arguments) -> status\n")
        return self

    def __exit__(self, *exc):
        if self._fh:
            self._fh.close()
        return False

    def logger(self, instance: str):
        """fmpy's ``fmiCallLogger`` for the instance named ``instance``."""
        def log(message: str) -> None:
            self._fh.write(f"[{instance}] {message}\n")
        return log


def _status(wrapper):
    """fmpy's wrapper of an FMI function, returning the fmi2Status (it raises on an
    error)."""
    from fmpy.fmi1 import FMICallException

    def call(*args):
        try:
            return wrapper(*args)
        except FMICallException as exc:
            return exc.status
    return call


def _prototypes() -> dict:
    """ctypes prototypes (argument and result types) of the FMI functions the adapter
    calls directly, from the FMI 2.0 header's signatures."""
    from ctypes import CFUNCTYPE, POINTER, c_double, c_int, c_size_t, c_uint, c_void_p

    vec = CFUNCTYPE(c_int, c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double))
    return {"fmi2SetReal": vec, "fmi2GetReal": vec,
            "fmi2DoStep": CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int),
            "fmi2GetFMUstate": CFUNCTYPE(c_int, c_void_p, POINTER(c_void_p)),
            "fmi2SetFMUstate": CFUNCTYPE(c_int, c_void_p, c_void_p),
            "fmi2FreeFMUstate": CFUNCTYPE(c_int, c_void_p, POINTER(c_void_p))}


class Slave:
    """One instance of a co-simulation FMU (``trace``: every FMI call written,
    :class:`Trace`)."""

    def __init__(self, fmu_path, instance_name: str = "instance", *, unzip_dir=None,
                 logging: bool = True, trace: Trace | None = None):
        global FMU_LOADED, _FMPY_CHECKED
        FMU_LOADED = True
        if not _FMPY_CHECKED:
            check_fmpy()
            _FMPY_CHECKED = True
        from fmpy import calloc, extract, free, read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            fmi2FMUstate,
        )

        self.path = Path(fmu_path)
        if not self.path.exists():
            raise FMUError(f"FMU {self.path} not found")
        self.md = read_model_description(str(self.path))
        self._own_dir = unzip_dir is None
        self.dir = extract(str(self.path)) if unzip_dir is None else str(unzip_dir)
        self.instance_name = instance_name
        self.messages: list[str] = []

        def log(env, instance, status, category, message):
            text = message.decode(errors="replace") if isinstance(message, bytes) else message
            self.messages.append(f"[{STATUS.get(status, status)}] {text}")
            del self.messages[:-50]

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb  # keep the ctypes callbacks alive
        self._log = log
        self.tracing = trace is not None
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name,
                             fmiCallLogger=trace.logger(instance_name) if trace else None)
        self._vars = {v.name: v for v in self.md.modelVariables}
        try:
            self.fmu.instantiate(loggingOn=logging, callbacks=cb)
        except Exception as exc:
            raise FMUError(f"{self.path.name}: instantiation failed ({exc}); log: "
                           f"{' | '.join(self.messages) or 'none'}") from None
        lost = [f"FMU2Slave().{a}" for a in FMPY_ATTRIBUTES if not hasattr(self.fmu, a)]
        if lost:
            import fmpy

            _fmpy_moved(getattr(fmpy, "__version__", "?"), lost)
        self._c = self.fmu.component
        # the direct calls: our prototypes on the library, or (tracing) fmpy's logging
        # wrappers, returning the status as the prototypes do
        proto = _prototypes()
        for attr, name in (("_set_real", "fmi2SetReal"), ("_get_real", "fmi2GetReal"),
                           ("_do_step", "fmi2DoStep"), ("_get_state", "fmi2GetFMUstate"),
                           ("_set_state", "fmi2SetFMUstate"),
                           ("_free_state", "fmi2FreeFMUstate")):
            setattr(self, attr, _status(getattr(self.fmu, name)) if self.tracing
                    else proto[name](self.address(name)))
        self._state = fmi2FMUstate()
        self._grid = (0.0, 0.0, 0)  # communication points t0 + k h (no summed round-off)

    def address(self, name: str) -> int:
        """The address of the FMU's C function ``name`` (``fmi2DoStep``, ...)."""
        return ctypes.cast(getattr(self.fmu.dll, name), ctypes.c_void_p).value

    @property
    def component(self) -> int:
        """The instance's fmi2Component (an address)."""
        return ctypes.c_void_p(self._c).value

    def _raise(self, what: str, status: int):
        log = " | ".join(self.messages[-4:]) or "no log message"
        raise FMUError(f"{self.path.name} ({self.instance_name}): {what} returned "
                       f"{STATUS.get(status, status)}: {log}")

    @property
    def time(self) -> float:
        """Current communication point [s]: ``t0 + k h`` on the grid of the last step size."""
        t0, h, k = self._grid
        return t0 + k * h

    @time.setter
    def time(self, t: float) -> None:
        self._grid = (float(t), 0.0, 0)

    # ------------------------------------------------------------------ variables
    def vr(self, name: str) -> int:
        try:
            return self._vars[name].valueReference
        except KeyError:
            raise FMUError(f"{self.path.name} has no variable '{name}'") from None

    def has(self, name: str) -> bool:
        return name in self._vars

    def port(self, names) -> Port:
        return Port(self, names)

    def set(self, values: dict) -> None:
        """Set reals and integers by name (convenience, not for the hot loop)."""
        for k, v in values.items():
            if k not in self._vars:
                raise FMUError(f"{self.path.name} has no variable '{k}'")
            if self._vars[k].type == "Integer":
                self._checked(self.fmu.setInteger, [self.vr(k)], [int(v)])
            else:
                self._checked(self.fmu.setReal, [self.vr(k)], [float(v)])

    def get(self, names) -> np.ndarray:
        return np.array(self._checked(self.fmu.getReal, [self.vr(k) for k in names]))

    def _checked(self, f, *args):
        try:
            return f(*args)
        except Exception as exc:
            raise FMUError(f"{self.path.name} ({self.instance_name}): {exc}; log: "
                           f"{' | '.join(self.messages[-4:]) or 'none'}") from None

    # ------------------------------------------------------------------ life cycle
    def initialize(self, start_time: float = 0.0, parameters: dict | None = None) -> None:
        self._checked(self.fmu.setupExperiment, None, start_time)
        if parameters:
            self.set(parameters)
        self._checked(self.fmu.enterInitializationMode)
        self._checked(self.fmu.exitInitializationMode)
        self.time = start_time

    def do_step(self, h: float) -> None:
        status = self._do_step(self._c, self.time, h, 1)
        if status:
            self._raise(f"fmi2DoStep(t = {self.time:.6g} s, h = {h:g} s)", status)
        t0, h0, k = self._grid
        self._grid = (t0, h, k + 1) if h == h0 else (t0 + k * h0, h, 1)

    def step_times(self, h: float, m: int) -> list[float]:
        """The start times of the next ``m`` steps of ``h`` on the grid ``t0 + k h``, and
        the grid advanced past them (for callers that call fmi2DoStep themselves)."""
        t0, h0, k = self._grid
        if h != h0:
            t0, k = t0 + k * h0, 0
        times = [t0 + (k + i) * h for i in range(m)]
        self._grid = (t0, h, k + m)
        return times

    def save(self):
        """Snapshot of the FMU state, replacing the previous one.

        The previous snapshot is freed first: pythonfmu does not reuse a state passed back
        to fmi2GetFMUstate and would leak it (about 2 kB per call, measured).
        """
        if self._state:
            self._free_state(self._c, ctypes.byref(self._state))
        status = self._get_state(self._c, ctypes.byref(self._state))
        if status:
            self._raise("fmi2GetFMUstate", status)
        return self._grid

    def restore(self, token) -> None:
        """Roll back to the snapshot of :meth:`save`; ``token`` is what it returned."""
        status = self._set_state(self._c, self._state)
        if status:
            self._raise("fmi2SetFMUstate", status)
        self._grid = token

    def serialize(self) -> bytes:
        self.save()
        return bytes(self.fmu.serializeFMUstate(self._state))

    def deserialize(self, data: bytes, token) -> None:
        """Set the state from :meth:`serialize`'s bytes; ``token`` is what :meth:`save`
        returned for it (the communication point)."""
        st = self.fmu.deSerializeFMUstate(data)
        self._checked(self.fmu.setFMUstate, st)
        self._checked(self.fmu.freeFMUstate, st)
        self._grid = token

    def close(self) -> None:
        try:
            if self._state:
                self._free_state(self._c, ctypes.byref(self._state))
            self.fmu.terminate()
            self.fmu.freeInstance()
        except Exception:  # closing a broken instance must not hide the first error
            pass
        if self._own_dir:
            shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
