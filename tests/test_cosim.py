"""The co-simulation master against the monolithic reference; stability; divergence."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.master import (
    CosimDiverged,
    FMUPlatform,
    FMUSoil,
    StepperPlatform,
    StepperSoil,
    make_algorithm,
    platform_parameters,
    simulate_cosim,
)
from cosim.monolithic import simulate_monolithic
from cosim.results import ResultWriter, read_results
from cosim.stability import spectral_radius, stability_map
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table
from ssi_kernel.platform import Platform
from ssi_kernel.platform_stepper import PlatformStepper
from ssi_kernel.soil_stepper import SoilStepper
from ssi_kernel.speed import run_up


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    ds = datasets.get("stratum")
    model = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                      **ds.conversion).model
    pl = Platform()
    prof = run_up(30.0, 6.0, 6.5)  # through the resonances in 6 s
    d = tmp_path_factory.mktemp("cosim")
    out = {"model": model, "platform": pl, "profile": prof, "dir": d}
    for name, dofs in (("vertical", ["w"]), ("rocking", ["u", "phiL"]),
                       ("full", ["w", "u", "phiL"])):
        sub = model.submodel(dofs)
        out[name] = (sub, build_soil_fmu(sub, d / name / "SoilImpedance.fmu"),
                     build_rotor_fmu(dofs, d / name / "RotorPlatform.fmu",
                                     platform_parameters(pl, prof)))
    return out


def rel_peak_errors(a, b):
    return {d: abs(a.peaks[d] - b.peaks[d]) / b.peaks[d] for d in b.dofs}


@pytest.mark.parametrize("block", ["vertical", "rocking"])
def test_default_algorithm_matches_monolithic_at_1ms(setup, block):
    model, soil, rotor = setup[block]
    pl, prof = setup["platform"], setup["profile"]
    h = 1e-3
    ref = simulate_monolithic(model, pl, prof, h)
    res = simulate_cosim(soil, rotor, pl, prof, h)
    assert res.algorithm == "ecp"
    err = rel_peak_errors(res.run, ref)
    assert max(err.values()) < 1e-3, err
    # time histories agree too, not only the peaks
    for i, d in enumerate(model.dofs):
        assert np.abs(res.run.q[:, i] - ref.q[:, i]).max() < 2e-3 * ref.peaks[d]
    assert res.energy_residual == 0.0  # by construction


def test_fmu_cosim_equals_the_stepper_cosim(setup):
    """The FMUs are thin wrappers: the master on the FMUs and on the numpy steppers agree."""
    model, soil, rotor = setup["full"]
    pl, prof = setup["platform"], setup["profile"]
    h, N = 1e-3, 400
    from cosim.fmi import Slave

    n = model.n_dofs
    alg = make_algorithm("ecp", n, h)
    with Slave(soil, "soil") as s, Slave(rotor, "platform") as p:
        s.initialize(0.0, {"interface_step": h})
        st = SoilStepper(model.A, model.B, model.C, model.D0, model.D1, h)
        par = platform_parameters(pl, prof)
        par["coupling"] = 1
        par.update({f"SJ[{i + 1},{j + 1}]": st.interface_jacobian[i, j]
                    for i in range(3 * n) for j in range(3 * n)})
        p.initialize(0.0, par)
        fs, fp = FMUSoil(s, model.dofs), FMUPlatform(p, model.dofs)
        ns = StepperSoil(st)
        npl = StepperPlatform(PlatformStepper(pl, prof, model.dofs, SJ=st.interface_jacobian),
                              1)
        rec = np.zeros(5 * n)
        a = b = np.zeros(2 * n)
        for _ in range(N):
            a = alg.step(fs, fp, a[:2 * n], rec)
            b = alg.step(ns, npl, b[:2 * n], rec)
        assert np.allclose(a[:2 * n], b[:2 * n], rtol=1e-12, atol=1e-18)


def test_ecp_is_stable_at_every_step_for_both_paper_cases():
    """With a passive soil model the energy-conserving coupling is stable for any step."""
    pl = Platform()
    for case in datasets.PAPER_CASES:
        ds = datasets.get(case)
        model = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                          **ds.conversion).model
        sm = stability_map(model, pl, ["ecp", "jacobi"], np.geomspace(1e-4, 2e-1, 12))
        assert np.all(sm.rho[0] < 1.0), (case, sm.rho[0])
        assert np.any(sm.rho[1] > 1.0)  # while Jacobi is not


def test_jacobi_diverges_where_the_spectral_radius_says(setup, tmp_path):
    model, soil, rotor = setup["vertical"]
    pl, prof = setup["platform"], setup["profile"]
    stable_h = 1e-4
    assert spectral_radius(model, pl, "jacobi", stable_h) < 1.0
    unstable_h = next(h for h in (5e-4, 1e-3, 2e-3, 5e-3)
                      if spectral_radius(model, pl, "jacobi", h) > 1.0)
    # at the unstable step the master stops with a message and keeps what it wrote
    out = tmp_path / "r.csv"
    with pytest.raises(CosimDiverged, match=rf"algorithm 'jacobi', step h = {unstable_h:g} s"
                       ) as exc:
        with ResultWriter(out, model.dofs) as w:
            simulate_cosim(soil, rotor, pl, prof, unstable_h, algorithm="jacobi", writer=w)
    assert "--algorithm ecp" in str(exc.value)
    kept = read_results(out)
    assert 0 < len(kept["t"]) and kept["t"][-1] < exc.value.time + 1e-9
    # at the stable step Jacobi runs, less accurately than ECP
    short = run_up(30.0, 1.5, 1.5)
    ref = simulate_monolithic(model, pl, short, stable_h)
    rj = simulate_cosim(soil, rotor, pl, short, stable_h, algorithm="jacobi")
    re = simulate_cosim(soil, rotor, pl, short, stable_h)
    ej, ee = max(rel_peak_errors(rj.run, ref).values()), max(rel_peak_errors(re.run, ref).values())
    assert ee < ej


def test_energy_residual_of_the_explicit_schemes_is_reported(setup):
    model, soil, rotor = setup["vertical"]
    pl = setup["platform"]
    short = run_up(30.0, 1.5, 1.5)
    r = simulate_cosim(soil, rotor, pl, short, 1e-4, algorithm="jacobi-extrapolated")
    assert r.energy_residual != 0.0 and r.rotor_work > 0
    assert abs(r.energy_residual) < 0.05 * r.rotor_work


def test_bad_cosim_input(setup):
    from cosim.master import CosimError

    model, soil, rotor = setup["vertical"]
    _, _, rotor_full = setup["full"]
    pl, prof = setup["platform"], setup["profile"]
    with pytest.raises(CosimError, match="unknown algorithm"):
        simulate_cosim(soil, rotor, pl, prof, 1e-3, algorithm="magic")
    with pytest.raises(CosimError, match="DOFs"):
        simulate_cosim(soil, rotor_full, pl, prof, 1e-3)


def test_iterative_coupling_rolls_back_the_fmus_and_converges_at_second_order(setup):
    """The implicit FOH iteration (get/set FMU state) against the monolithic solution: the
    error falls like h^2 and it runs at steps where Jacobi diverges."""
    model, soil, rotor = setup["vertical"]
    pl = setup["platform"]
    short = run_up(30.0, 2.0, 2.0)
    errs = {}
    for h in (4e-3, 2e-3):
        assert spectral_radius(model, pl, "iterative", h) < 1.0 < spectral_radius(
            model, pl, "jacobi", h)
        ref = simulate_monolithic(model, pl, short, h)
        res = simulate_cosim(soil, rotor, pl, short, h, algorithm="iterative")
        errs[h] = max(rel_peak_errors(res.run, ref).values())
    assert errs[2e-3] < 1.5e-2, errs
    assert errs[4e-3] / errs[2e-3] > 3.0, errs  # second order: ideally 4
    # two coupled DOFs (a 2x2 interface Jacobian, Broyden-updated)
    model, soil, rotor = setup["rocking"]
    ref = simulate_monolithic(model, pl, short, 1e-3)
    res = simulate_cosim(soil, rotor, pl, short, 1e-3, algorithm="iterative")
    assert max(rel_peak_errors(res.run, ref).values()) < 2e-3


def test_iterative_coupling_refuses_fmus_without_state_rollback(setup, tmp_path):
    import zipfile

    from cosim.master import CosimError

    model, soil, rotor = setup["vertical"]
    crippled = tmp_path / "NoRollback.fmu"
    with zipfile.ZipFile(soil) as src, zipfile.ZipFile(crippled, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'canGetAndSetFMUstate="true"',
                                    b'canGetAndSetFMUstate="false"')
            dst.writestr(item, data)
    with pytest.raises(CosimError, match=r"NoRollback.fmu cannot get and set its state"):
        simulate_cosim(crippled, rotor, setup["platform"], setup["profile"], 1e-3,
                       algorithm="iterative")
