"""The soil and rotor-platform FMUs of both backends (native C, pythonfmu): validation,
physics, state, instances, importers, misuse."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from conftest import network_model

from cosim.fmi import FMUError, Slave
from cosim.fmubuild import build_rotor_fmu, build_soil_fmu, validate
from cosim.harmonic import closed_form_force, drive_soil_fmu, harmonic_amplitude
from cosim.master import platform_parameters, simulate_cosim
from cosim.reference import converged_reference
from cosim.ssp import extract_ssp, write_ssp
from ssi_kernel.platform import Platform
from ssi_kernel.speed import SpeedProfile, coast_down, constant, run_up

DOFS = ["w", "u", "phi"]  # the FMUs' physical ports
BACKENDS = ["native", "python"]


@pytest.fixture(scope="module")
def models(paper_vf):
    return {case: res.model for case, res in paper_vf.items()}


@pytest.fixture(scope="module", params=BACKENDS)
def fmus(request, tmp_path_factory, models):
    be = request.param
    if be == "native":
        from cosim.nativebuild import find_compiler

        if find_compiler() is None:
            pytest.skip("no C compiler: the native FMUs are not built")
    d = tmp_path_factory.mktemp(f"fmus_{be}")
    soil = build_soil_fmu(models["stratum"], d / "SoilImpedance.fmu", backend=be)
    soil_hs = build_soil_fmu(models["halfspace"], d / "hs" / "SoilImpedance.fmu", backend=be)
    pl = Platform()
    prof = run_up(9.0, 20.0, 20.0)
    rotor = build_rotor_fmu(DOFS, d / "RotorPlatform.fmu", platform_parameters(pl, prof),
                            backend=be)
    return {"soil": soil, "soil_hs": soil_hs, "rotor": rotor, "dir": d, "platform": pl,
            "profile": prof, "backend": be}


def port_scale(model):
    """``t`` with ``q_scaled = t q_port`` and ``f_port = t f_scaled`` (L on phiL)."""
    return np.array([model.scaling_length if d == "phiL" else 1.0 for d in model.dofs])


def soil_ports(s):
    inp = s.port(DOFS + [f"{p}_{d}" for p in ("v", "a", "j") for d in DOFS])
    out = s.port([f"f_{d}" for d in DOFS])
    return inp, out


# ---------------------------------------------------------------- model description
def test_both_fmus_validate_without_problems(fmus):
    assert validate(fmus["soil"]) == []
    assert validate(fmus["rotor"]) == []


def test_model_description_is_complete(fmus):
    from fmpy import read_model_description

    md = read_model_description(str(fmus["soil"]))
    units = {u.name for u in md.unitDefinitions}
    assert {"m", "m/s", "N", "N/m", "N.s/m", "rad", "N.m", "N.m/rad"} <= units
    var = {v.name: v for v in md.modelVariables}
    assert var["f_u"].unit == "N" and var["w"].unit == "m" and var["D1[2,2]"].unit == "N.s/m"
    assert var["phi"].unit == "rad" and var["f_phi"].unit == "N.m"
    assert var["D0[3,3]"].unit == "N.m/rad" and var["SJ[3,9]"].unit == "N.m.s3/rad"
    assert all(v.unit for v in md.modelVariables if v.type == "Real"), "a unit on every real"
    assert var["SJ[1,1]"].variability == "tunable"  # it follows interface_step
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    # block by block: the vertical decouples from the horizontal-rocking pair
    assert deps["f_u"] & inputs == {"u", "phi", "v_u", "v_phi"}
    assert deps["f_w"] & inputs == {"w", "v_w"}
    assert not deps["m_u"] & inputs and deps["pf0_w"] & inputs == {"w"}
    assert md.initialUnknowns and float(md.defaultExperiment.stepSize) == 1e-3
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    mr = read_model_description(str(fmus["rotor"]))
    inputs = {v.name for v in mr.modelVariables if v.causality == "input"}
    # the platform has no feedthrough: no output depends on an input
    assert all(not {d.name for d in o.dependencies} & inputs for o in mr.outputs)
    params = {v.name for v in mr.modelVariables if v.causality == "parameter"}
    assert params >= {"m_r", "J_r", "e_r", "h_r", "m_f", "J_f", "h_f", "beta0", "t_E", "profile"}
    assert "L" not in params  # physical ports: no scaling length
    assert all(v.unit for v in mr.modelVariables if v.type == "Real"), "a unit on every real"


# ---------------------------------------------------------------- physics
def test_soil_fmu_harmonic_response_equals_K(fmus, models):
    """Driven by q = Re(Q e^{i W t}), the FMU's force equals the closed form, transient
    included: Re(K(iW) Q e^{iWt}) - Re(C e^{At} x_ss(0)), x_ss = (iW - A)^-1 B Q."""
    model = models["stratum"]
    h = 1e-3
    Q = np.array([1e-4, 2e-4, -5e-5])  # w, u, phiL [m]
    ts = port_scale(model)  # the FMU's ports: phi = phiL / L, f_phi = L f_phiL
    for W in (40.0, 120.0, 180.0):
        with Slave(fmus["soil"], "soil") as s:
            s.initialize(0.0, {"interface_step": h})
            t, F = drive_soil_fmu(s, DOFS, Q / ts, W, h, 3000)
        F = F / ts
        exact, transient = closed_form_force(model, Q, W, t)
        assert np.abs(F - exact).max() < 2e-5 * np.abs(exact).max(), W
        # amplitude and phase over the last 0.5 s, transient removed
        measured = harmonic_amplitude(t, F, transient, W, 2.5)
        KQ = model.frequency_response([W])[0] @ Q
        assert np.allclose(measured, KQ, rtol=2e-5, atol=2e-5 * np.abs(KQ).max())


def _rigid_platform_exact(pl, prof, f, h, dofs):
    """The platform ``J q'' = f_rotor(t) - f(t)`` from rest, with ``f`` linear over each
    step of ``h`` (``f[k]`` at ``t_k``), integrated exactly step by step: over
    ``[t_k, t_k+1]`` ``v`` gains ``J^-1 int a`` and ``q`` gains ``h v_k + J^-1 int (t_k+1 - tau)
    a``, the linear force's integrals in closed form and the rotor force's by 8-point
    Gauss-Legendre quadrature (the force is smooth inside each step, where the run-up's
    kink at t_E is a step end; error ~ (omega h)^16).  Returns q, v at the step ends."""
    J = pl.mass_matrix(dofs)
    N = len(f) - 1
    x, wq = np.polynomial.legendre.leggauss(8)
    s = (x + 1) / 2  # nodes on [0, 1]
    tk = np.arange(N) * h
    tau = tk[:, None] + h * s[None, :]  # (N, 8)
    fr = pl.forces_and_rates(tau.ravel(), prof, dofs)[0].reshape(N, 8, len(dofs))
    int_f = h * np.einsum("g,kgd->kd", wq / 2, fr) - h * (f[:-1] + f[1:]) / 2
    int_tf = (h * h * np.einsum("g,kgd->kd", wq / 2 * (1 - s), fr)
              - h * h * (2 * f[:-1] + f[1:]) / 6)
    dv = np.linalg.solve(J, int_f.T).T
    dq = np.linalg.solve(J, int_tf.T).T
    v = np.vstack([np.zeros(len(dofs)), np.cumsum(dv, axis=0)])
    q = np.vstack([np.zeros(len(dofs)), np.cumsum(h * v[:-1] + dq, axis=0)])
    return q, v


@pytest.mark.parametrize("h", [1e-3, 2e-3])
def test_rotor_fmu_driven_by_a_prescribed_force_equals_the_exact_solution(fmus, h):
    """Soil force f(t) = f + df tau per step and a run-up whose acceleration jumps to zero
    at t_E = 1.5 s (inside the run): the FMU against the exact solution of
    J q'' = f_rotor(t) - f(t) (:func:`_rigid_platform_exact`, quadrature of the analytic
    rotor force; the solve_ivp reference used before was not converged across the force's
    kinks at every step: 2.8e-8).  One substep per step (h = 1 ms) and two (h = 2 ms);
    the error is the FMU's cubic Hermite representation of the rotor force on 1 ms
    substeps (measured 2026-12-17, see the bound)."""
    pl = fmus["platform"]
    ts = np.array([1.0, 1.0, pl.L])  # ports: phi = phiL / L, moment f_phi = L f_phiL
    beta0, t_e, T = 60.0, 1.5, 3.0
    prof = run_up(beta0, t_e, T)
    N = round(T / h)
    rng = np.random.default_rng(0)
    f = rng.normal(scale=2e3, size=(N + 1, 3)).cumsum(axis=0)  # a rough force history
    with Slave(fmus["rotor"], "platform") as p:
        p.initialize(0.0, {"beta0": beta0, "t_E": t_e})
        fin = p.port([f"{a}_{d}" for a in ("f", "df") for d in DOFS])
        out = p.port(DOFS + [f"v_{d}" for d in DOFS])
        got = np.zeros((N + 1, 6))
        for k in range(N):
            fin.set(np.concatenate([f[k] * ts, (f[k + 1] - f[k]) / h * ts]))
            p.do_step(h)
            got[k + 1] = out.get() * np.r_[ts, ts]
    q, v = _rigid_platform_exact(pl, prof, f, h, ["w", "u", "phiL"])
    ref = np.hstack([q, v])
    err = np.abs(ref - got).max(axis=0) / np.abs(ref).max(axis=0)
    assert err.max() < ERR_ROTOR[h], err


#: the platform FMU against the exact solution (measured 2026-12-17, both backends: 4.9e-10
#: at 1 ms, 3.1e-10 at 2 ms)
ERR_ROTOR = {1e-3: 5e-9, 2e-3: 3e-9}


# ---------------------------------------------------------------- state and instances
@pytest.mark.parametrize("which", ["soil", "rotor"])
def test_state_rollback_is_bit_exact(fmus, which):
    path = fmus[which]
    with Slave(path, which) as s:
        s.initialize(0.0)
        if which == "soil":
            inp, out = soil_ports(s)
            drive = lambda k: inp.set(np.full(12, 1e-4 * np.sin(0.01 * k)))  # noqa: E731
        else:
            inp = s.port([f"f_{d}" for d in DOFS])
            out = s.port(DOFS + [f"v_{d}" for d in DOFS])
            drive = lambda k: inp.set(np.full(3, 1e3 * np.sin(0.01 * k)))  # noqa: E731
        for k in range(200):
            drive(k)
            s.do_step(1e-3)
        t = s.save()
        first = []
        for k in range(200, 400):
            drive(k)
            s.do_step(1e-3)
            first.append(out.get())
        s.restore(t)
        second = []
        for k in range(200, 400):
            drive(k)
            s.do_step(1e-3)
            second.append(out.get())
        assert np.array_equal(np.array(first), np.array(second))
        # serialized state (JSON in the Python FMUs), exact as well
        s.restore(t)
        blob = s.serialize()
        if fmus["backend"] == "python":
            json.loads(blob.decode())
        for k in range(200, 300):
            drive(k)
            s.do_step(1e-3)
        s.deserialize(blob, t)
        third = []
        for k in range(200, 400):
            drive(k)
            s.do_step(1e-3)
            third.append(out.get())
        assert np.array_equal(np.array(first), np.array(third))


def test_two_instances_and_two_models_are_independent(fmus):
    """Two instances of one FMU and a second soil FMU (other model) in one process."""
    def run(specs, N=300):
        slaves = [Slave(p, n) for p, n, _ in specs]
        for s in slaves:
            s.initialize(0.0)
        ports = [soil_ports(s) for s in slaves]
        out = [[] for _ in slaves]
        for k in range(N):
            for i, (inp, o) in enumerate(ports):
                inp.set(np.full(12, specs[i][2] * 1e-4 * np.sin(0.02 * k)))
                out[i].append(o.get())
                slaves[i].do_step(1e-3)
        for s in slaves:
            s.close()
        return [np.array(x) for x in out]

    a, b, c = run([(fmus["soil"], "a", 1.0), (fmus["soil"], "b", 2.0),
                   (fmus["soil_hs"], "c", 1.0)])
    (a_alone,) = run([(fmus["soil"], "a", 1.0)])
    (c_alone,) = run([(fmus["soil_hs"], "c", 1.0)])
    assert np.array_equal(a, a_alone)
    assert np.array_equal(c, c_alone)
    assert not np.allclose(a, c)  # a different model really runs
    assert np.allclose(b, 2 * a)  # linear in the input, same model


# ---------------------------------------------------------------- importers
@pytest.mark.slow
def test_fmpy_ssp_and_libcosim_give_the_same_results(fmus, models):
    """The SSP (plain Jacobi coupling at a stable step) in fmpy's simulate_ssp and in
    libcosimpy, two independent FMI importers, agree with each other to round-off, and
    both they and our master's Jacobi stay within Jacobi's first-order error of the
    converged reference."""
    from fmpy.ssp.simulation import simulate_ssp

    pytest.importorskip("libcosimpy", reason="libcosimpy (no macOS wheels) is not installed")
    pl, prof = fmus["platform"], fmus["profile"]
    ssp = write_ssp(fmus["dir"] / "system.ssp", fmus["soil"], fmus["rotor"], DOFS,
                    platform_parameters(pl, prof), stop_time=2.0)
    h = 1e-4
    res = simulate_ssp(str(ssp), stop_time=0.5, step_size=h)
    t_f = res["time"]
    u_fmpy = res["platform.u"]

    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(extract_ssp(ssp, fmus["dir"] / "ssp")),
                                      step_size=int(round(h * 1e9)))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    idx = ex.slave_index_from_instance_name("platform")
    ref = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}["u"]
    u_lc = []
    for _ in range(len(t_f) - 1):
        ex.step(1)
        u_lc.append(obs.last_real_values(idx, [ref])[0])
    u_lc = np.array(u_lc)
    n = min(len(u_lc), len(u_fmpy) - 1)
    scale = np.abs(u_fmpy).max()
    assert scale > 0
    # both importers run the same Jacobi scheme: the histories agree to round-off
    diff = np.abs(u_lc[:n] - u_fmpy[:n]).max()
    assert diff < 1e-9 * scale, diff / scale
    # against the converged reference: fmpy's rows are the values after the step (its row
    # at t_k holds t_(k+1)), and the soil's force it passes on is the one for the soil's
    # own extrapolated motion, not for the platform's new state
    short = SpeedProfile(prof.t, prof.omega, 0.5)
    ref = converged_reference(models["stratum"], pl, short, h).run
    peak = np.abs(ref.q[:, 1]).max()
    e_fmpy = np.abs(u_fmpy[:-1] - ref.q[1:len(u_fmpy), 1]).max() / peak
    ours = simulate_cosim(fmus["soil"], fmus["rotor"], pl, short, h, algorithm="jacobi").run
    e_ours = np.abs(ours.q[:, 1] - ref.q[:, 1]).max() / peak
    assert e_fmpy < 5e-4 and e_ours < 5e-4, (e_fmpy, e_ours)  # measured 1.8e-4, 1.7e-4
    # our master in the importers' order of calls (the scheme whose stability gives the
    # SSP's step) reproduces fmpy's histories to round-off
    imp = simulate_cosim(fmus["soil"], fmus["rotor"], pl, short, h,
                         algorithm="jacobi-importer").run
    m = min(len(u_fmpy) - 1, len(imp.q) - 1)
    d_imp = np.abs(imp.q[1:m + 1, 1] - u_fmpy[:m]).max()
    assert d_imp < 1e-9 * scale, d_imp / scale


# ---------------------------------------------------------------- misuse
@pytest.mark.parametrize("fmus", ["python"], indirect=True)
def test_misuse_gets_an_error_status_with_a_message(fmus):
    """Python FMUs: misuse is logged and the step refused (fmi2Discard); the native FMUs
    answer each misuse at once with fmi2Error (tests/test_native.py)."""
    with Slave(fmus["soil"], "soil") as s:
        with pytest.raises(FMUError, match="before initialization"):
            s.do_step(1e-3)
        s.initialize(0.0)
        with pytest.raises(FMUError, match="must be positive"):
            s.do_step(0.0)
        with pytest.raises(FMUError, match="must be positive"):
            s.do_step(-1e-3)
        inp, out = soil_ports(s)
        inp.set([float("nan")] + [0.0] * 11)
        with pytest.raises(FMUError, match="non-finite"):
            s.do_step(1e-3)
        inp.set([0.0] * 12)  # a finite value clears it
        s.do_step(1e-3)
        assert np.all(np.isfinite(out.get()))
        inp.set([float("nan"), float("nan")] + [0.0] * 10)
        inp.set([0.0] * 1 + [float("nan")] + [0.0] * 10)  # the first fixed, the second not
        with pytest.raises(FMUError, match="non-finite"):
            s.do_step(1e-3)
        inp.set([0.0] * 12)
        # a step starts at the FMU's own time
        t = s.time
        s.time = t + 0.5
        with pytest.raises(FMUError, match="not the FMU's time"):
            s.do_step(1e-3)
        s.time = t
        # a step that would overflow the state is refused and changes nothing
        before = out.get()
        inp.set([1e300] + [0.0] * 11)
        with pytest.raises(FMUError, match="would become non-finite"):
            s.do_step(1e-3)
        inp.set([0.0] * 12)
        assert np.array_equal(out.get(), before)
        s.do_step(1e-3)
    with Slave(fmus["rotor"], "platform") as p:
        p.initialize(0.0, {"m_r": -5.0})
        with pytest.raises(FMUError, match="m_r"):
            p.do_step(1e-3)
    with Slave(fmus["rotor"], "platform") as p:
        p.initialize(0.0)
        force = p.port(["f_w", "f_u", "f_phi"])
        force.set([1.0, float("inf"), 2.0])  # one bad value in a call with good ones
        with pytest.raises(FMUError, match="non-finite"):
            p.do_step(1e-3)
        force.set([1.0, 0.0, 2.0])
        p.do_step(1e-3)


@pytest.mark.parametrize("fmus", ["python"], indirect=True)
@pytest.mark.parametrize("content,match", [(None, "not found"), ("{broken", "not valid JSON"),
                                           ('{"dofs": ["w"]}', "missing field")])
def test_missing_or_malformed_resource_fails_instantiation(fmus, tmp_path, content, match):
    """Python FMUs read model.json (the native ones model.dat: tests/test_native.py)."""
    d = tmp_path / "unzipped"
    with zipfile.ZipFile(fmus["soil"]) as z:
        z.extractall(d)
    res = d / "resources" / "model.json"
    if content is None:
        res.unlink()
    else:
        res.write_text(content)
    with pytest.raises(FMUError, match="instantiation failed") as exc:
        Slave(fmus["soil"], "broken", unzip_dir=d)
    assert match in str(exc.value)


def test_build_refuses_an_unstable_model(tmp_path):
    from cosim.fmubuild import FMUBuildError
    from soil_fmu.model import SoilModel

    model, *_ = network_model(1, 1)
    bad = SoilModel(-model.A, model.B, model.C, model.D0, model.D1, model.dofs)
    with pytest.raises(FMUBuildError, match="unstable"):
        build_soil_fmu(bad, tmp_path / "x.fmu")


def closed_form_rotor(kind, t, beta0=0.0, t_e=0.0, omega0=0.0, t_hold=0.0):
    """(omega, beta, psi) of eq. (21) and the coast-down / constant profiles, written out
    per segment; beta is the left limit at a breakpoint (the end of the step there)."""
    if kind == "run-up":
        if t <= t_e:
            return beta0 * t, beta0, beta0 * t * t / 2
        return beta0 * t_e, 0.0, beta0 * t_e ** 2 / 2 + beta0 * t_e * (t - t_e)
    if kind == "coast-down":
        t_stop = t_hold + omega0 / beta0
        if t <= t_hold:
            return omega0, 0.0, omega0 * t
        if t <= t_stop:
            tau = t - t_hold
            psi = omega0 * t_hold + omega0 * tau - beta0 * tau ** 2 / 2
            return omega0 - beta0 * tau, -beta0, psi
        return 0.0, 0.0, omega0 * t_hold + omega0 ** 2 / (2 * beta0)
    return omega0, 0.0, omega0 * t


@pytest.mark.parametrize("kind, par, profile", [
    ("run-up", {"beta0": 2.0, "t_e": 2.5}, run_up(2.0, 2.5, 8.0)),
    ("coast-down", {"omega0": 150.0, "beta0": 100.0, "t_hold": 2.0}, coast_down(150.0, 100.0, 2.0)),
    ("constant", {"omega0": 120.0}, constant(120.0, 5.0))])
def test_rotor_fmu_speed_profiles_match_the_closed_form(fmus, kind, par, profile):
    """Every profile the platform FMU offers: speed, angle and unbalance force (eq. 19-20,
    m_r e_r = 5 kg m; the moment f_phi = h_r f_u) at the communication points equal the
    closed forms, breakpoints (t_E, t_hold, the stop) included."""
    pl = fmus["platform"]
    me = pl.m_r * pl.e_r
    with Slave(fmus["rotor"], "platform") as p:
        p.initialize(0.0, platform_parameters(pl, profile))
        out = p.port(["omega_r", "psi"] + [f"fr_{d}" for d in DOFS])
        h = 1e-2
        for k in range(1, 400):
            p.do_step(h)
            w, b, psi = closed_form_rotor(kind, k * h, **par)
            fu = me * (b * np.sin(psi) + w * w * np.cos(psi))
            fw = me * (b * np.cos(psi) - w * w * np.sin(psi))
            got = out.get()
            assert got[0] == pytest.approx(w, abs=1e-9)
            assert got[1] == pytest.approx(psi, abs=1e-8)
            assert np.allclose(got[2:], [fw, fu, fu * pl.h_r], rtol=1e-9, atol=1e-6)


def test_a_communication_point_names_the_fmus_time_to_the_nearest_half_step(fmus):
    """A host that sums its steps (t += h, fmpy) drifts from the FMU's compensated time;
    within half a step the point is the FMU's own time (the step starts there), a jump by
    a step or back is refused with a message, and the instance keeps answering."""
    h = 1e-3
    with Slave(fmus["rotor"], "platform") as p:
        p.initialize(0.0)
        q = p.port(DOFS)
        for _ in range(10):
            p.do_step(h)
        exact = q.get()
        for offset, ok in ((0.3 * h, True), (-0.3 * h, True), (h, False), (-h, False)):
            saved = p.save()
            t = p.time
            status = p._do_step(p._c, t + offset, h, 1)
            assert (status == 0) == ok, (offset, status)
            if ok:
                after = q.get()
                p.restore(saved)
                p.do_step(h)  # the same step at the exact point
                assert np.array_equal(q.get(), after)  # the FMU's own time was used
                p.restore(saved)
            else:
                assert "not the FMU's time" in " ".join(p.messages[-2:])
        p.do_step(h)
        assert np.all(np.isfinite(q.get())) and not np.array_equal(q.get(), exact)
