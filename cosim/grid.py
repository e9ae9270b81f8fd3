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
        raise SimulationError(
            f"the step h = {step:g} s does not divide the run length {t_end:g} s; choose "
            f"e.g. h = {t_end / max(n, 1):.6g} s")
    return int(n)


def output_every(output_step: float | None, step: float) -> int:
    """Output every k-th step for an output step [s] that is a multiple of ``step``."""
    every = 1 if output_step is None else round(output_step / step)
    if every < 1 or abs(every * step - (output_step or step)) > 1e-9 * step:
        raise SimulationError(
            f"output step {output_step!r} s must be a positive multiple of the step "
            f"{step:g} s")
    return every
