"""The band a soil model was fitted on: carried into the model file and the soil FMU,
warned about when the rotor runs above it, and what the model does beyond it."""

from __future__ import annotations

import numpy as np
import pytest

from cosim import api
from cosim.cli import main
from soil_fmu.band import beyond_band, model_band
from soil_fmu.cones import cone, cone_table
from soil_fmu.fitting import FitOptions, fit_table
from soil_fmu.model import SoilModel

#: a rigid disc on a half-space (Wolf's cones, nu = 0.3: no trapped mass), whose
#: vertical and horizontal cones are exactly K + i Omega C and whose rocking cone has one
#: real pole: recovered exactly at these orders
CONE = (8e7, 0.3, 1900.0, 1.5)
TOP = 150.0


@pytest.fixture(scope="module")
def cone_fit():
    table = cone_table(*CONE, omega=np.linspace(1.0, TOP, 30))
    return fit_table(table, FitOptions(method="vf", order={"w": 0, "u": 1}))


def test_the_model_file_carries_the_band_and_a_stiffer_soil_moves_it(cone_fit, tmp_path):
    path = tmp_path / "m.json"
    cone_fit.model.to_json(path)
    back = SoilModel.from_json(path)
    assert model_band(back) == (1.0, TOP)
    assert back.metadata["band"]["rows"] == 30
    # K_alpha(w) = alpha K(w / sqrt(alpha)): the band moves by sqrt(alpha)
    assert model_band(back.scaled_stiffness(4.0)) == pytest.approx((2.0, 2 * TOP), rel=1e-15)
    assert api.band_warnings(back, TOP) == []
    (line,) = api.band_warnings(back, 180.0, "the rotor", "m.json")
    assert "180 rad/s" in line and "1-150 rad/s" in line and "m.json" in line
    assert api.band_warnings(back.scaled_stiffness(4.0), 180.0) == []
    # a model written without a band (by hand, or before it was recorded) warns nobody
    bare = SoilModel(back.A, back.B, back.C, back.D0, back.D1, back.dofs)
    assert model_band(bare) is None and api.band_warnings(bare, 1e4) == []


def test_simulate_and_modal_warn_when_the_rotor_runs_above_the_band(cone_fit, tmp_path,
                                                                    capsys):
    path = tmp_path / "m.json"
    cone_fit.model.to_json(path)
    # run-up at 30 rad/s^2 to the paper's 180 rad/s: above the table's 150 rad/s
    assert main(["simulate", "--soil", str(path), "--beta0", "30", "--t-e", "6", "--t-end",
                 "6.5",
                 "-o", str(tmp_path / "r.csv")]) == 0
    err = capsys.readouterr().err
    assert "WARNING: the rotor reaches 180 rad/s, above the band" in err, err
    assert (tmp_path / "r.csv").read_text().count("above the band") == 1  # in its header
    # within the band: no warning
    assert main(["simulate", "--soil", str(path), "--beta0", "30", "--t-e", "4.5",
                 "--t-end", "5", "-o", str(tmp_path / "r2.csv")]) == 0
    assert "above the band" not in capsys.readouterr().err
    # the platform's modes above a (here cut) band are named
    cut = SoilModel.from_json(path)
    cut.metadata["band"]["omega_max"] = 20.0
    tables = api.modal(cut)
    warnings = api.modal_band_warnings(cut, tables, "cut.json")
    assert warnings and all("above the band of cut.json (1-20 rad/s" in w for w in warnings)


def test_above_the_band_an_exact_model_is_the_closed_form(cone_fit):
    """The cones are exactly rational, so the model recovered from the rows up to 150 rad/s
    is the closed form beyond them too: Re K and Im K / (Omega D1) of :func:`beyond_band`
    against Wolf's formulas at 1.25, 2 and 5 times the top row (rocking: the cone's pole
    makes Im K / Omega approach D1 from below)."""
    G, nu, rho, r0 = CONE
    L = cone_fit.options.scaling_length
    rows = beyond_band(cone_fit.model)
    assert len(rows) == 3 * 3
    for r in rows:
        motion = {"w": "vertical", "u": "horizontal", "phiL": "rocking"}[r["entry"]]
        c = cone(motion, G, nu, rho, r0)
        scale = L ** 2 if motion == "rocking" else 1.0
        k_top, k = c.stiffness(np.array([TOP, r["omega"]])) / scale
        i = cone_fit.model.dofs.index(r["entry"])
        d1 = cone_fit.model.D1[i, i]
        assert r["re_ratio"] == pytest.approx(k.real / k_top.real, rel=1e-6, abs=1e-9)
        assert r["damping_ratio"] == pytest.approx(k.imag / r["omega"] / d1, rel=1e-6)
        if motion != "rocking":
            assert r["damping_ratio"] == pytest.approx(1.0, rel=1e-9)


def test_the_soil_fmu_says_its_band_in_the_model_description_and_its_log(cone_fit,
                                                                         tmp_path):
    from fmpy import read_model_description

    from cosim.fmi import Slave
    from cosim.fmubuild import build_soil_fmu
    from cosim.nativebuild import find_compiler

    backends = ["python"] + (["native"] if find_compiler() else [])
    for backend in backends:
        fmu = build_soil_fmu(cone_fit.model, tmp_path / f"{backend}.fmu", backend=backend)
        md = read_model_description(str(fmu))
        assert "fitted band 1-150 rad/s (the table's rows)" in md.description, md.description
        if backend == "native":  # the C model logs it on instantiation
            with Slave(fmu, "soil", logging=True) as s:
                assert any("fitted on 1-150 rad/s" in m for m in s.messages), s.messages


def test_a_sweep_counts_the_cases_above_the_band(cone_fit):
    """The paper's run-up to 180 rad/s on a model fitted up to 150 rad/s: the cases whose
    soil_stiffness lifts the band above 180 rad/s (alpha >= 1.44: the band moves by
    sqrt(alpha)) are inside it, the others counted in one warning."""
    base = {"profile": "run-up", "beta0": 1.0, "t_e": None, "t_end": None, "omega0": 180.0,
            "t_hold": 20.0}
    (line,) = api._sweep_band_warnings(cone_fit.model, base,
                                       {"soil_stiffness": [0.5, 1.0, 1.5, 2.0]}, "m.json")
    assert line.startswith("2 of 4 cases run the rotor above the band of m.json (worst: "
                           "180 rad/s against a band up to 106.1 rad/s)"), line
    assert api._sweep_band_warnings(cone_fit.model, base, {"soil_stiffness": [1.5, 2]},
                                    "m") == []
    assert api._sweep_band_warnings(cone_fit.model, {**base, "beta0": 0.5},
                                    {"e_r": [1e-4, 2e-4]}, "m") == []  # to 90 rad/s
