"""The co-simulation master against a converged reference; energy; stability; divergence."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import network_model

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.master import (
    CosimDiverged,
    CosimError,
    make_algorithm,
    platform_parameters,
    simulate_cosim,
)
from cosim.master.fmu_sides import FMUPlatform, FMUSoil
from cosim.master.loop import run_loop
from cosim.master.stepper_sides import StepperPlatform, StepperSoil
from cosim.monolithic import simulate_monolithic
from cosim.reference import converged_reference, history_errors
from cosim.results import ResultWriter, RunResult, partial_path, read_results
from cosim.stability import spectral_radius, stability_map
from ssi_kernel.platform import Platform
from ssi_kernel.platform_stepper import PlatformStepper
from ssi_kernel.soil_stepper import SoilStepper
from ssi_kernel.speed import run_up


@pytest.fixture(scope="module")
def setup(tmp_path_factory, paper_vf):
    model = paper_vf["stratum"].model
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


@pytest.fixture(scope="module")
def accuracy_cases(tmp_path_factory, paper_vf):
    """Both paper cases (vector fits) and a passive 3x3 network whose w is coupled with u
    and phiL; a run-up at 6 rad/s^2 through every resonance to 168 rad/s."""
    pl = Platform()
    prof = run_up(6.0, 28.0, 30.0)
    d = tmp_path_factory.mktemp("accuracy")
    models = {case: res.model for case, res in paper_vf.items()}
    models["coupled"] = network_model(3, 3, seed=1, scale=(3e8, 2e6, 3e3))[0]
    out = {}
    for name, model in models.items():
        out[name] = (model, build_soil_fmu(model, d / name / "SoilImpedance.fmu"),
                     build_rotor_fmu(model.dofs, d / name / "RotorPlatform.fmu",
                                     platform_parameters(pl, prof)))
    return out, pl, prof


#: bounds on the worst history error (max over the run of |q - q_ref| / peak) of the
#: default algorithm at h = 1 ms and 5 ms; measured 2026-12-16: half-space 1.1e-6 /
#: 1.1e-4, stratum 1.1e-6 / 3.1e-4, coupled 1.1e-6 / 1.8e-6 (bench/cosim_accuracy.py)
ECP_BOUNDS = {"halfspace": (3e-6, 3e-4), "stratum": (3e-6, 6e-4), "coupled": (3e-6, 5e-6)}


@pytest.mark.slow
@pytest.mark.parametrize("case", ["halfspace", "stratum", "coupled"])
def test_default_algorithm_against_a_converged_reference(accuracy_cases, case):
    """ecp against the monolithic solution at h_ref << h (converged: its own error
    estimate is far below the bound), on the same output grid."""
    cases, pl, prof = accuracy_cases
    model, soil, rotor = cases[case]
    for h, bound in zip((1e-3, 5e-3), ECP_BOUNDS[case]):
        ref = converged_reference(model, pl, prof, h)
        assert max(ref.error.values()) < 1e-3 * bound
        res = simulate_cosim(soil, rotor, pl, prof, h)
        assert res.algorithm == "ecp"
        err = history_errors(res.run, ref.run)
        assert max(e[1] for e in err.values()) < bound, (h, err)
        # the interface energy, computed from the exchanged values and the soil's own
        # account of its work, balances to round-off
        assert abs(res.energy_residual) < 1e-13 * res.rotor_work, res.energy_residual


def test_fmu_cosim_equals_the_stepper_cosim(setup):
    """The FMUs are thin wrappers: the master on the FMUs and on the numpy steppers agree
    (the steppers on the FMUs' physical ports: the model's matrices converted, the
    platform with L = 1)."""
    import dataclasses

    from ssi_kernel.contract import parse_model, physical_matrices

    model, soil, rotor = setup["full"]
    pl, prof = setup["platform"], setup["profile"]
    h, N = 1e-3, 400
    from cosim.fmi import Slave

    n = model.n_dofs
    ports, A, B, C, D0, D1 = physical_matrices(parse_model(model.to_dict()))
    with Slave(soil, "soil") as s, Slave(rotor, "platform") as p:
        s.initialize(0.0, {"interface_step": h})
        st = SoilStepper(A, B, C, D0, D1, h)
        alg = make_algorithm("ecp", n, h, st.interface_jacobian)
        par = platform_parameters(pl, prof)
        par["coupling"] = 1
        par.update({f"SJ[{i + 1},{j + 1}]": st.interface_jacobian[i, j]
                    for i in range(3 * n) for j in range(3 * n)})
        p.initialize(0.0, par)
        fs, fp = FMUSoil(s, ports), FMUPlatform(p, ports)
        ns = StepperSoil(st)
        npl = StepperPlatform(PlatformStepper(dataclasses.replace(pl, L=1.0), prof, model.dofs,
                                              SJ=st.interface_jacobian), 1)
        rec = np.zeros(4 * n)
        a = b = np.zeros(2 * n)
        for _ in range(N):
            a = alg.step(fs, fp, a[:2 * n], rec)
            b = alg.step(ns, npl, b[:2 * n], rec)
        assert np.allclose(a[:2 * n], b[:2 * n], rtol=1e-12, atol=1e-18)
        assert fs.outputs()[-2:] == pytest.approx(ns.outputs()[-2:], rel=1e-12)  # the work


def test_energy_check_sees_a_soil_projected_over_another_step(setup):
    """The residual is computed, not declared: a soil whose projected force and SJ belong
    to 2 h while the coupling steps h creates energy that the check reports (and the
    master refuses such a soil FMU before it starts)."""
    model, soil, rotor = setup["full"]
    pl = setup["platform"]
    h = 1e-3
    short = run_up(30.0, 0.5, 0.5)
    resid = {}
    for h_if in (h, 2 * h):
        st = SoilStepper(model.A, model.B, model.C, model.D0, model.D1, h_if)
        alg = make_algorithm("ecp", model.n_dofs, h, st.interface_jacobian)
        ps = PlatformStepper(pl, short, model.dofs, SJ=st.interface_jacobian)
        res = run_loop(alg, StepperSoil(st), StepperPlatform(ps, 1), model.dofs,
                       round(0.5 / h), h, 1, None, False, 0.5, RunResult)
        resid[h_if] = res.energy_residual / res.rotor_work
    assert abs(resid[h]) < 1e-13, resid
    assert abs(resid[2 * h]) > 1e-7, resid  # measured 6.3e-7, against 3e-15

    from cosim.fmi import Slave

    class Stubborn(Slave):  # a soil FMU that keeps its own interface step
        def initialize(self, start_time=0.0, parameters=None):
            super().initialize(start_time, {"interface_step": 2 * h})

    import cosim.fmi

    orig = cosim.fmi.Slave
    try:
        cosim.fmi.Slave = lambda path, name, **kw: (Stubborn if name == "soil" else orig)(
            path, name, **kw)
        with pytest.raises(CosimError, match="interface_step is 0.002 s"):
            simulate_cosim(soil, rotor, pl, short, h)
    finally:
        cosim.fmi.Slave = orig


@pytest.mark.slow
def test_ecp_is_stable_at_every_step_for_both_paper_cases(paper_vf):
    """With a passive soil model the energy-conserving coupling is stable for any step."""
    pl = Platform()
    for case, res in paper_vf.items():
        model = res.model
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
    # at the unstable step the master stops with a message and keeps what it wrote, in
    # the partial file; an older result under the target name is not touched
    out = tmp_path / "r.csv"
    out.write_text("an older result\n")
    with pytest.raises(CosimDiverged, match=rf"algorithm 'jacobi', step h = {unstable_h:g} s"
                       ) as exc:
        with ResultWriter(out, model.dofs) as w:
            simulate_cosim(soil, rotor, pl, prof, unstable_h, algorithm="jacobi", writer=w)
    assert "`algorithm=ecp`" in str(exc.value)
    assert out.read_text() == "an older result\n" and w.kept == partial_path(out)
    kept = read_results(w.kept)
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
    model, soil, rotor = setup["vertical"]
    _, _, rotor_full = setup["full"]
    pl, prof = setup["platform"], setup["profile"]
    with pytest.raises(CosimError, match="unknown algorithm"):
        simulate_cosim(soil, rotor, pl, prof, 1e-3, algorithm="magic")
    with pytest.raises(CosimError, match="ports"):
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
