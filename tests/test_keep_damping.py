"""The low-frequency damping of a table said, and kept where the user asks: the loss
factor held by relaxation terms from F up (``keep_damping_from``) against closed forms,
the drift of Re K it costs against the Kramers-Kronig relation of the model itself, and
the loss factor at 0.3 Hz through the soil FMU."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from soil_fmu.cones import cone_table
from soil_fmu.fitting import FitOptions, fit_table
from soil_fmu.losses import loss_factors, model_loss
from soil_fmu.tables import ImpedanceTable

#: Wolf's cones of a rigid disc with 5 % material damping, K (1 + 0.1 i): 12 rows from
#: a0 = 0.02 to 1 (1.6-79 rad/s), as coarse as a user's table
G, NU, RHO, R0, ZETA = 5e7, 0.3, 2000.0, 2.0, 0.05
CS = math.sqrt(G / RHO)
ROWS = np.linspace(0.02, 1.0, 12) * CS / R0


def cone_loss(omega):
    """The closed form's loss factor Im K / Re K of zz, hh, rr at ``omega`` [rad/s]."""
    si = cone_table(G, NU, RHO, R0, omega=omega, zeta=ZETA).to_si().symmetrized()
    K = si.scaled_matrix(5.0)[1]
    d = np.diagonal(K, axis1=1, axis2=2)
    return d.imag / d.real


@pytest.fixture(scope="module")
def cone_fits():
    table = cone_table(G, NU, RHO, R0, omega=ROWS, zeta=ZETA)
    return fit_table(table), fit_table(table, FitOptions(keep_damping_from=0.01))


def test_the_damped_cone_keeps_its_loss_factor_from_f_to_the_top_row(cone_fits):
    """From 0.01 Hz (1.4 decades below the lowest row) to the top row, against the
    closed form at 300 frequencies: within 0.19 % (measured 2026-12-22); the default fit
    gives the damping up below the band (rocking keeps a quarter of it at 0.3 Hz) and
    the report says from where it holds it."""
    default, kept = cone_fits
    grid = np.geomspace(2 * math.pi * 0.01, ROWS[-1], 300)
    ratio = model_loss(kept.model, grid) / cone_loss(grid)
    assert np.abs(ratio - 1).max() < 0.01, (ratio.min(), ratio.max())
    assert all(b.passivity["passive"] for b in kept.blocks)
    at = np.array([2 * math.pi * 0.3])
    lost = model_loss(default.model, at) / cone_loss(at)
    assert lost.min() < 0.3, lost
    # the report's figures: per entry from where the default holds the loss within 10 %
    lf = loss_factors(default.blocks[1].omega, default.blocks[1].K_data,
                      default.blocks[1].model, default.blocks[1].dofs)
    assert all(e["kept_from"] > ROWS[0] for e in lf["entries"].values()), lf


def test_the_drift_of_re_k_is_what_kramers_kronig_demands():
    """A constant loss factor, K = k (1 + i eta) at every row (0.2-200 rad/s, SI), held
    from 0.01 Hz: the elastic part is a constant, so the model is k S(s), and its Re K
    must be what its own Im K gives by the subtracted Kramers-Kronig relation

        Re K(w) - K(0) = -(2 w^2 / pi) PV int_0^inf Im K(x) / (x (x^2 - w^2)) dx

    (the sign of exp(+i Omega t): K analytic for Re s > 0), computed here by quadrature;
    over the band Re K follows the constant-Q law K = k' (i w / w_F)^(2 g), tan(pi g) =
    eta (Kjartansson 1979): Re K(w) / Re K(w_F) = (w / w_F)^(2 g), about
    1 + (2 eta / pi) ln(w / w_F)."""
    k, eta = 1e8, 0.1
    om = np.geomspace(0.2, 200.0, 30)
    table = ImpedanceTable(om, "omega", {"zz": np.full(len(om), k * (1 + 1j * eta))},
                           source="constant loss")
    res = fit_table(table, FitOptions(keep_damping_from=0.01))
    model = res.model
    wf = 2 * math.pi * 0.01
    grid = np.geomspace(wf, 200.0, 100)
    assert np.abs(model_loss(model, grid)[:, 0] / eta - 1).max() < 0.005  # 9.6e-4 here
    K0 = model.static_stiffness()[0, 0]

    def im(x):
        return model.frequency_response(np.atleast_1d(x))[:, 0, 0].imag

    for w in (wf, 1.0, 30.0, 200.0):
        f = lambda x, w=w: im(x)[0] * w * w / (x * (x + w))  # noqa: E731
        inner = integrate.quad(f, w / 50, 50 * w, weight="cauchy", wvar=w, limit=400)[0]
        g = lambda x, w=w: im(x)[0] * w * w / (x * (x * x - w * w))  # noqa: E731
        low = integrate.quad(g, 0.0, w / 50, limit=400)[0]
        high = integrate.quad(g, 50 * w, np.inf, limit=400)[0]
        kk = K0 - 2 / math.pi * (inner + low + high)
        re = model.frequency_response([w])[0, 0, 0].real
        assert abs(re - kk) < 1e-12 * k, (w, re, kk)  # 1.5e-15 here
    re = model.frequency_response(grid)[:, 0, 0].real / k
    law = (grid / wf) ** (2 * math.atan(eta) / math.pi)
    assert np.abs(re / law - 1).max() < 0.01, np.abs(re / law - 1).max()  # 4.0e-3 here
    (blk,) = res.blocks
    assert blk.relaxation["drift"]["zero"][0] == pytest.approx(K0 / k, rel=1e-12)
    assert K0 < k and blk.relaxation["drift"]["top_row"][0] > 1.4  # 3.5 decades


@pytest.mark.slow
def test_the_soil_fmu_keeps_the_loss_factor_at_0_3_hz(cone_fits, tmp_path):
    """The kept model's soil FMU (native if a C compiler is there) driven harmonically at
    0.3 Hz in co-simulation: the loss factor of its force against the closed form's
    (the default fit's: a fraction of it)."""
    from cosim.fmi import Slave
    from cosim.fmubuild import build_soil_fmu
    from cosim.harmonic import closed_form_force, drive_soil_fmu, harmonic_amplitude

    W = 2 * math.pi * 0.3
    exact = cone_loss(np.array([W]))[0]
    got = {}
    for name, res in zip(("default", "kept"), cone_fits):
        model = res.model
        fmu = build_soil_fmu(model, tmp_path / f"{name}.fmu")
        ports = ["w", "u", "phi"]
        scale = np.array([1.0, 1.0, 1.0 / model.scaling_length])  # phi = phiL / L
        eta = []
        for i in range(3):
            Q = np.zeros(3)
            Q[i] = 1e-3
            h, n = 0.01, 1000
            with Slave(fmu, "soil") as s:
                s.initialize()
                t, F = drive_soil_fmu(s, ports, Q * scale, W, h, n)
            Fs = F / np.where(np.arange(3) == 2, model.scaling_length, 1.0)  # f_phiL
            _, transient = closed_form_force(model, Q, W, t)
            c = harmonic_amplitude(t, Fs, -transient, W, 4.0)
            eta.append(c[i].imag / c[i].real)
        got[name] = np.array(eta)
    # kept: 5.5e-4 of the closed form's; default: 0.08-0.28 of it (2026-12-22)
    assert np.abs(got["kept"] / exact - 1).max() < 0.005, (got, exact)
    assert np.all(got["default"] / exact < 0.5), (got, exact)
