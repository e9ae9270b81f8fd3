"""Rotor platform, monolithic reference, modal tables, steady state, energy balance."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.coupled import build_coupled
from cosim.modal import modal_tables
from cosim.monolithic import SimulationError, simulate_monolithic
from cosim.spectra import steady_state_from_model, steady_state_from_table
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table
from soil_fmu.model import ModelError, SoilModel
from ssi_kernel.platform import Platform, PlatformError
from ssi_kernel.speed import ProfileError, coast_down, constant, run_up


@pytest.fixture(scope="module")
def fitted(paper_vf):
    return paper_vf


def spring_dashpot(k, c, dof="w"):
    return SoilModel(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[k]], [[c]], [dof])


# ---------------------------------------------------------------- rotor core
def test_run_up_profile_eq21():
    p = run_up(1.0, 180.0, 250.0)
    t = np.array([0.0, 90.0, 180.0, 200.0])
    assert np.allclose(p.speed(t), [0, 90, 180, 180])
    assert np.allclose(p.angle(t), [0, 90 ** 2 / 2, 180 ** 2 / 2, 180 * (200 - 90)])
    assert np.allclose(p.beta(t), [1, 1, 0, 0])
    assert p.beta(np.array([180.0]), left=True)[0] == 1.0
    # psi is the integral of omega
    tt = np.linspace(0, 250, 200001)
    w = p.speed(tt)
    psi_num = np.concatenate([[0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(tt))])
    assert np.allclose(psi_num, p.angle(tt), rtol=1e-6, atol=1e-4)


def test_coast_down_profile():
    p = coast_down(180.0, 2.0, 10.0)
    assert p.speed(np.array([5.0]))[0] == 180.0
    assert p.speed(np.array([10.0 + 90.0]))[0] == 0.0
    assert p.speed(np.array([55.0]))[0] == pytest.approx(90.0)


def test_unbalance_forces_eq19_and_rates():
    pl = Platform()
    p = run_up(1.0, 180.0, 250.0)
    t = np.linspace(1.0, 170.0, 7)
    F, dF = pl.forces_and_rates(t, p)
    w, b, psi = p.speed(t), p.beta(t), p.angle(t)
    me = pl.m_r * pl.e_r
    assert np.allclose(F[:, 1], me * (b * np.sin(psi) + w ** 2 * np.cos(psi)))
    assert np.allclose(F[:, 0], me * (b * np.cos(psi) - w ** 2 * np.sin(psi)))
    assert np.allclose(F[:, 2], F[:, 1] * pl.h_r / pl.L)
    eps = 1e-6
    num = (pl.forces(t + eps, p) - pl.forces(t - eps, p)) / (2 * eps)
    assert np.allclose(dF, num, rtol=1e-6, atol=1e-3)


def test_inertia_eq23_24():
    pl = Platform()
    J = pl.mass_matrix(["u", "phiL"])
    assert J[0, 0] == 24000.0
    assert J[0, 1] == pytest.approx((6000 * 5 + 18000 * 0.2) / 5)
    assert J[1, 1] == pytest.approx((196000 + 59960) / 25)
    assert pl.mass_matrix(["w"])[0, 0] == 24000.0


@pytest.mark.parametrize("kwargs,match", [
    ({"m_r": -1.0}, "m_r"), ({"J_f": 0.0}, "J_f"), ({"e_r": -1e-3}, "e_r"),
    ({"L": float("nan")}, "finite"),
])
def test_bad_platform_parameters(kwargs, match):
    with pytest.raises(PlatformError, match=match):
        Platform(**kwargs)


def test_bad_profile_and_step():
    with pytest.raises(ProfileError, match="t_E"):
        run_up(1.0, 300.0, 250.0)
    with pytest.raises(ProfileError, match="beta0"):
        run_up(-1.0)
    model = spring_dashpot(1e8, 1e5)
    for step, match in ((0.0, "positive"), (-1e-3, "positive"), (20.0, "longer than the run"),
                        (0.3, "does not divide")):
        with pytest.raises(SimulationError, match=match):
            simulate_monolithic(model, Platform(), run_up(1.0, 5.0, 10.0), step)


@pytest.mark.parametrize("step, t_end, suggested", [(0.0007, 250.0, 0.0005), (0.3, 10.0, 0.25),
                                                    (3e-4, 2.0, 2.5e-4)])
def test_a_step_that_does_not_divide_the_run_gets_a_round_one_that_does(step, t_end,
                                                                        suggested):
    """The message names the largest round step below the given one that divides the run
    (it named t_end / round(t_end / h) with 6 digits: 0.0007 s for 0.0007 s)."""
    from cosim.grid import step_count

    with pytest.raises(SimulationError, match=rf"choose e\.g\. h = {suggested:g} s$"):
        step_count(step, t_end)
    assert step_count(suggested, t_end) == round(t_end / suggested)


def test_scaling_length_mismatch_is_refused():
    model = spring_dashpot(1e8, 1e5)
    with pytest.raises(ModelError, match="scaling"):
        build_coupled(model, Platform(L=4.0))


# ---------------------------------------------------------------- closed forms
def test_spring_dashpot_soil_matches_damped_oscillator_closed_form():
    """m x'' + c x' + k x = F0 sin-type forcing at constant speed, from rest: exact."""
    k, c = 2.0e8, 4.0e5
    pl = Platform()
    m = pl.m_t
    Om = 120.0
    prof = constant(Om, 2.0)
    res = simulate_monolithic(spring_dashpot(k, c), pl, prof, 1e-4)
    # forcing f_w = -m_r e_r Om^2 sin(Om t) = Im(F e^{i Om t}) with F = -m_r e_r Om^2
    F0 = -pl.m_r * pl.e_r * Om ** 2
    H = 1.0 / (k - m * Om ** 2 + 1j * c * Om)
    t = res.t
    xp = np.imag(F0 * H * np.exp(1j * Om * t))
    vp = np.imag(1j * Om * F0 * H * np.exp(1j * Om * t))
    # homogeneous part from x(0) = 0, v(0) = 0
    wn, zeta = np.sqrt(k / m), c / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - zeta ** 2)
    x0, v0 = -xp[0], -vp[0]
    env = np.exp(-zeta * wn * t)
    xh = env * (x0 * np.cos(wd * t) + (v0 + zeta * wn * x0) / wd * np.sin(wd * t))
    exact = xp + xh
    assert np.abs(res.q[:, 0] - exact).max() < 1e-7 * np.abs(exact).max()
    # steady amplitude at the end equals |F H|
    assert np.abs(res.q[-2000:, 0]).max() == pytest.approx(abs(F0 * H), rel=1e-5)


def _solve_ivp_run_up(sys, pl, prof):
    """The coupled system with the analytic rotor force (eq. 19, written out here), by
    DOP853, integrated separately before and after the end of the run-up (where beta_r,
    hence the force, jumps).
    Returns a function of time giving q, shape (len(t), n)."""
    t_e, t_f = float(prof.t[1]), float(prof.t_end)
    me, r = pl.m_r * pl.e_r, pl.h_r / pl.L
    pieces, z0 = [], np.zeros(sys.n_states)
    for t0, t1, beta in ((0.0, t_e, float(prof.omega[1]) / t_e), (t_e, t_f, 0.0)):
        w0, psi0 = float(prof.speed(t0)), float(prof.angle(t0))

        def rhs(t, z, t0=t0, beta=beta, w0=w0, psi0=psi0):
            tau = t - t0
            w, psi = w0 + beta * tau, psi0 + w0 * tau + beta * tau * tau / 2
            fu = me * (beta * np.sin(psi) + w * w * np.cos(psi))
            fw = me * (beta * np.cos(psi) - w * w * np.sin(psi))
            f = {"w": fw, "u": fu, "phiL": r * fu}
            return sys.Ac @ z + sys.Bc @ np.array([f[d] for d in sys.dofs])

        sol = solve_ivp(rhs, (t0, t1), z0, method="DOP853", rtol=1e-12, atol=1e-18,
                        dense_output=True)
        z0 = sol.sol(t1)
        pieces.append((t1, sol.sol))

    def q(t):
        t = np.asarray(t)
        return np.where((t <= t_e)[:, None], pieces[0][1](t)[:sys.n].T,
                        pieces[1][1](np.maximum(t, t_e))[:sys.n].T)

    return q


@pytest.mark.slow
def test_monolithic_and_the_converged_reference_match_solve_ivp(fitted):
    """Through the horizontal-rocking resonances and the jump of beta_r at t_E = 2 s: the
    monolithic solver at h = 0.1 ms and the converged reference on its 1 ms grid against
    an adaptive Runge-Kutta solution with the analytic force.  Measured 2026-12-16:
    1.3e-10 and 2.9e-12 of the peak; the reference's own estimate 2.9e-12."""
    from cosim.reference import converged_reference

    model = fitted["halfspace"].model.submodel(["u", "phiL"])
    pl = Platform()
    prof = run_up(90.0, 2.0, 2.3)
    sys = build_coupled(model, pl)
    exact = _solve_ivp_run_up(sys, pl, prof)
    res = simulate_monolithic(model, pl, prof, 1e-4)
    ref = converged_reference(model, pl, prof, 1e-3)
    for run, bound in ((res, 1e-9), (ref.run, 3e-11)):
        q = exact(run.t)
        for i, d in enumerate(model.dofs):
            peak = np.abs(q[:, i]).max()
            assert abs(np.abs(run.q[:, i]).max() - peak) / peak < bound, d
            assert np.abs(run.q[:, i] - q[:, i]).max() < bound * peak, (d, bound)
    assert max(ref.error.values()) < 3e-11  # its own Richardson estimate


def jordan_soil(pl: Platform, a: float = 20.0, b: float = 30.0, c: float = 3e6):
    """A passive soil ``K(s) = k + c s + r / (s + a)^2`` (r < 0: ``Im K >= 0``) whose own A
    is a Jordan block and whose k, r put a double eigenvalue at ``-b`` into the coupled
    system with the platform's vertical mass m: the characteristic polynomial
    ``P(s) = (m s^2 + c s + k)(s + a)^2 + r`` has ``P(-b) = P'(-b) = 0``, and a SISO
    system's double eigenvalue has one eigenvector (defective)."""
    m = pl.mass_matrix(["w"])[0, 0]
    dQ = -2 * m * b + c  # Q(s) = m s^2 + c s + k, Q'(-b)
    Q = -dQ * (a - b) / 2  # from P'(-b) = 0
    r = -Q * (a - b) ** 2  # from P(-b) = 0
    k = Q - m * b * b + c * b
    A = np.array([[-a, 0.0], [1.0, -a]])  # x1 = q / (s + a), x2 = x1 / (s + a)
    return SoilModel(A, [[1.0], [0.0]], [[0.0, r]], [[k]], [[c]], ["w"])


def test_a_defective_system_runs_and_matches_solve_ivp():
    """A soil with a Jordan block, coupled into a system with a double eigenvalue (one
    eigenvector): the monolithic solver (Schur recursion), the converged reference, the
    modal table and the stability map all run, and the run-up agrees with an adaptive
    Runge-Kutta solution.  Measured 2026-12-17: eigenvector condition 1.2e11, run (h = 0.1
    ms) 3.0e-12 and reference 2.5e-12 of the peak."""
    from cosim.reference import converged_reference
    from cosim.stability import stability_map
    from soil_fmu.passivity import is_passive_hamiltonian

    pl = Platform()
    model = jordan_soil(pl)
    assert is_passive_hamiltonian(model) and model.static_stiffness()[0, 0] > 0
    sys = build_coupled(model, pl)
    lam, X = np.linalg.eig(sys.Ac)
    assert np.linalg.cond(X) > 1e10 and np.min(np.abs(lam + 30.0)) < 1e-6
    prof = run_up(30.0, 2.0, 2.5)
    exact = _solve_ivp_run_up(sys, pl, prof)
    res = simulate_monolithic(model, pl, prof, 1e-4)
    assert res.meta["integrator"] == "Schur"
    ref = converged_reference(model, pl, prof, 1e-3)
    for run, bound in ((res, 3e-11), (ref.run, 3e-11)):
        q = exact(run.t)[:, 0]
        peak = np.abs(q).max()
        assert np.abs(run.q[:, 0] - q).max() < bound * peak, bound
    (table,) = modal_tables(model, pl)
    assert sorted(round(r.abs_lambda, 4) for r in table.rows) == sorted(
        round(abs(x), 4) for x in lam)
    assert [r.repeated for r in table.rows] == [round(r.abs_lambda) == 30 for r in table.rows]
    sm = stability_map(model, pl, ["ecp", "jacobi"], np.array([1e-3, 1e-2]))
    assert np.all(np.isfinite(sm.rho)) and np.all(sm.rho[0] < 1)


def test_the_commands_run_a_defective_model(tmp_path, capsys):
    """`cosim simulate --mode monolithic`, `cosim modal` and `cosim stability` on the
    Jordan-block soil (the half-space's default fit, which the monolithic solver refused
    before with "the coupled system is (nearly) defective (eigenvector condition
    2.62e+11)", runs through the same command in tests/test_fit.py)."""
    from cosim.cli import main

    jordan = tmp_path / "jordan.json"
    jordan_soil(Platform()).to_json(jordan)
    for model in (jordan,):
        out = tmp_path / f"{model.stem}.csv"
        assert main(["simulate", "--soil", str(model), "--mode", "monolithic", "--beta0",
                     "30", "--t-end", "3", "-o", str(out)]) == 0, model
        assert out.exists()
        assert main(["modal", str(model)]) == 0
        assert main(["stability", str(model), "--points", "3"]) == 0
    text = capsys.readouterr().out
    assert "repeated eigenvalue" in text


@pytest.mark.parametrize("case", datasets.PAPER_CASES)
def test_end_of_run_up_equals_steady_state_from_the_table(fitted, case):
    """At constant 180 rad/s (transients decayed) the amplitude is the harmonic response."""
    ds = datasets.get(case)
    model = fitted[case].model
    pl = Platform()
    res = simulate_monolithic(model, pl, run_up(), 1e-3)
    si = ds.load().to_si(**ds.conversion)
    _, dofs, amp_table, _, _ = steady_state_from_table(si, pl, np.array([180.0]))
    amp_model = steady_state_from_model(model, pl, np.array([180.0]))
    last = res.t > 230.0
    for i, d in enumerate(dofs):
        run_amp = np.abs(res.column(d)[last]).max()
        fit_err = abs(amp_model[0, i] - amp_table[0, i]) / amp_table[0, i]
        assert fit_err < 0.05, (case, d, fit_err)
        # the run reproduces its model's steady state (sampling of the peak: ~ (omega h)^2/8)
        assert run_amp == pytest.approx(amp_model[0, i], rel=5e-3), (case, d)
        assert abs(run_amp - amp_table[0, i]) / amp_table[0, i] < fit_err + 5e-3


def test_energy_balance_over_the_run(fitted):
    """Work of the rotor forces = platform kinetic energy + work done on the soil."""
    model = fitted["stratum"].model
    pl = Platform()
    res = simulate_monolithic(model, pl, run_up(20.0, 8.0, 10.0), 2e-4)
    J = pl.mass_matrix(model.dofs)
    v = res.v
    power_rotor = np.einsum("ti,ti->t", res.f_rotor, v)
    power_soil = np.einsum("ti,ti->t", res.f_soil, v)
    work_rotor = np.trapezoid(power_rotor, res.t)
    work_soil = np.trapezoid(power_soil, res.t)
    ke = 0.5 * v[-1] @ J @ v[-1]
    assert work_rotor > 0 and work_soil > 0
    assert abs(work_rotor - ke - work_soil) < 1e-4 * work_rotor


# ---------------------------------------------------------------- modal tables
def test_modal_table_of_spring_dashpot_is_the_oscillator():
    k, c = 2.0e8, 4.0e5
    pl = Platform()
    (table,) = modal_tables(spring_dashpot(k, c), pl)
    m = pl.m_t
    wn, zeta = np.sqrt(k / m), c / (2 * np.sqrt(k * m))
    assert len(table.rows) == 2
    for r in table.rows:
        assert r.abs_lambda == pytest.approx(wn, rel=1e-12)
        assert r.nu == pytest.approx(zeta, rel=1e-12)
        assert abs(r.beta) == pytest.approx(wn * np.sqrt(1 - zeta ** 2), rel=1e-12)
    assert table.labels == ["w", "v_z"]


def test_modal_tables_of_the_paper_cases(fitted):
    pl = Platform()
    for fit in fitted.values():
        tables = modal_tables(fit.model, pl)
        assert [t.name for t in tables] == ["vertical", "horizontal-rocking"]
        for t in tables:
            n_states = len(t.labels)
            assert len(t.rows) == n_states and t.stable()
            # the coupled eigenvalues are those of the first-order system used to simulate
            sub = fit.model.submodel(t.dofs)
            ev = build_coupled(sub, pl).eigenvalues()
            got = np.array([r.eigenvalue for r in t.rows])
            dist = np.abs(got[:, None] - ev[None, :]).min(axis=1)
            assert np.all(dist <= 1e-8 * np.abs(got)), dist.max()
            for r in t.rows:
                assert r.significant and all(1 <= k <= n_states for k in r.significant)
        # the paper: a lightly damped mode in the rotor range for the half-space vertical
    vert = modal_tables(fitted["halfspace"].model, pl)[0]
    band = [r for r in vert.rows_in_band(140.0, 180.0) if r.nu < 0.2]
    assert band, "a resonance of the vertical half-space motion below 180 rad/s"


def test_unstable_coupled_system_is_refused_unless_deflated():
    # negative damping makes the coupled oscillator unstable
    model = spring_dashpot(2e8, -1e5)
    pl = Platform()
    with pytest.raises(SimulationError, match="unstable"):
        simulate_monolithic(model, pl, run_up(1.0, 1.0, 2.0), 1e-3)
    res = simulate_monolithic(model, pl, run_up(1.0, 1.0, 2.0), 1e-3, deflate_coupled=True)
    assert len(res.meta["deflated_coupled"]) == 2
    (t,) = modal_tables(model, pl, deflate_coupled=True)
    assert all(r.deflated for r in t.rows) and t.stable()


def test_modal_table_of_a_soil_with_w_coupled_to_u_and_phil(tmp_path, capsys):
    """A passive 3x3 network (w coupled with u and phiL, one block): the table has the
    modes of the whole coupled system, i.e. the eigenvalues of the first-order matrix Ac
    assembled independently, and `cosim modal` prints it."""
    import sys

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
    from conftest import network_model

    from cosim.cli import main

    model = network_model(3, 3, seed=1, scale=(3e8, 2e6, 3e3))[0]
    tables = modal_tables(model, Platform())
    assert len(tables) == 1 and tables[0].name == "coupled w-u-phiL"
    got = np.array([r.eigenvalue for r in tables[0].rows])
    ref = np.linalg.eigvals(build_coupled(model, Platform()).Ac)
    assert len(got) == len(ref)
    dist = np.abs(got[:, None] - ref[None, :]).min(axis=1) / np.abs(got)
    assert dist.max() < 3e-8, dist.max()  # measured 3.1e-9 (eigenvalue conditioning)
    path = tmp_path / "net.json"
    model.to_json(path)
    assert main(["modal", str(path)]) == 0
    assert "coupled w-u-phiL" in capsys.readouterr().out


def test_modal_tables_flag_lightly_damped_and_unstable_modes():
    """A mode with nu < 1 % is flagged in the table (the stratum Q^-1 P model's spurious
    mode near 156 rad/s was only in a log before); an unstable one too."""
    from cosim.modal import ModalRow

    assert ModalRow(1, complex(-0.5, 100.0), []).flag == "lightly damped (nu < 1 %)"
    assert ModalRow(1, complex(-20.0, 100.0), []).flag == ""
    assert ModalRow(1, complex(0.1, 100.0), []).flag == "UNSTABLE"
    ds = datasets.get("stratum")
    pade = fit_table(ds.load(), FitOptions(method="pade", order=ds.paper_order,
                                           refit_after_deflation=True), **ds.conversion).model
    flagged = [r for t in modal_tables(pade, Platform()) for r in t.rows if r.flag]
    assert any(150 < abs(r.beta) < 160 and r.nu < 0.01 for r in flagged), flagged
    md = modal_tables(pade, Platform())[1].markdown()
    assert "| note |" in md and "lightly damped (nu < 1 %)" in md
