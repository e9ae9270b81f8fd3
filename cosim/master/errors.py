"""Errors of the co-simulation master."""

from __future__ import annotations

from ssi_kernel.errors import SSIError


class CosimError(SSIError, RuntimeError):
    """A co-simulation that cannot run (bad set-up, FMUs that do not fit)."""


class CosimDiverged(CosimError):
    """A co-simulation that diverged; the rows up to ``time`` [s] were kept.

    Attributes
    ----------
    time : float
        Time [s] up to which the results were written.
    residual : float
        Interface energy residual [J] at that time.
    """

    def __init__(self, msg: str, time: float, residual: float):
        super().__init__(msg)
        self.time = time
        self.residual = residual
