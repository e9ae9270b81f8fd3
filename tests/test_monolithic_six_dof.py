"""The rigid platform in six DOFs on a six-DOF soil, monolithic: against the planar
solver (the paper's case posed in six DOFs), against the closed-form eigenvalues of a
block on springs and dashpots, against solve_ivp of the equations of motion, and the
gyroscopic whirl against the quadratic eigenproblem's closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import network_model
from scipy.integrate import solve_ivp
from scipy.linalg import eigh

from cosim.coupled import build_coupled
from cosim.monolithic import simulate_monolithic
from soil_fmu.model import SoilModel
from ssi_kernel.platform import Platform
from ssi_kernel.rigid_platform import Body, RigidPlatform, Rotor
from ssi_kernel.speed import constant, run_up

L = 5.0


def _renamed(model: SoilModel, dofs, signs=None) -> SoilModel:
    """``model`` on other DOF names; ``signs`` (+-1 per DOF) mirror it: with
    ``T = diag(signs)`` the force ``T f(T q)``: B T, T C, T D0 T, T D1 T."""
    t = np.ones(model.n_dofs) if signs is None else np.asarray(signs, float)
    return SoilModel(model.A, model.B * t[None, :], t[:, None] * model.C,
                     model.D0 * np.outer(t, t), model.D1 * np.outer(t, t), list(dofs),
                     model.scaling_length,
                     [{"dofs": list(dofs), "states": [0, model.n_states]}])


def _planar_and_six():
    """A planar soil (networks: w alone, u-phiL coupled) and the same soil in six DOFs:
    uz = w, (ux, ryL) = (u, phiL), the y pair its mirror (rx = -ry under the quarter
    turn: (uy, rxL) with the coupling's sign changed) and torsion a network of its own."""
    w, *_ = network_model(1, 2, seed=4, dofs=["w"])
    up, *_ = network_model(2, 2, seed=5, dofs=["u", "phiL"])
    planar = SoilModel.combine([w, up])
    rz, *_ = network_model(1, 1, seed=6, dofs=["rzL"])
    six = SoilModel.combine([_renamed(w, ["uz"]), _renamed(up, ["ux", "ryL"]),
                             _renamed(up, ["uy", "rxL"], [1, -1]), rz])
    return planar, six


def test_the_papers_case_posed_in_six_dofs_is_the_planar_run():
    """The paper's platform on the six-DOF soil: ux, uz, ry are the planar u, w, phiL
    histories to round-off; uy, rx, rz stay at round-off of the peaks."""
    planar, six = _planar_and_six()
    prof = run_up(t_e=20.0, t_f=25.0)
    ref = simulate_monolithic(planar, Platform(L=L), prof, 1e-3, output_step=1e-2)
    run = simulate_monolithic(six, RigidPlatform.paper().scaled(L), prof, 1e-3,
                              output_step=1e-2)
    assert run.dofs == ["ux", "uy", "uz", "rxL", "ryL", "rzL"]
    for d6, d in (("ux", "u"), ("uz", "w"), ("ryL", "phiL")):
        a, b = run.q[:, run.dofs.index(d6)], ref.q[:, ref.dofs.index(d)]
        err = np.abs(a - b).max() / np.abs(b).max()
        assert err < 2e-13, (d6, err)  # 2.0e-14 here
        assert abs(run.peaks[d6] / ref.peaks[d] - 1) < 5e-14  # 4.4e-15
    top = max(run.peaks.values())
    for d6 in ("uy", "rxL", "rzL"):
        assert run.peaks[d6] < 2e-13 * top, (d6, run.peaks[d6])  # 2.1e-14 here


def _block_platform(turned: bool = True, polar: float = 0.0) -> RigidPlatform:
    """A slab and a rotor off the centre (axis turned 30 degrees) that load every DOF."""
    th = math.radians(30.0) if turned else 0.0
    slab = Body(20000.0, (0.3, -0.2, 0.25), ((6.0e4, 2.0e3, 0.0), (2.0e3, 5.0e4, 1.0e3),
                                              (0.0, 1.0e3, 9.0e4)))
    rotor = Rotor(Body(5000.0, (1.0, 0.5, 3.0), ((9.0e3, 0, 0), (0, 1.5e4, 0), (0, 0, 9.0e3))),
                  (-math.sin(th), math.cos(th), 0.0), 1e-3, polar)
    return RigidPlatform(slab, rotor)


def _springs_and_dashpots(M_s, alpha=0.8, beta=2e-3, seed=7):
    """A frequency-independent, fully coupled 6 x 6 soil (D0 SPD, D1 = alpha M + beta D0:
    proportional damping on the platform's scaled mass matrix) with no internal states."""
    rng = np.random.default_rng(seed)
    R = rng.normal(size=(6, 6))
    D0 = 4e7 * (R @ R.T / 6 + 0.5 * np.eye(6))
    D1 = alpha * M_s + beta * D0
    dofs = ["ux", "uy", "uz", "rxL", "ryL", "rzL"]
    return SoilModel(np.zeros((0, 0)), np.zeros((0, 6)), np.zeros((6, 0)), D0, D1, dofs, L,
                     [{"dofs": dofs, "states": [0, 0]}])


def test_a_block_on_springs_and_dashpots_has_the_closed_form_eigenvalues():
    """Proportional damping: each undamped mode (omega_k^2 from D0 phi = omega^2 M phi)
    has lambda = -zeta omega +- i omega sqrt(1 - zeta^2), zeta = (alpha / omega + beta
    omega) / 2; the coupled system's eigenvalues are those, to round-off."""
    sp = _block_platform().scaled(L)
    M = sp.mass_matrix()
    alpha, beta = 0.8, 2e-3
    soil = _springs_and_dashpots(M, alpha, beta)
    om2 = eigh(soil.D0, M, eigvals_only=True)
    om = np.sqrt(om2)
    zeta = (alpha / om + beta * om) / 2
    assert np.all(zeta < 1)
    closed = np.concatenate([-zeta * om + 1j * om * np.sqrt(1 - zeta ** 2),
                             -zeta * om - 1j * om * np.sqrt(1 - zeta ** 2)])
    lam = build_coupled(soil, sp).eigenvalues()
    lam = lam[np.lexsort((lam.real, lam.imag))]
    closed = closed[np.lexsort((closed.real, closed.imag))]
    err = np.abs(lam - closed).max() / np.abs(closed).max()
    assert err < 1e-14, err  # 8.2e-16 here


def _equations(model: SoilModel, platform: RigidPlatform, prof, omega_g=None):
    """The right-hand side of the equations of motion in SI, unscaled (rotations in rad),
    written out here: M q'' + G q' + f_soil = F_rotor with the rotor's force straight from
    eq. 19-20 turned to e1 = a x e_z, its moment r x F and the drive's reaction; the soil
    f = S (D0 S q + D1 S q' + C x), x' = A x + B S q with S = diag(1, 1, 1, L, L, L)."""
    S = np.array([1, 1, 1, L, L, L], float)
    M = platform.mass_matrix()
    rot = platform.rotor
    a = np.asarray(rot.axis, float)
    e1 = np.cross(a, [0, 0, 1.0])
    r = np.asarray(rot.body.centre, float)
    me = rot.body.mass * rot.eccentricity
    Ax = [[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]
    nx = model.n_states
    Minv = np.linalg.inv(M)

    def rhs(t, z):
        q, v, x = z[:6], z[6:12], z[12:]
        w, b, psi = (float(v_[0]) for v_ in prof.at_segment(*prof.segment(np.array([t]))))
        F = me * ((b * math.sin(psi) + w ** 2 * math.cos(psi)) * e1
                  + (b * math.cos(psi) - w ** 2 * math.sin(psi)) * np.array([0, 0, 1.0]))
        gen = np.concatenate([F, np.cross(r, F) - rot.polar_inertia * b * a])
        fs = S * (model.D0 @ (S * q) + model.D1 @ (S * v) + (model.C @ x if nx else 0.0))
        gyro = np.zeros(6)
        if rot.polar_inertia:
            gyro[3:] = -rot.polar_inertia * w * (np.asarray(Ax) @ v[3:])  # J_p w (phi' x a)
        dv = Minv @ (gen - fs - gyro)
        dx = model.A @ x + model.B @ (S * q) if nx else np.zeros(0)
        return np.concatenate([v, dv, dx])
    return rhs


def _against_solve_ivp(model, platform, prof, t_end, step=1e-3):
    run = simulate_monolithic(model, platform.scaled(L), prof, step, output_step=1e-2)
    rhs = _equations(model, platform, prof)
    z0 = np.zeros(12 + model.n_states)
    sol = solve_ivp(rhs, (0, t_end), z0, method="DOP853", rtol=1e-11, atol=1e-16,
                    t_eval=run.t, max_step=2e-3)
    S = np.array([1, 1, 1, L, L, L])
    q = sol.y[:6].T * S  # to the model's scaled DOFs
    err = np.abs(run.q - q).max(axis=0) / np.abs(q).max(axis=0)
    return run, q, err


@pytest.mark.slow
def test_an_off_centre_turned_rotor_on_springs_and_dashpots_against_solve_ivp():
    """The run-up of the block with its rotor off the centre and turned (every DOF
    responds) against solve_ivp of the equations above with the analytic force."""
    platform = _block_platform()
    soil = _springs_and_dashpots(platform.scaled(L).mass_matrix())
    prof = run_up(beta0=20.0, t_e=3.0, t_f=4.0)
    run, q, err = _against_solve_ivp(soil, platform, prof, 4.0)
    assert np.all(np.abs(q).max(axis=0) > 1e-3 * np.abs(q).max())  # every DOF responds
    # the Hermite forcing's (omega h)^4 / 384 = 3.4e-8 at 60 rad/s and 1 ms bounds it
    assert err.max() < 4e-8, err  # 1.5e-8 here


@pytest.mark.slow
def test_an_off_centre_turned_rotor_on_a_six_dof_soil_with_states_against_solve_ivp():
    """The same with the fully coupled six-DOF network soil (internal states, every block
    of the test soil coupled into one) against solve_ivp."""
    soil, *_ = network_model(6, 2, seed=11, dofs=["ux", "uy", "uz", "rxL", "ryL", "rzL"])
    platform = _block_platform()
    prof = run_up(beta0=20.0, t_e=3.0, t_f=4.0)
    run, q, err = _against_solve_ivp(soil, platform, prof, 4.0)
    assert np.all(np.abs(q).max(axis=0) > 1e-3 * np.abs(q).max())
    assert err.max() < 4e-8, err  # 1.8e-8 here (the Hermite forcing, as above)


def test_gyroscopic_whirl_of_the_coupled_rocking_pair():
    """A symmetric platform with its centre of mass at B (rotations apart from the
    translations), equal inertias I about x and z and equal springs k on rx and rz, no
    damping, a rotor spinning about y with J_p at Omega: the spin couples rx with rz,
    and the pair whirls forward and backward at
    ``w = (+-J_p Omega + sqrt(J_p^2 Omega^2 + 4 I k)) / (2 I)``, the roots of the
    gyroscopic quadratic eigenproblem; the coupled system (scaled DOFs, L = 5 m) has
    them as eigenvalues +-i w, and without spin both are sqrt(k / I)."""
    I_s, Jp, Om, k = 4.0e4, 2.0e3, 150.0, 3.0e8  # kg m^2, kg m^2, rad/s, N m/rad
    slab = Body(1.0e4, (0.0, 0.0, 0.0), ((I_s, 0, 0), (0, 1.2 * I_s, 0), (0, 0, I_s)))
    rotor = Rotor(Body(1.0e3, (0.0, 0.0, 0.0), ((1.0e3, 0, 0), (0, Jp, 0), (0, 0, 1.0e3))),
                  (0.0, 1.0, 0.0), 1e-3, Jp)
    platform = RigidPlatform(slab, rotor)
    It = I_s + 1.0e3
    dofs = ["ux", "uy", "uz", "rxL", "ryL", "rzL"]
    D0 = np.diag([1e9, 1e9, 1e9, k / L ** 2, 5e9 / L ** 2, k / L ** 2])
    soil = SoilModel(np.zeros((0, 0)), np.zeros((0, 6)), np.zeros((6, 0)), D0,
                     np.zeros((6, 6)), dofs, L, [{"dofs": dofs, "states": [0, 0]}])
    lam = build_coupled(soil, platform.scaled(L), Om).eigenvalues()
    root = math.sqrt(Jp ** 2 * Om ** 2 + 4 * It * k)
    forward, backward = (Jp * Om + root) / (2 * It), (-Jp * Om + root) / (2 * It)
    freqs = lam.imag[lam.imag > 0]
    for target in (forward, backward):
        assert np.abs(freqs - target).min() < 1e-13 * target  # 2e-16 here
    assert np.abs(lam.real).max() < 1e-9 * np.abs(lam).max()  # no damping, no growth
    assert forward > math.sqrt(k / It) > backward  # the spin splits the pair
    lam0 = build_coupled(soil, platform.scaled(L), 0.0).eigenvalues()
    f0 = lam0.imag[lam0.imag > 0]
    assert np.sum(np.abs(f0 - math.sqrt(k / It)) < 1e-12 * math.sqrt(k / It)) == 2


def test_a_spinning_rotor_at_constant_speed_against_solve_ivp():
    """J_p > 0 at constant speed: the gyroscopic terms in the monolithic run against
    solve_ivp of the equations (the rotational rows' J_p Omega (phi' x a))."""
    platform = _block_platform(polar=4.0e3)
    soil = _springs_and_dashpots(platform.scaled(L).mass_matrix())
    prof = constant(60.0, 1.0)
    run, q, err = _against_solve_ivp(soil, platform, prof, 1.0)
    assert err.max() < 4e-8, err  # 1.8e-8 here (the Hermite forcing, as above)
    # and the gyroscopic terms matter here: without them the rocking differs
    still = simulate_monolithic(soil, _block_platform(polar=0.0).scaled(L), prof, 1e-3,
                                output_step=1e-2)
    assert np.abs(still.q - run.q).max() > 1e-3 * np.abs(run.q).max()


@pytest.mark.slow
@pytest.mark.parametrize("interpolated", [True, False])
def test_a_spinning_rotor_in_a_run_up_against_solve_ivp(interpolated, monkeypatch):
    """J_p > 0 in a run-up (beta = 20 rad/s^2): the gyroscopic matrix follows the speed
    (held over blocks of 2 ms, 0.04 rad/s, at their mid speed) against solve_ivp of the
    equations with
    G(omega(t)) and the drive's reaction -J_p beta a; the fully coupled network soil.
    Each block's step from the Chebyshev interpolant in the speed (6 nodes here, 2.5e-16
    from the exponential between them), or, where none converges, from the exponential
    (no node counts to try)."""
    import cosim.gyroscopic as gyroscopic

    if not interpolated:
        monkeypatch.setattr(gyroscopic, "NODES", ())
    soil, *_ = network_model(6, 2, seed=11, dofs=["ux", "uy", "uz", "rxL", "ryL", "rzL"])
    platform = _block_platform(polar=2.0e4)
    prof = run_up(beta0=20.0, t_e=3.0, t_f=4.0)
    run, q, err = _against_solve_ivp(soil, platform, prof, 4.0)
    assert run.meta["gyroscopic_blocks"]["count"] == 2000
    facts = run.meta["gyroscopic_interpolant"]
    assert (facts["nodes"] == 6 and facts["error"] < 2.5e-15) if interpolated else \
        facts["nodes"] == 0
    # 4.5e-8 here, both ways (the Hermite forcing's 3.4e-8 at 60 rad/s and the blocks;
    # 10 ms blocks would leave 9.2e-7)
    assert err.max() < 1e-7, err
    still = simulate_monolithic(soil, _block_platform(polar=0.0).scaled(L), prof, 1e-3,
                                output_step=1e-2)
    assert np.abs(still.q - run.q).max() > 1e-2 * np.abs(run.q).max()  # it matters


def test_a_spinning_rotor_cannot_deflate_a_changing_system():
    platform = _block_platform(polar=4.0e3)
    soil = _springs_and_dashpots(platform.scaled(L).mass_matrix())
    with pytest.raises(Exception, match="changes with the speed"):
        simulate_monolithic(soil, platform.scaled(L), run_up(t_e=1.0, t_f=1.0), 1e-3,
                            deflate_coupled=True)


def _whirl_case():
    I_s, Jp, k = 4.0e4, 2.0e3, 3.0e8
    slab = Body(1.0e4, (0.0, 0.0, 0.0), ((I_s, 0, 0), (0, 1.2 * I_s, 0), (0, 0, I_s)))
    rotor = Rotor(Body(1.0e3, (0.0, 0.0, 0.0), ((1.0e3, 0, 0), (0, Jp, 0), (0, 0, 1.0e3))),
                  (0.0, 1.0, 0.0), 1e-3, Jp)
    dofs = ["ux", "uy", "uz", "rxL", "ryL", "rzL"]
    D0 = np.diag([1e9, 1e9, 1e9, k / L ** 2, 5e9 / L ** 2, k / L ** 2])
    soil = SoilModel(np.zeros((0, 0)), np.zeros((0, 6)), np.zeros((6, 0)), D0,
                     np.zeros((6, 6)), dofs, L, [{"dofs": dofs, "states": [0, 0]}])
    return soil, RigidPlatform(slab, rotor), I_s + 1.0e3, Jp, k


def test_the_campbell_diagram_follows_the_whirl_and_finds_its_critical_speeds():
    """The symmetric rocking pair of the whirl test: at every speed the diagram's
    frequencies include the forward and backward whirl of the closed form, and the
    critical speeds are where they meet beta = Omega: sqrt(k / (I - J_p)) (forward) and
    sqrt(k / (I + J_p)) (backward)."""
    from cosim.campbell import campbell

    soil, platform, It, Jp, k = _whirl_case()
    speeds = np.linspace(0.0, 200.0, 2001)
    cb = campbell(soil, platform.scaled(L), speeds)
    for i in (0, 700, 2000):
        Om = speeds[i]
        root = math.sqrt(Jp ** 2 * Om ** 2 + 4 * It * k)
        for target in ((Jp * Om + root) / (2 * It), (-Jp * Om + root) / (2 * It)):
            assert np.abs(cb.frequencies[i] - target).min() < 1e-12 * target
    expected = sorted([math.sqrt(k / (It + Jp)), math.sqrt(k / (It - Jp))])
    assert len(cb.critical) == 2
    for (w, _), e in zip(cb.critical, expected):
        assert abs(w / e - 1) < 1e-6, (w, e)  # linear interpolation on a 0.1 rad/s grid


def test_cosim_modal_six_dof_with_a_platform_file_and_the_campbell_diagram(tmp_path, capsys):
    """``cosim modal`` of a six-DOF model: the platform file, the speed of the gyroscopic
    terms in the output, the groups the soil and the platform couple, the Campbell
    diagram's figure and CSV; a planar model's --campbell is refused naming the reason."""
    import json

    from cosim.cli import main

    soil, *_ = network_model(6, 1, seed=3, dofs=["ux", "uy", "uz", "rxL", "ryL", "rzL"])
    mpath = tmp_path / "six.json"
    soil.to_json(mpath)
    spec = {"foundation": {"mass": 18000.0, "centre_of_mass": [0, 0, 0.2],
                           "inertia": [[59240.0, 0, 0], [0, 59240.0, 0], [0, 0, 117999.0]]},
            "rotor": {"mass": 6000.0, "position": [0.5, 0.0, 5.0], "axis": [0, 1.0, 0],
                      "eccentricity": 1e-3, "polar_inertia": 3000.0,
                      "inertia": [[23000.0, 0, 0], [0, 46000.0, 0], [0, 0, 23000.0]]}}
    pf = tmp_path / "p.json"
    pf.write_text(json.dumps(spec))
    fig = tmp_path / "cb.png"
    assert main(["modal", str(mpath), "--platform", str(pf), "--speed", "120",
                 "--campbell", str(fig), "--campbell-max", "150"]) == 0
    out = capsys.readouterr().out
    assert "rotor speed 120 rad/s" in out and "coupled ux-uy-uz-rxL-ryL-rzL" in out
    assert fig.exists() and fig.with_suffix(".csv").exists()
    rows = np.loadtxt(fig.with_suffix(".csv"), delimiter=",", comments="#", skiprows=2)
    assert rows.shape[0] == 201 and rows[-1, 0] == 150.0
    planar, *_ = network_model(3, 1, seed=3)
    ppath = tmp_path / "planar.json"
    planar.to_json(ppath)
    assert main(["modal", str(ppath), "--campbell", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "six-DOF" in err and "Traceback" not in err


@pytest.mark.parametrize("speed", [40.0, 60.0])
def test_the_steady_response_of_a_spinning_rotor_is_the_time_domain_one(speed):
    """The steady unbalance amplitudes of the frequency domain (fit checks, spectra, the
    accuracy analysis: ``(K - Omega^2 J + i Omega^2 G1) q^ = F^``) against the monolithic
    run at constant speed after the transient (30 s on damped springs, the last 2 s): with
    the gyroscopic term they agree to sampling (6.2e-7 at 60 rad/s); without it they
    would be 2.9-4.4 % off at J_p = 40000 kg m^2."""
    from soil_fmu.response import steady_amplitudes
    from ssi_kernel.speed import constant

    sp = _block_platform(polar=4.0e4).scaled(L)
    soil = _springs_and_dashpots(sp.mass_matrix())
    run = simulate_monolithic(soil, sp, constant(speed, 30.0), 1e-3, output_step=1e-3)
    amp = np.abs(run.q[run.t > 28.0]).max(axis=0)
    ss = steady_amplitudes(soil.frequency_response, sp, [speed], soil.dofs)[0]
    assert np.abs(amp / ss - 1).max() < 5e-6, amp / ss - 1
    spinless = steady_amplitudes(soil.frequency_response, _block_platform().scaled(L),
                                 [speed], soil.dofs)[0]
    assert np.abs(amp / spinless - 1).max() > 0.02  # the gyroscopic term matters here
