"""A command's work, estimated before it starts, and the refusal of what is absurd here.

A typo in a step or an end time (``--t-end 1e9``, ``--step 1e-9``), a sweep of a billion
cases, a fit of order 60 on 41 frequencies or a 100,000-row table would otherwise run for
days or fill the disk with no warning.  Each estimate uses costs measured on the 2-core
machines here (2026-12-17; a faster machine only makes the estimate pessimistic):

==========================================  ==========================================
monolithic step, at rest (modal recursion)  0.03 us per coupled state (the paper's
                                            planar model, 28 states: 0.8 us)
monolithic step, rotor spinning (J_p > 0)   that plus 0.3 ns per coupled state squared
                                            (the six-DOF stratum, 86 states: 4.6 us), and
                                            once per run 50 us per coupled state squared
                                            (the interpolant in the speed: 0.37 s there)
co-simulation step, native FMUs (ecp)       6 us plus 1.8 ns per soil state squared
                                            (planar 7 us, six DOFs 16 us)
co-simulation step, Python FMUs             45 us plus the same
results row (15 columns, ``%.10g``)         250 bytes
one vector fit of one order and block       0.1 s per 40 frequencies
==========================================  ==========================================

(2026-12-25: ``python bench/spinning.py``, ``python bench/six_dof_cost.py``.)  Without a
model the step costs are those of the paper's planar model.

A run is refused when it would take more than :data:`MAX_SECONDS` or write more than
:data:`MAX_BYTES` (or more than the free space of the output's disk); the message gives
the estimate and the option that allows it anyway (``--allow-large``).
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

from ssi_kernel.errors import SSIError

#: per-step costs (module docstring): a base, per coupled state (monolithic) and per
#: state squared (monolithic with a spinning rotor: coupled states; co-simulation: the
#: soil FMU's states)
SECONDS_PER_STEP = {"monolithic": 0.0, "native": 6e-6, "python": 45e-6}
SECONDS_PER_STATE = 0.03e-6
SECONDS_PER_STATE2 = {"monolithic": 0.3e-9, "native": 1.8e-9, "python": 1.8e-9}
#: once per monolithic run with a spinning rotor, per coupled state squared
SPIN_SECONDS_PER_STATE2 = 50e-6
#: the paper's planar model (3 DOFs, 22 states), when no model is given
DEFAULT_SIZE = (3, 22)
BYTES_PER_ROW = 250
SECONDS_PER_FIT = 0.1  # one order of one block, per 40 frequencies
#: what a command may cost without --allow-large
MAX_SECONDS = 3600.0
MAX_BYTES = 5e9


class TooLarge(SSIError):
    """A command whose estimated work is absurd for this machine."""


def _human_time(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 172800:
        return f"{s / 3600:.0f} h"
    return f"{s / 86400:.3g} days"


def _human_bytes(b: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= size:
            return f"{b / size:.3g} {unit}"
    return f"{b:.0f} bytes"


def _free_bytes(path) -> float:
    p = Path(path).resolve()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return float(shutil.disk_usage(p).free)
    except OSError:
        return math.inf


def step_seconds(kind: str, n_dofs: int | None = None, n_states: int | None = None,
                 spinning: bool = False) -> float:
    """The cost of one step [s] on these machines (module docstring).

    Parameters
    ----------
    kind : {"monolithic", "native", "python"}
        The monolithic solver, or the co-simulation with native or Python FMUs.
    n_dofs, n_states : int, optional
        The soil model's DOFs and states (default :data:`DEFAULT_SIZE`).
    spinning : bool
        Monolithic: the rotor spins (``J_p > 0``) and the speed changes.

    Returns
    -------
    float
        Seconds per step.
    """
    n, nx = DEFAULT_SIZE if n_dofs is None else (n_dofs, n_states)
    if kind == "monolithic":
        N = 2 * n + nx
        return SECONDS_PER_STATE * N + (SECONDS_PER_STATE2["monolithic"] * N * N
                                        if spinning else 0.0)
    return SECONDS_PER_STEP[kind] + SECONDS_PER_STATE2[kind] * nx * nx


def setup_seconds(kind: str, n_dofs: int, n_states: int, spinning: bool = False) -> float:
    """The cost [s] of a run before its first step beyond the usual (module docstring):
    a monolithic run with a spinning rotor builds its interpolant in the speed."""
    N = 2 * n_dofs + n_states
    return SPIN_SECONDS_PER_STATE2 * N * N if kind == "monolithic" and spinning else 0.0


def check_run(what: str, steps: float, kind: str, rows: float = 0.0, output=None,
              cases: int = 1, workers: int = 1, allow: bool = False,
              per_step: float | None = None, setup: float = 0.0) -> dict:
    """The estimate of ``cases`` runs of ``steps`` steps each (``kind``: monolithic,
    native or python; ``per_step`` [s], default :func:`step_seconds` of the paper's
    model; ``setup`` [s] once per run, :func:`setup_seconds`) writing ``rows`` rows to
    ``output``; raises :class:`TooLarge` if it exceeds the limits and ``allow`` is false.
    Returns the estimate (``seconds``, ``bytes``)."""
    per_step = step_seconds(kind) if per_step is None else per_step
    seconds = (steps * per_step + setup) * cases / max(workers, 1)
    size = rows * BYTES_PER_ROW
    free = _free_bytes(output) if output is not None and size else math.inf
    problems = []
    if seconds > MAX_SECONDS:
        problems.append(f"about {_human_time(seconds)} of work ({steps * cases:.3g} steps "
                        f"at {per_step * 1e6:.2g} us each"
                        + (f" on {workers} workers" if workers > 1 else "") + ")")
    if size > min(MAX_BYTES, free):
        problems.append(f"{rows:.3g} rows ({_human_bytes(size)}"
                        + (f", more than the {_human_bytes(free)} free there"
                           if size > free else "") + ")")
    if problems and not allow:
        raise TooLarge(f"{what} would be " + " and ".join(problems) + "; refused (the "
                       f"limits: {_human_time(MAX_SECONDS)}, {_human_bytes(MAX_BYTES)}). "
                       "Change the step, the end time or the output step, or pass "
                       "--allow-large to run it anyway")
    return {"seconds": seconds, "bytes": size}


def check_fit(n_frequencies: int, max_order: int, blocks: int, allow: bool = False) -> float:
    """The estimated time [s] of fitting ``blocks`` blocks of a table of ``n_frequencies``
    rows up to order ``max_order`` (the nested fits of orders 1..M cost about M^2 / 2
    single fits); raises :class:`TooLarge` above :data:`MAX_SECONDS` unless ``allow``."""
    seconds = SECONDS_PER_FIT * (n_frequencies / 40) * blocks * max_order * (max_order + 1) / 2
    if seconds > MAX_SECONDS and not allow:
        raise TooLarge(f"the fit of {n_frequencies} frequencies up to order {max_order} "
                       f"would take about {_human_time(seconds)}; refused. Thin the table "
                       "or lower the order, or pass --allow-large to run it anyway")
    return seconds


def workers_default() -> int:
    return os.cpu_count() or 1
