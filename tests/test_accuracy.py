"""The accuracy of a plain importer's coupling at a step (cosim.accuracy), against whole
run-ups: the step declared in the FMUs and the SSP keeps the run-up's peaks within 1 %."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.accuracy import (
    accurate_step,
    peak_errors,
    round_steps,
    scheme_amplitudes,
    worst_peak_errors,
)
from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.master import platform_parameters, simulate_cosim
from cosim.reference import converged_reference, history_errors
from cosim.spectra import steady_state_from_model
from ssi_kernel.platform import Platform
from ssi_kernel.speed import run_up


@pytest.fixture(scope="module")
def case(stratum_vf):
    model, _ = stratum_vf
    return model, Platform(L=model.scaling_length), run_up()


def test_the_schemes_steady_response_tends_to_the_exact_one(case):
    """At small steps every scheme's steady amplitude tends to (K(i W) - W^2 J)^-1 F;
    Jacobi with zero-order hold is first order (the error halves with the step: 2.6 %,
    1.3 % at 0.2, 0.1 ms), the energy-conserving coupling 7e-7 off at 1 ms."""
    model, pl, _ = case
    w = np.array([100.0, 150.0])
    exact = steady_state_from_model(model, pl, w)
    errs = []
    for h in (2e-4, 1e-4):
        got = np.abs(scheme_amplitudes(model, pl, "jacobi-importer", h, w))
        errs.append(np.abs(got - exact).max() / exact.max())
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.05), errs
    ecp = np.abs(scheme_amplitudes(model, pl, "ecp", 1e-3, w))
    assert np.abs(ecp - exact).max() / exact.max() < 5e-6  # measured 7.0e-7 (2026-12-17)


@pytest.mark.slow
def test_predicted_peak_errors_are_the_run_ups(case, tmp_path):
    """The whole run-up (250 s) through the FMUs with the importers' Jacobi at 0.4 ms (the
    former, stability-based step), against the converged reference: its peak errors per
    DOF are the steady-state prediction's (measured 10.7 % on u, 1.8 % on w, 0.48 % on
    phi; prediction and run agree to 0.7 %, 2026-12-17)."""
    model, pl, prof = case
    h = 4e-4
    soil = build_soil_fmu(model, tmp_path / "S.fmu", backend="auto")
    rotor = build_rotor_fmu(model.dofs, tmp_path / "R.fmu", platform_parameters(pl, prof))
    run = simulate_cosim(soil, rotor, pl, prof, h, algorithm="jacobi-importer",
                         output_step=2e-3).run
    ref = converged_reference(model, pl, prof, 2e-3).run
    measured = np.array([history_errors(run, ref)[d][0] for d in model.dofs])
    predicted = peak_errors(model, pl, prof, h).error
    assert np.allclose(predicted, measured, rtol=0.03, atol=0), (predicted, measured)
    assert measured.max() > 0.05  # stable, yet far from 1 %


def test_declared_step_is_the_largest_round_step_within_one_percent(case):
    """Both plain orders of calls (fmpy and libcosim: jacobi-importer; OMSimulator:
    jacobi) keep the peaks within 1 % at the declared step, not at the next larger one."""
    model, pl, prof = case
    d = accurate_step(model, pl, prof)
    assert 0 < d.h < d.h_stable and d.errors.worst <= 0.01
    for alg in ("jacobi-importer", "jacobi"):
        assert peak_errors(model, pl, prof, d.h, alg).worst <= 0.01
    larger = [h for h in round_steps(d.h_stable) if h > d.h]
    assert larger and worst_peak_errors(model, pl, prof, min(larger)).worst > 0.01
