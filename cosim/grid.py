"""The time grid of a run: the number of steps and the output thinning, checked once
for the monolithic solver and the co-simulation master alike."""

from __future__ import annotations

import math

from ssi_kernel.errors import SSIError


class SimulationError(SSIError, RuntimeError):
    """A run that cannot be carried out (unstable system, bad step, ...)."""


def step_count(step: float, t_end: float) -> int:
    """Number of steps of ``step`` [s] in ``t_end`` [s]; the step must divide the run."""
    if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
        raise SimulationError(f"step h = {step!r} s must be a positive number")
    if not (math.isfinite(t_end) and t_end > 0):
        raise SimulationError(f"end time {t_end!r} s must be positive")
    if step > t_end:
        raise SimulationError(f"step h = {step:g} s is longer than the run ({t_end:g} s)")
    n = round(t_end / step)
    if abs(n * step - t_end) > 1e-9 * t_end:
        near = next((h for h in round_steps(step, step / 100) if _divides(h, t_end)),
                    t_end / max(n, 1))
        raise SimulationError(
            f"the step h = {step:.10g} s does not divide the run length {t_end:g} s; choose "
            f"e.g. h = {near:.10g} s")
    return int(n)


def _divides(h: float, t_end: float) -> bool:
    n = round(t_end / h)
    return n >= 1 and abs(n * h - t_end) <= 1e-9 * t_end


#: the mantissas of round steps (times powers of ten)
MANTISSAS = (1.0, 2.0, 2.5, 4.0, 5.0)


def round_steps(below: float, above: float = 1e-6) -> list[float]:
    """The round steps ``{1, 2, 2.5, 4, 5} x 10^k`` in ``[above, below]``, largest first."""
    out = []
    for e in range(int(math.floor(math.log10(above))) - 1, int(math.ceil(math.log10(below))) + 1):
        for m in MANTISSAS:
            h = m * 10.0 ** e
            if above <= h <= below * (1 + 1e-12):
                out.append(h)
    return sorted(set(out), reverse=True)


def output_every(output_step: float | None, step: float) -> int:
    """Output every k-th step for an output step [s] that is a multiple of ``step``."""
    every = 1 if output_step is None else round(output_step / step)
    if every < 1 or abs(every * step - (output_step or step)) > 1e-9 * step:
        raise SimulationError(
            f"output step {output_step!r} s must be a positive multiple of the step "
            f"{step:g} s")
    return every
