"""A converged reference solution that shares nothing with the co-simulation's
discretization.

The coupled linear system ``z' = Ac z + Bc f_rotor(t)`` (:mod:`cosim.coupled`) is solved
by the exact modal integrator of :mod:`cosim.monolithic` at a step ``h_ref`` far below
the communication step, and reported on the communication grid.  Its only approximation
is the cubic Hermite representation of the analytic rotor force on steps of ``h_ref``,
with an error that falls like ``h_ref^4`` (about ``(omega_r h_ref)^4 / 384``).
:func:`converged_reference` runs ``h_ref`` and ``h_ref / 2`` and returns the finer run
with the Richardson estimate of its error, ``max |q(h_ref) - q(h_ref/2)| / 15`` (over the
grid, relative to the peak of each DOF).  The estimate itself is checked against
``scipy.integrate.solve_ivp`` with the analytic force in the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ssi_kernel.platform import Platform
from ssi_kernel.speed import SpeedProfile

from .grid import output_every
from .monolithic import simulate_monolithic
from .results import RunResult


@dataclass
class Reference:
    """A converged reference run on a given output grid.

    Attributes
    ----------
    run : RunResult
        Rows every ``output_step``; peaks over every step of ``step``.
    step : float
        ``h_ref`` [s] of the returned (finer) run.
    error : dict
        Estimated relative error of each DOF's history (max over the grid / peak).
    """

    run: RunResult
    step: float
    error: dict


def reference_step(output_step: float, omega_max: float, tol: float) -> float:
    """The largest ``output_step / m`` (m integer) with ``(omega_max h)^4 / 384 <= tol``."""
    h = (384.0 * tol) ** 0.25 / max(omega_max, 1e-9)
    return output_step / max(1, math.ceil(output_step / h - 1e-9))


def converged_reference(model, platform: Platform, profile: SpeedProfile,
                        output_step: float, *, tol: float = 1e-10) -> Reference:
    """Reference on the grid ``output_step`` [s] (see module docstring).

    Parameters
    ----------
    model : soil_fmu.model.SoilModel
    platform : Platform
    profile : SpeedProfile
    output_step : float
        The communication step [s] of the run to be checked.
    tol : float
        Target relative error of the rotor force's representation.

    Returns
    -------
    Reference
    """
    output_every(output_step, output_step)  # validates the step
    h = reference_step(output_step, profile.max_speed(), tol)
    coarse = simulate_monolithic(model, platform, profile, h, output_step=output_step)
    fine = simulate_monolithic(model, platform, profile, h / 2, output_step=output_step)
    err = {}
    for i, d in enumerate(fine.dofs):
        peak = max(np.abs(fine.q[:, i]).max(), 1e-300)
        err[d] = float(np.abs(coarse.q[:, i] - fine.q[:, i]).max() / 15.0 / peak)
    return Reference(fine, h / 2, err)


def history_errors(run: RunResult, ref: RunResult) -> dict:
    """Relative errors of ``run`` against ``ref`` on the same grid, per DOF.

    Returns
    -------
    dict
        DOF -> ``(peak error, history error)``: ``| max|q| - max|q_ref| | / max|q_ref|``
        and ``max |q - q_ref| / max|q_ref|`` over the rows.
    """
    if run.q.shape != ref.q.shape or not np.allclose(run.t, ref.t, rtol=0, atol=1e-9):
        raise ValueError("the run and the reference are not on the same output grid")
    out = {}
    for i, d in enumerate(ref.dofs):
        peak = np.abs(ref.q[:, i]).max()
        out[d] = (float(abs(np.abs(run.q[:, i]).max() - peak) / peak),
                  float(np.abs(run.q[:, i] - ref.q[:, i]).max() / peak))
    return out
