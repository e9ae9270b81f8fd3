"""Low-level access to an FMI 2.0 co-simulation FMU on top of fmpy's ``FMU2Slave``.

:class:`Slave` loads an FMU, resolves variable names once and binds *ports* (fixed lists
of real variables) to preallocated ctypes arrays; set/get of a port and doStep call the
FMU's C functions directly (fmpy's ``_functions`` table), without fmpy's per-call
argument conversion, logging hooks and exception wrapping, which dominate the cost of a
tight co-simulation loop.  A status other than OK raises :class:`FMUError` carrying the
FMU's last log messages.
"""

from __future__ import annotations

import ctypes
import shutil
from pathlib import Path

import numpy as np

from ssi_kernel.errors import SSIError

STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}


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


def _binaries_folder() -> str:
    from fmpy import platform

    return platform


def _shared_suffix() -> str:
    from fmpy import sharedLibraryExtension

    return sharedLibraryExtension


class Slave:
    """One instance of a co-simulation FMU."""

    def __init__(self, fmu_path, instance_name: str = "instance", *, unzip_dir=None,
                 logging: bool = True):
        global FMU_LOADED
        FMU_LOADED = True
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
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self._vars = {v.name: v for v in self.md.modelVariables}
        try:
            self.fmu.instantiate(loggingOn=logging, callbacks=cb)
        except Exception as exc:
            raise FMUError(f"{self.path.name}: instantiation failed ({exc}); log: "
                           f"{' | '.join(self.messages) or 'none'}") from None
        self._c = self.fmu.component
        if "pythonfmu" in (self.md.generationTool or "").lower():
            from . import pythonfmu_exit

            binary = Path(self.dir) / "binaries" / _binaries_folder() / (
                self.md.coSimulation.modelIdentifier + _shared_suffix())
            if binary.exists():  # its safe exit (cosim/pythonfmu_exit.py)
                pythonfmu_exit.register(self.fmu.dll, binary)
        fn = self.fmu._functions
        self._set_real = fn["fmi2SetReal"]
        self._get_real = fn["fmi2GetReal"]
        self._do_step = fn["fmi2DoStep"]
        self._get_state = fn["fmi2GetFMUstate"]
        self._set_state = fn["fmi2SetFMUstate"]
        self._free_state = fn["fmi2FreeFMUstate"]
        self._state = fmi2FMUstate()
        self._grid = (0.0, 0.0, 0)  # communication points t0 + k h (no summed round-off)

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
