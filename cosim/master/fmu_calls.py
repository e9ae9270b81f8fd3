"""The FMI functions of an FMU side as plain C calls on addresses (the chunk loops), the
addresses from :class:`cosim.fmi.Slave` (the master's only contact with fmpy).

:class:`cosim.fmi.Port` calls go through the adapter's prototypes, which convert ctypes arrays
on every call.  The chunk loops of the algorithms (``run_chunk``) call the same
functions through prototypes that take plain addresses, so outputs land straight in the
rows of a chunk's arrays and inputs are read from there: about 0.55 us per call
against 0.85 us (``bench/cosim_speed.py``).
"""

from __future__ import annotations

import ctypes
from ctypes import CFUNCTYPE, c_double, c_int, c_size_t, c_uint, c_void_p

_VEC = CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)
_STEP = CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)


class Calls:
    """``get(vr, n, address)``, ``set(vr, n, address)`` and ``step(t, h)`` of one FMU
    instance (:class:`cosim.fmi.Slave`), returning the fmi2Status (0: OK)."""

    def __init__(self, slave):
        self.slave = slave
        self.c = slave.component
        #: the functions' addresses (for a loop in C: cosim/master/c/ecp_loop.c)
        self.addr = {k: slave.address(f) for k, f in (("get", "fmi2GetReal"),
                                                      ("set", "fmi2SetReal"),
                                                      ("step", "fmi2DoStep"))}
        self._get = _VEC(self.addr["get"])
        self._set = _VEC(self.addr["set"])
        self._step = _STEP(self.addr["step"])
        self._keep = []

    def refs(self, names) -> tuple[int, int]:
        """``(address, count)`` of a value-reference array for ``names`` (kept alive)."""
        arr = (c_uint * len(names))(*[self.slave.vr(nm) for nm in names])
        self._keep.append(arr)
        return ctypes.addressof(arr), len(names)

    def log(self) -> str:
        return " | ".join(self.slave.messages[-3:]) or "no log message"


class ChunkCalls:
    """Base of an algorithm's chunk-loop state for a pair of FMU sides: :meth:`of` builds
    it once per pair and keeps it on the soil side; ``self.s``, ``self.p`` are the
    two sides' :class:`Calls`."""

    s: Calls
    p: Calls

    @classmethod
    def of(cls, soil, plat):
        attr = f"_chunk_{cls.__name__}"
        fast = getattr(soil, attr, None)
        if fast is None or fast.p.slave is not plat.slave:
            fast = cls(soil, plat)
            setattr(soil, attr, fast)
        return fast

    def rewind(self, m: int, done: int, times, err: str) -> str:
        """After a refused step of a chunk of ``m``: the slaves' grids end at the last
        step done; the message with the FMUs' last log lines."""
        for calls in (self.s, self.p):
            t0, hh, k = calls.slave._grid
            calls.slave._grid = (t0, hh, k - (m - done))
        return f"{err} at t = {times[done]:.6g} s: {self.s.log()} | {self.p.log()}"
