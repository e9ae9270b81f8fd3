"""Common part of the two pythonfmu slaves: fast variable access and misuse bookkeeping.

Copied into each FMU's bundle (it needs pythonfmu, which the FMU embeds, and numpy).

Every registered variable gets a *kind* and an index: ``"in"`` values live in the array
``self.inp``, ``"out"`` values come from ``self._outputs()`` (an array computed once and
cached until the state or the inputs change); other kinds are handled by the subclass
(``_get_other`` / ``_set_other``).  ``get_real`` and ``set_real`` calls that touch only
outputs or only inputs take a fast path (the value references of a call are mapped once
to a slice).

Misuse is never raised as an exception (pythonfmu turns that into fmi2Fatal and the host
may crash): it is logged with status error and recorded in ``self.problems`` (kind ->
message); ``do_step`` then returns False, which the host sees as fmi2Discard with the
message.  A non-finite input value is ignored, and the next step is refused until that
input is set to a finite value (as the native FMUs do).  A step starts at the FMU's own
time (``self.time``, the start time plus the steps taken, summed with compensation as the
native core does): a ``current_time`` more than half a step from it is refused.  A step
that would make the state non-finite is refused and changes nothing (the state is restored).
"""

import math

import numpy as np
from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status


def _as_slice(idx):
    """A slice for consecutive indices (faster assignment), else the index list."""
    if idx == list(range(idx[0], idx[0] + len(idx))):
        return slice(idx[0], idx[0] + len(idx))
    return idx


class FastSlave(Fmi2Slave):
    """pythonfmu slave with kinds per value reference (see module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._kind = []  # per value reference: (kind, index)
        self._in_index = []
        self._out_index = []
        self._in_cache = {}  # value references of a setReal call -> input positions
        self._out_cache = {}  # value references of a getReal call -> output positions
        self.problems = {}  # kind ('input', 'parameter', 'state') -> message
        self.initialized = False
        self._out = None

    # ------------------------------------------------------------------ registration
    def _var(self, var, kind):
        self.register_variable(var, nested=False)
        self._kind.append(kind)
        k, i = kind
        self._in_index.append(i if k == "in" else -1)
        self._out_index.append(self._out_position(k, i))

    def _out_position(self, kind, i) -> int:
        """Position of an output kind in ``self._outputs()`` (-1: not an output)."""
        return i if kind == "out" else -1

    # ------------------------------------------------------------------ access
    def _outputs(self) -> np.ndarray:
        raise NotImplementedError

    def _inputs_changed(self) -> None:
        """Hook: the inputs were set (invalidate what depends on them)."""

    def _get_other(self, kind, i):
        raise NotImplementedError

    def _set_other(self, kind, i, value, name) -> None:
        raise NotImplementedError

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
            pos = self._out_index[vr]
            if pos >= 0:
                out.append(float(self._outputs()[pos]))
            elif kind == "in":
                out.append(float(self.inp[i]))
            else:
                out.append(float(self._get_other(kind, i)))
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
                for vr in vrs:
                    self.problems.pop(f"input {vr}", None)
            self._inputs_changed()
            return
        touched = False
        for vr, val in zip(vrs, values):
            kind, i = self._kind[vr]
            name = self.vars[vr].name
            if not math.isfinite(val):
                if kind == "in":
                    self._misuse(f"input {vr}", f"non-finite value {val!r} for '{name}' "
                                 "ignored; the next step is refused until it is set to a "
                                 "finite value")
                else:
                    self.log(f"non-finite value {val!r} for '{name}' refused",
                             Fmi2Status.error)
            elif kind == "in":
                self.inp[i] = val
                self.problems.pop(f"input {vr}", None)
                touched = True
            elif self._out_index[vr] >= 0:
                self.log(f"'{name}' is an output and cannot be set", Fmi2Status.warning)
            else:
                self._set_other(kind, i, val, name)
        if touched:
            self._inputs_changed()

    # ------------------------------------------------------------------ misuse
    def _misuse(self, kind, msg):
        self.problems[kind] = msg
        self.log(msg, Fmi2Status.error)

    #: a communication point counts as the FMU's time within this fraction of it (of 1 s),
    #: plus half the step
    TIME_TOL = 1e-9

    def _step_refused(self, current_time, step_size) -> bool:
        """Log and return True if a step must not be taken now."""
        if not self.initialized:
            self.log("doStep called before initialization (call enterInitializationMode and "
                     "exitInitializationMode first)", Fmi2Status.error)
            return True
        if not (math.isfinite(step_size) and step_size > 0):
            self.log(f"communication step {step_size!r} s must be positive", Fmi2Status.error)
            return True
        # the host's point names the FMU's time to the nearest half step (a host summing
        # t += h drifts from the compensated sum; a jump by a step or back is misuse)
        if not abs(current_time - self.time) <= (self.TIME_TOL * max(1.0, abs(self.time))
                                                  + 0.5 * step_size):
            self.log(f"doStep: the communication point {current_time!r} s is not the FMU's "
                     f"time {self.time!r} s (a step starts where the last one ended; use "
                     "fmi2SetFMUstate to go back)", Fmi2Status.error)
            return True
        if self.problems:
            self.log("step refused: " + "; ".join(self.problems.values()), Fmi2Status.error)
            return True
        return False

    def _advance_time(self, step_size) -> None:
        """``self.time += step_size`` with Kahan's compensation (the native core's sum)."""
        y = step_size - self._time_c
        t = self.time + y
        self._time_c = (t - self.time) - y
        self.time = t

    _time_c = 0.0

    def exit_initialization_mode(self):
        self.initialized = True
