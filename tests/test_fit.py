"""Rational fits: exact recovery, realizations, deflation, passivity, cones, BEM data."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import network_model, network_response

from soil_fmu import datasets
from soil_fmu.cones import cone, cone_table
from soil_fmu.deflation import DeflationError, deflate
from soil_fmu.fitting import FitOptions, fit_table
from soil_fmu.model import SoilModel
from soil_fmu.pade import FitError, fit_pade
from soil_fmu.passivity import (
    check_passivity,
    dissipation_eigenvalues,
    enforce_passivity,
    hamiltonian_crossings,
    is_passive_hamiltonian,
    passivity_grid,
)
from soil_fmu.vectfit import fit_vector


def rel_err(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_network_model_matches_its_schur_complement(omega_grid):
    model, Kt, Ct, m = network_model(2, 3, seed=4)
    direct = network_response(Kt, Ct, m, 2, 1j * omega_grid)
    assert rel_err(model.frequency_response(omega_grid), direct) < 1e-12


@pytest.mark.parametrize("n_dofs,n_masses,order", [(1, 2, 4), (2, 3, 3)])
def test_pade_recovers_rational_network_to_roundoff(omega_grid, n_dofs, n_masses, order):
    model, Kt, Ct, m = network_model(n_dofs, n_masses, seed=1)
    K = model.frequency_response(omega_grid)
    fit = fit_pade(omega_grid, K, order)
    assert fit.rank_deficiency == 0
    # the polynomials, the contract realization and the descriptor form all agree
    assert rel_err(fit.evaluate(omega_grid), K) < 1e-10
    realized = fit.to_model(model.dofs, 5.0)
    assert realized.n_states == order * n_dofs
    assert rel_err(realized.frequency_response(omega_grid), K) < 1e-10
    # beyond the data (0.1 .. 2x the band), the exact rational function is recovered too
    wide = np.geomspace(0.05, 400.0, 200)
    assert rel_err(realized.frequency_response(wide), model.frequency_response(wide)) < 1e-8
    assert np.allclose(np.sort_complex(realized.poles()), np.sort_complex(model.poles()),
                       rtol=1e-7)


def test_descriptor_form_reproduces_K(omega_grid):
    model, *_ = network_model(2, 2, seed=3)
    fit = fit_pade(omega_grid, model.frequency_response(omega_grid), 2)
    realized = fit.to_model(model.dofs, 5.0)
    Ad, Bd = realized.descriptor()
    n = realized.n_dofs
    for w in (0.7, 33.0, 180.0, 1500.0):
        s = 1j * w
        Z = s * Ad - Bd
        # (s Ad - Bd) [q; x] = [f; 0]  ->  f = (Z_qq - Z_qx Z_xx^-1 Z_xq) q
        Kd = Z[:n, :n] - Z[:n, n:] @ np.linalg.solve(Z[n:, n:], Z[n:, :n])
        mu = s / fit.omega_ref
        Qs = np.polynomial.polynomial.polyval(mu, fit.Q_scaled)
        Ps = np.polynomial.polynomial.polyval(mu, fit.P_scaled)
        Kp = fit.k_ref * np.linalg.solve(Qs, Ps)
        assert rel_err(Kd, Kp) < 1e-11


@pytest.mark.parametrize("n_dofs,n_masses", [(1, 3), (2, 3)])
def test_vector_fit_recovers_network_and_is_stable(omega_grid, n_dofs, n_masses):
    model, *_ = network_model(n_dofs, n_masses, seed=2)
    K = model.frequency_response(omega_grid)
    vf = fit_vector(omega_grid, K, 2 * n_masses)
    realized = vf.to_model(model.dofs, 5.0)
    assert realized.n_states == 2 * n_masses * n_dofs
    assert rel_err(realized.frequency_response(omega_grid), K) < 1e-9
    assert realized.is_stable()
    # reciprocal data give an exactly symmetric model
    Kr = realized.frequency_response(omega_grid)
    assert np.array_equal(Kr, np.swapaxes(Kr, 1, 2)) or n_dofs == 1


def test_higher_order_than_needed_stays_stable_and_accurate(omega_grid):
    model, *_ = network_model(2, 2, seed=5)
    K = model.frequency_response(omega_grid)
    wide = np.geomspace(0.05, 1000.0, 300)
    # vector fitting: extra poles stay stable, the fit stays exact
    vf = fit_vector(omega_grid, K, 8).to_model(model.dofs, 5.0)
    assert vf.is_stable()
    assert rel_err(vf.frequency_response(omega_grid), K) < 1e-8
    assert rel_err(vf.frequency_response(wide), model.frequency_response(wide)) < 1e-6
    # the paper's fit: over-order makes spurious pole-zero pairs (some unstable); deflation
    # moves them and, because they cancel, K is unchanged
    table = _table_from_matrix(omega_grid, K)
    res = fit_table(table, FitOptions(method="pade", order={"u": 5}))
    blk = res.blocks[0]
    assert blk.model.is_stable()
    assert max(e["rel_rms"] for e in blk.errors.values()) < 1e-6
    res_vf = fit_table(table, FitOptions(method="vf", order={"u": 6}))
    assert res_vf.model.is_stable()
    assert max(e["rel_rms"] for e in res_vf.blocks[0].errors.values()) < 1e-8


def _table_from_matrix(omega, K):
    from soil_fmu.tables import ImpedanceTable

    comps = {"hh": K[:, 0, 0], "rh": K[:, 0, 1] * 5.0, "hr": K[:, 1, 0] * 5.0,
             "rr": K[:, 1, 1] * 25.0}
    return ImpedanceTable(np.asarray(omega, float), "omega", comps, source="network")


# ---------------------------------------------------------------- Wolf cones (exact)
@pytest.mark.parametrize("method", ["pade", "vf"])
def test_cone_models_are_recovered_exactly(method):
    G, nu, rho, r0 = 8e7, 0.3, 1900.0, 1.5
    table = cone_table(G, nu, rho, r0)  # nu <= 1/3: no trapped mass, exactly rational
    # translational cones are K + s C (M = 0), the rotational cone has one pole (M = 1)
    res = fit_table(table, FitOptions(method=method, order={"w": 0, "u": 1}),
                    es=None, diameter=None, cs=None)
    for blk in res.blocks:
        assert blk.model.is_stable()
        worst = max(e["rel_rms"] for e in blk.errors.values() if not np.isnan(e["rel_rms"]))
        assert worst < 1e-10, (blk.dofs, worst)
    rock = cone("rocking", G, nu, rho, r0)
    poles = res.blocks[1].model.poles()
    # the rocking cone's pole is -c / z0 (rocking scaled by L^2 does not move it)
    assert np.min(np.abs(poles - (-1.0 / rock.T))) < 1e-8 * (1 / rock.T)


def test_cone_static_and_dashpot_limits():
    G, nu, rho, r0 = 5e7, 0.25, 1800.0, 2.0
    cs = np.sqrt(G / rho)
    cp = cs * np.sqrt(2 * (1 - nu) / (1 - 2 * nu))
    A0, I0, J0 = np.pi * r0 ** 2, np.pi * r0 ** 4 / 4, np.pi * r0 ** 4 / 2
    expect_static = {"vertical": 4 * G * r0 / (1 - nu), "horizontal": 8 * G * r0 / (2 - nu),
                     "rocking": 8 * G * r0 ** 3 / (3 * (1 - nu)), "torsion": 16 * G * r0 ** 3 / 3}
    expect_dashpot = {"vertical": rho * cp * A0, "horizontal": rho * cs * A0,
                      "rocking": rho * cp * I0, "torsion": rho * cs * J0}
    for motion in expect_static:
        c = cone(motion, G, nu, rho, r0)
        assert c.stiffness(np.array([1e-9]))[0].real == pytest.approx(expect_static[motion],
                                                                         rel=1e-12)
        big = 1e6 * cs / r0
        assert (c.stiffness(np.array([big]))[0].imag / big) == pytest.approx(
            expect_dashpot[motion], rel=1e-5)


# ---------------------------------------------------------------- deflation
def test_deflation_keeps_eigenvectors_and_mirrors_unstable_eigenvalues():
    rng = np.random.default_rng(7)
    lam = np.array([-3.0, 2.0, -1 + 5j, -1 - 5j, 0.5 + 8j, 0.5 - 8j])
    X = rng.normal(size=(6, 6))
    J = np.zeros((6, 6))
    J[0, 0], J[1, 1] = -3.0, 2.0
    J[2:4, 2:4] = [[-1, 5], [-5, -1]]
    J[4:6, 4:6] = [[0.5, 8], [-8, 0.5]]
    A = X @ J @ np.linalg.inv(X)
    res = deflate(A)
    assert res.A.dtype == float
    got = np.sort_complex(np.linalg.eigvals(res.A))
    want = np.sort_complex(np.where(lam.real > 0, -lam.real + 1j * lam.imag, lam))
    assert np.allclose(got, want, atol=1e-9)
    assert len(res.original) == 3
    # right eigenvectors are kept: A' X = X J'
    Jn = J.copy()
    Jn[1, 1] = -2.0
    Jn[4:6, 4:6] = [[-0.5, 8], [-8, -0.5]]
    assert np.allclose(res.A @ X, X @ Jn, atol=1e-9)


def test_deflation_of_defective_unstable_eigenvalue_fails_clearly():
    A = np.array([[1.0, 1.0], [0.0, 1.0]])  # Jordan block at +1
    with pytest.raises(DeflationError, match="deflation failed"):
        deflate(A)


def test_unstable_model_is_refused_without_deflation(omega_grid):
    model, *_ = network_model(2, 2, seed=5)
    table = _table_from_matrix(omega_grid, model.frequency_response(omega_grid))
    res = fit_table(table, FitOptions(method="pade", order={"u": 5}))
    assert res.blocks[0].deflated, "this over-order fit has spurious unstable modes"
    with pytest.raises(FitError, match="unstable"):
        fit_table(table, FitOptions(method="pade", order={"u": 5}, deflate=False))
    unstable = fit_table(table, FitOptions(method="pade", order={"u": 5}, deflate=False,
                                           allow_unstable=True))
    assert not unstable.model.is_stable()


# ---------------------------------------------------------------- passivity
def test_passivity_of_a_network_and_of_negative_damping(omega_grid):
    model, *_ = network_model(2, 2, seed=8)
    assert check_passivity(model, omega_grid).passive
    bad = SoilModel(model.A, model.B, model.C, model.D0, model.D1 - 3 * np.abs(model.D1).max(),
                    model.dofs)
    rep = check_passivity(bad, omega_grid)
    assert not rep.passive and rep.violations and rep.d1_min_eig < 0


def test_hamiltonian_test_finds_the_crossing_a_dense_grid_sees():
    """The grid-free passivity test: a passive network has no crossing; with its memory
    force scaled by -0.5 the dissipation changes sign once, where the Hamiltonian matrix
    has its imaginary eigenvalue (337 rad/s); 200,000 log-spaced frequencies agree."""
    model, *_ = network_model(2, 2, seed=3, scale=(3e8, 2e6, 3e3))
    assert hamiltonian_crossings(model).size == 0 and is_passive_hamiltonian(model)
    bad = SoilModel(model.A, model.B, -0.5 * model.C, model.D0, model.D1, model.dofs)
    cross = hamiltonian_crossings(bad)
    w = np.geomspace(0.1, 1e5, 200000)
    g = dissipation_eigenvalues(bad.frequency_response(w)).min(axis=-1)
    seen = w[np.flatnonzero(np.diff(np.sign(g)))]
    assert len(cross) == len(seen) == 1 and not is_passive_hamiltonian(bad)
    assert abs(cross[0] - seen[0]) < 1e-4 * seen[0]  # the grid's own spacing is 7e-5


def test_passivity_enforcement_makes_vector_fit_passive():
    # stratum data, horizontal block at M = 7: the plain vector fit violates passivity
    # (relative margin -3.5e-4, 2026-12-16)
    ds = datasets.get("stratum")
    si = ds.load().symmetrized().to_si(**ds.conversion)
    dofs, K = si.scaled_matrix(5.0)
    Kb = K[:, 1:, 1:]
    vf = fit_vector(si.frequency, Kb, 7)
    before = check_passivity(vf, si.frequency)
    assert not before.passive
    fixed, after = enforce_passivity(vf, si.frequency, Kb)
    assert after.passive
    # independently of the enforcement's own frequency grid: the Hamiltonian test
    assert not is_passive_hamiltonian(vf.to_model(["u", "phiL"], 5.0))
    assert is_passive_hamiltonian(fixed.to_model(["u", "phiL"], 5.0))
    # poles unchanged, the model stays symmetric (reciprocal), the fit changes little
    assert np.array_equal(fixed.poles, vf.poles)
    for M in [fixed.D0, fixed.D1] + list(fixed.residues):
        assert np.array_equal(M, M.T)
    e0 = np.abs(vf.evaluate(si.frequency) - Kb).max()
    e1 = np.abs(fixed.evaluate(si.frequency) - Kb).max()
    assert e1 < 1.5 * e0


# ---------------------------------------------------------------- BEM data
@pytest.mark.slow
@pytest.mark.parametrize("name", datasets.PAPER_CASES)
@pytest.mark.parametrize("method", ["pade", "vf"])
def test_bem_tables_fit_stable_and_reasonably_accurate(name, method):
    ds = datasets.get(name)
    opts = FitOptions(method=method, order=ds.paper_order, refit_after_deflation=True)
    res = fit_table(ds.load(), opts, **ds.conversion)
    assert res.model.is_stable()
    for blk in res.blocks:
        # diagonal entries within some percent RMS (the noisy coupling terms are worse)
        for entry in ("zz", "hh", "phiL_phiL"):
            if entry in blk.errors:
                assert blk.errors[entry]["rel_rms"] < 0.12, (name, method, entry)
    if method == "vf":
        assert all(b.passivity["passive"] for b in res.blocks)
        assert is_passive_hamiltonian(res.model)  # no frequency grid involved


def test_paper_section7_deflation_failure_is_reproduced():
    """The paper: vertical half-space, M = 7 deflation fails, M = 8 works (section 7).

    With the BEM table here the order-7 fit has two unstable modes whose deflation wrecks
    the fit (relative RMS error > 100 %), while at M = 8 the deflated model stays within
    a few percent; refitting C, D0, D1 after deflation repairs M = 7.
    """
    ds = datasets.get("halfspace")
    table = ds.load()
    r7 = fit_table(table, FitOptions(method="pade", order={"w": 7, "u": 7}), **ds.conversion)
    r8 = fit_table(table, FitOptions(method="pade", order={"w": 8, "u": 7}), **ds.conversion)
    e7 = r7.blocks[0].errors["zz"]["rel_rms"]
    e8 = r8.blocks[0].errors["zz"]["rel_rms"]
    assert r7.blocks[0].deflated and r8.blocks[0].deflated
    assert r7.blocks[0].errors_before_deflation["zz"]["rel_rms"] < 0.01
    assert e7 > 1.0 and e8 < 0.05  # measured 12.9 and 0.024 (2026-12-12)
    r7r = fit_table(table, FitOptions(method="pade", order={"w": 7, "u": 7},
                                      refit_after_deflation=True), **ds.conversion)
    assert r7r.blocks[0].errors["zz"]["rel_rms"] < 0.02


def test_m12_is_well_conditioned_on_layered_data():
    ds = datasets.get("stratum")
    si = ds.load().symmetrized().to_si(**ds.conversion)
    _, K = si.scaled_matrix(5.0)
    fit = fit_pade(si.frequency, K[:, 1:, 1:], 12)
    assert fit.condition < 1e6
    assert fit.rank_deficiency == 0


def test_too_few_samples_for_the_order():
    om = np.linspace(1, 10, 5)
    with pytest.raises(FitError, match="too few"):
        fit_pade(om, np.ones(5, complex), 7)


def test_response_check_vanishes_for_an_exact_fit_and_measures_a_real_one():
    """The steady-state unbalance response of the paper's platform from the table and
    from the model: equal to round-off for an exactly recovered cone model; on the stratum
    table's default fit it gives the figures `cosim fit` prints (-1.05 % on u, 2026-12-16)."""
    from cosim.spectra import response_check
    from ssi_kernel.platform import Platform

    table = cone_table(8e7, 0.3, 1900.0, 1.5)
    exact = fit_table(table, FitOptions(method="vf", order={"w": 0, "u": 1})).model
    check = response_check(table, exact, Platform())
    assert max(abs(c["peak_deviation"]) for c in check.values()) < 1e-8
    # between the table's frequencies the table side is a cubic spline: measured 4.1e-8
    assert max(c["curve_deviation"] for c in check.values()) < 4e-7
    ds = datasets.get("stratum")
    res = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order), **ds.conversion)
    check = response_check(ds.load().to_si(**ds.conversion), res.model, Platform())
    assert 1e-5 < abs(check["u"]["peak_deviation"]) < 0.005, check["u"]


def test_auto_order_finds_the_order_of_an_exactly_rational_soil(omega_grid):
    """A spring-dashpot network with 2 internal masses (McMillan degree 4 per block,
    exactly rational): order auto stops at the first order whose passive fit reaches the
    tolerance, which is the true one (4), with the error at round-off; a lower tolerance
    that no order reaches gives the best passive fit and says so."""
    from soil_fmu.tables import ImpedanceTable

    model, Kt, Ct, m = network_model(1, 2)
    K = network_response(Kt, Ct, m, 1, 1j * omega_grid)
    table = ImpedanceTable(np.asarray(omega_grid, float), "omega", {"zz": K[:, 0, 0]},
                           source="network")
    res = fit_table(table, FitOptions(method="vf", order="auto", tolerance=1e-6))
    (blk,) = res.blocks
    assert blk.order == 4, blk.notes
    assert max(e["rel_rms"] for e in blk.errors.values()) < 1e-8
    assert "chosen automatically" in blk.notes[0] and "smallest whose" in blk.notes[0]
    assert blk.passivity["passive"]
    # the paper's Q^-1 P has the same option: the first order that reaches the tolerance
    # (and is stable) is the true one, the error at round-off
    (blk,) = fit_table(table, FitOptions(method="pade", order="auto", tolerance=1e-6)).blocks
    assert blk.order == 4 and blk.model.is_stable(), blk.notes
    assert max(e["rel_rms"] for e in blk.errors.values()) < 1e-8


def test_passivity_check_finds_a_violation_narrower_than_its_grid():
    """K = k + s c - r s / (s^2 + 2 zeta w0 s + w0^2) with zeta = 1e-4: the dissipation is
    negative only on 19.9904-19.9996 rad/s, 0.009 rad/s wide, where the 4000-point
    log grid has a spacing of 0.08 rad/s.  The grid alone sees nothing; the check adds the
    Hamiltonian test's sign changes and the midpoints between them, and reports it."""
    w0, z, r, k, c = 20.0, 1e-4, 4e5, 1e8, 1e6
    model = SoilModel([[0.0, 1.0], [-w0 ** 2, -2 * z * w0]], [[0.0], [1.0]], [[0.0, -r]],
                      [[k]], [[c]], ["w"])
    omega = np.linspace(0.2, 200.0, 50)
    assert dissipation_eigenvalues(model.frequency_response(passivity_grid(omega))).min() > 0
    rep = check_passivity(model, omega)
    assert not rep.passive and len(rep.violations) == 1
    lo, hi = rep.violations[0]
    assert 19.990 < lo <= hi < 19.9996
    w = np.linspace(19.99, 20.01, 200001)  # the closed form on a fine grid
    G = w * c + np.imag(-r * 1j * w / (w0 ** 2 - w ** 2 + 2j * z * w0 * w))
    assert abs(w[G < 0].min() - 19.99041) < 1e-5 and abs(w[G < 0].max() - 19.99958) < 1e-5


def test_set_valued_aaa_recovers_common_poles_to_roundoff():
    """Two entries of an exactly rational function with 5 common poles (a real one, two
    pairs) on +-i Omega: the set-valued AAA start finds those poles (measured 2026-12-17:
    error 1.6e-14 of the largest pole; 4e-15 on 2026-12-16 with another numpy)."""
    from soil_fmu.vectfit import aaa_poles

    poles = np.array([-3.0, -1 + 5j, -1 - 5j, -0.5 + 2j, -0.5 - 2j])
    rng = np.random.default_rng(7)
    res = rng.normal(size=(5, 2)) + 0j
    res[1] += 1j * rng.normal(size=2)
    res[2] = np.conj(res[1])
    res[3] += 1j * rng.normal(size=2)
    res[4] = np.conj(res[3])
    om = np.linspace(0.1, 10.0, 60)
    z = np.concatenate([1j * om, -1j * om])
    F = 2.0 + (res[None] / (z[:, None, None] - poles[None, :, None])).sum(axis=1)
    found = aaa_poles(z, F, 5)
    # matched by distance, not by np.sort_complex (which orders -1 +- 5i by the round-off
    # of the real parts, machine by machine)
    dist = np.abs(found[:, None] - poles[None, :])
    assert len(found) == 5 and sorted(np.argmin(dist, axis=1)) == list(range(5))
    assert dist.min(axis=1).max() < 5e-14 * np.abs(poles).max()


@pytest.mark.slow
def test_nested_vector_fits_do_not_get_worse_with_the_order():
    """fit_vector_orders starts each order from the one below grown by a pole (its residue
    zero reproduces the lower fit), so the weighted least-squares error cannot rise: on the
    stratum's horizontal block it falls from 21 % (M = 1) to 2.05 % (M = 12), measured
    2026-12-16, never rising."""
    from soil_fmu.vectfit import fit_vector_orders

    ds = datasets.get("stratum")
    si = ds.load().symmetrized().to_si(**ds.conversion)
    dofs, K = si.scaled_matrix(5.0)
    fits = fit_vector_orders(si.frequency, K[:, 1:, 1:], 12)
    err = np.array([f.weighted_error for f in fits])
    assert [f.order for f in fits] == list(range(1, 13))
    assert np.all(np.diff(err) <= 1e-9 * err[:-1]), err
    assert err[-1] < 0.025 and err[0] > 0.2
    assert all(np.all(f.poles.real < 0) for f in fits)


def test_vector_fits_converge_with_the_order_on_a_non_rational_impedance():
    """K = k sqrt(1 + i Omega tau) (positive real, a branch cut on s < -1/tau: not
    rational) on 0.5..200 rad/s.  The nested fits converge geometrically: relative RMS
    error 2.1e-2 at M = 1, 6.7e-8 at M = 14, a factor of 2.6 per order on average
    (measured 2026-12-16), never rising, every fit passive."""
    from soil_fmu.vectfit import fit_vector_orders

    om = np.linspace(0.5, 200.0, 100)
    K = 1e8 * np.sqrt(1 + 1j * om / 20.0)
    fits = fit_vector_orders(om, K, 14)
    err = np.array([np.sqrt(np.sum(np.abs(f.evaluate(om)[:, 0, 0] - K) ** 2)
                            / np.sum(np.abs(K) ** 2)) for f in fits])
    assert np.all(np.diff(err) <= 1e-6 * err[:-1]), err
    assert err[13] < 5e-7 and err[6] < 3e-4, err
    assert (err[0] / err[13]) ** (1 / 13) > 2.0
    assert all(check_passivity(f, om).passive for f in fits)


@pytest.mark.slow
def test_hysteretic_soil_is_not_causal_and_the_fit_report_says_so():
    """K = k (1 + 2 i zeta) + i Omega c (frequency-independent material damping, the
    generator tables' model) violates Kramers-Kronig: with ``Im K / Re K`` constant the
    real part would have to grow like Omega^(2 delta / pi).  Vector fits with unstable
    poles allowed converge (7.7e-6 at M = 10, measured 2026-12-16); stable ones stay at
    1.8-2.6 % at every order, and the fit report says why."""
    from soil_fmu.tables import ImpedanceTable
    from soil_fmu.vectfit import fit_vector_orders

    om = np.linspace(0.2, 200.0, 60)
    K = 1e8 * (1 + 0.1j) + 1j * om * 1e6

    def err(f):
        return np.sqrt(np.sum(np.abs(f.evaluate(om)[:, 0, 0] - K) ** 2) / np.sum(np.abs(K) ** 2))
    free = [err(f) for f in fit_vector_orders(om, K, 10, stable=False)]
    stable = [err(f) for f in fit_vector_orders(om, K, 10)]
    assert free[-1] < 8e-5 and min(stable) > 0.01, (free, stable)
    table = ImpedanceTable(om, "omega", {"zz": K}, source="hysteretic")
    (blk,) = fit_table(table, FitOptions(method="vf", order=8)).blocks
    assert blk.causality["unstable_poles"] > 0
    assert blk.causality["unstable_allowed"] < 1e-3 < blk.causality["stable"]
    assert any(n.startswith("causality:") for n in blk.notes)


def test_residue_map_of_the_enforcement_is_the_exact_linear_map():
    """K is linear in residues, D1, D0: the enforcement's analytic map J gives
    K(x + dx) - K(x) = J dx to round-off, and a symmetric fit has only symmetric
    parameters."""
    from soil_fmu.passivity import _param_vector, _response_matrix

    ds = datasets.get("stratum")
    si = ds.load().symmetrized().to_si(**ds.conversion)
    dofs, K = si.scaled_matrix(5.0)
    om = si.frequency
    vf = fit_vector(om, K[:, 1:, 1:], 5, nested=False)
    x0, rebuild = _param_vector(vf)
    assert rebuild.symmetric and len(x0) == 3 * (vf.order + 2)  # 3 entries per matrix
    J = _response_matrix(vf, om, rebuild, x0)
    dx = np.random.default_rng(1).normal(size=len(x0)) * np.abs(x0).clip(min=1.0) * 1e-3
    dK = (rebuild(x0 + dx).evaluate(om) - rebuild(x0).evaluate(om)).ravel()
    assert np.abs(J @ dx - dK).max() < 1e-9 * np.abs(dK).max()


def test_passivity_margin_is_relative_to_the_local_size_of_K():
    """K(s) = k + s c + r / (s + 1) with r > c: the dissipation
    G = Omega (c - r / (Omega^2 + 1)) is negative below 1 rad/s.  Against the local size of
    K there it is a violation of -3e-3 (reported, also with a tolerance of 1e-4); against
    max |K| over the grid up to 2e4 rad/s it would read -1.5e-5 and slip under that
    tolerance."""
    k, c, r = 1e8, 1e6, 2e6
    model = SoilModel([[-1.0]], [[1.0]], [[r]], [[k - r]], [[c]], ["w"])
    omega = np.linspace(0.2, 200.0, 50)
    rep = check_passivity(model, omega, tol=1e-4)
    assert not rep.passive and rep.violations and rep.violations[0][1] < 1.0
    grid = passivity_grid(omega)
    Kg = k - r + 1j * grid * c + r / (1j * grid + 1.0)  # the model in closed form
    G = grid * (c - r / (grid ** 2 + 1.0))
    assert rep.margin == pytest.approx((G / np.abs(Kg)).min(), rel=1e-6)
    assert rep.margin < -1e-3 and (G / np.abs(Kg).max()).min() > -1e-4


def _lowest_rows(name):
    """The built-in table's two lowest rows straight from its CSV, selectively scaled as
    the model: ``dofs, (Omega_0, Re K_0), (Omega_1, Re K_1)``."""
    ds = datasets.get(name)
    si = ds.load().to_si(**ds.conversion).symmetrized()
    dofs, K = si.scaled_matrix(5.0)
    j0, j1 = np.argsort(si.frequency)[:2]
    return dofs, (si.frequency[j0], K[j0].real), (si.frequency[j1], K[j1].real)


@pytest.mark.slow
@pytest.mark.parametrize("name", datasets.names("planar"))
def test_default_fits_keep_the_static_stiffness_and_are_passive(default_fits, name):
    """The default fit (``cosim fit``: order auto, relative weighting) of every built-in
    table: K(0) of the written model (D0 - C A^-1 B) per entry (a coupling term: relative
    to at least 1 % of sqrt(K_ii K_jj)) equal to the table's two lowest rows extrapolated
    to 0 (Re K = K0 + c Omega^2, solved here from the CSV) within the distance of that
    value from the lowest row (the table's own uncertainty: at most 8.3e-5 on the BEM
    half-space and stratum, 4.1e-2 on the pile group's half-space, its coupling; the fits
    sit at that interval's edge, the lowest row's side; until 2026-12-22 they sat at
    -0.5 % of the lowest row); D1 within a
    factor 2 of Im K / Omega at the table's highest frequency; passive by the Hamiltonian
    test; the model runs through the monolithic solver.  Before (2026-12-17, response
    weighting): zz -15 %, hh -13 %, hr -11 %, rr -17 % on the half-space."""
    from cosim.monolithic import simulate_monolithic
    from ssi_kernel.platform import Platform
    from ssi_kernel.speed import run_up

    res = default_fits[name]
    model = res.model
    dofs, (w0, K0), (w1, K1) = _lowest_rows(name)
    assert model.dofs == dofs
    mine = model.static_stiffness()
    static = (w1 ** 2 * K0 - w0 ** 2 * K1) / (w1 ** 2 - w0 ** 2)
    own = np.maximum(np.abs(K0), 0.01 * np.sqrt(np.outer(np.diag(K0), np.diag(K0)))
                     * (1 - np.eye(len(dofs))))
    uncertainty = np.abs(static - K0) / own
    assert np.all(np.abs(mine - static) / own <= uncertainty * (1 + 1e-6) + 1e-9)
    for b in res.blocks:
        d1 = np.diag(b.model.D1) / np.diag(np.asarray(b.limits["dashpot"]["table"]))
        assert np.all((d1 >= 0.5 * (1 - 1e-9)) & (d1 <= 2 * (1 + 1e-9))), d1
    assert is_passive_hamiltonian(model)
    run = simulate_monolithic(model, Platform(), run_up(6.0, 30.0, 32.0), 1e-3)
    assert all(np.isfinite(v) and v > 0 for v in run.peaks.values())


@pytest.mark.slow
def test_the_default_fit_of_the_half_space_runs_through_cosim_simulate(default_fits,
                                                                       tmp_path):
    """The issue's reproduction: `cosim fit halfspace -o hs.json && cosim simulate --soil
    hs.json --mode monolithic` failed with "the coupled system is (nearly) defective
    (eigenvector condition 2.62e+11)"."""
    from cosim.cli import main

    hs = tmp_path / "hs.json"
    default_fits["halfspace"].model.to_json(hs)
    assert main(["simulate", "--soil", str(hs), "--mode", "monolithic", "--beta0", "30",
                 "--t-end", "6", "-o", str(tmp_path / "r.csv")]) == 0
    assert (tmp_path / "r.csv").exists()


def test_response_check_resolves_a_sharp_resonance_between_rows():
    """A rigid disc on a half-space (Wolf's cones, G = 50 MPa, nu = 0.25, rho = 2000,
    r0 = 1 m, no material damping: exactly rational), an omega table of 80 rows to
    a0 = 2: under the paper's platform the rocking resonance at 26.02 rad/s is narrower
    than the table's spacing (4 rad/s) and than the old check's grid (0.16 rad/s, which
    read 7.4e-2 m for a peak of 0.1274 m).  The response check's table peak (cubic splines
    between the rows, refined) against the closed-form steady state on the exact K:
    2.6e-6 (measured 2026-12-17); the exact fit's peak to round-off."""
    from soil_fmu.response import refined_peak, steady_amplitudes
    from ssi_kernel.platform import Platform

    G, nu, rho, r0 = 5e7, 0.25, 2000.0, 1.0
    cs = np.sqrt(G / rho)
    om = np.linspace(2.0 / 80, 2.0, 80) * cs / r0
    table = cone_table(G, nu, rho, r0, om, zeta=0.0)
    pl = Platform()

    def exact(w):
        return cone_table(G, nu, rho, r0, np.atleast_1d(w)).symmetrized().scaled_matrix(5.0)[1]
    dofs = ["w", "u", "phiL"]
    grid = np.linspace(om.min(), om.max(), 20001)
    amp = steady_amplitudes(exact, pl, grid, dofs)
    closed = {d: refined_peak(lambda w, i=i: steady_amplitudes(exact, pl, np.array([w]),
                                                                dofs)[0, i], grid, amp[:, i])
              for i, d in enumerate(dofs)}
    assert closed["phiL"][0] == pytest.approx(0.1274, rel=1e-3)
    assert closed["phiL"][1] == pytest.approx(26.02, abs=0.01)
    res = fit_table(table, FitOptions(order={"w": 0, "u": 1}))
    check = res.response_check()
    for d in dofs:
        assert check[d]["peak_table"] == pytest.approx(closed[d][0], rel=3e-5), d
        assert check[d]["peak_model"] == pytest.approx(closed[d][0], rel=1e-8), d


@pytest.mark.slow
@pytest.mark.parametrize("name", datasets.names("planar"))
def test_a_table_thinned_to_twelve_rows_is_followed_or_the_report_says_where_not(name):
    """Coarse tables are the rule: every built-in table thinned to 12 rows (the lowest,
    the highest and 10 between), fitted by default.  At the rows the local relative error
    stays below 10 % RMS (measured 2026-12-17: 1.4-9.6 %); at the rows left out (they
    check the fit between the data) it stays below twice that plus 3 % except within the
    intervals the fit report names (the table jumps there, or the model and the table's
    interpolation differ: a stratum's cut-off between two rows, the steep rise above the
    near-static row), where it reached 38 % (the pile group's stratum cut-off at 22 rad/s,
    between rows at 20 and 38 rad/s)."""
    from soil_fmu.fitreport import format_report
    from soil_fmu.fitting import between_rows, worst_error
    from soil_fmu.tables import ImpedanceTable
    from soil_fmu.vectfit import local_scale

    ds = datasets.get(name)
    t = ds.load()
    n = len(t.frequency)
    keep = np.unique(np.round(np.linspace(0, n - 1, 12)).astype(int))
    thin = ImpedanceTable(t.frequency[keep], t.frequency_name,
                          {k: v[keep] for k, v in t.components.items()}, t.comments,
                          source=name + "-thin")
    res = fit_table(thin, FitOptions(), **ds.conversion)
    si = t.to_si(**ds.conversion).symmetrized()
    dofs, K = si.scaled_matrix(5.0)
    held = np.setdiff1d(np.arange(n), keep)
    report = format_report(res)
    for b in res.blocks:
        rms = worst_error(b.errors, "local_rms")
        assert rms < 0.10, (b.dofs, rms)
        idx = [dofs.index(d) for d in b.dofs]
        Kb = K[:, idx][:, :, idx]
        Km = b.model.frequency_response(si.frequency)
        ents = [(i, j) for i in range(len(idx)) for j in range(i, len(idx))]
        e = (np.stack([np.abs(Km[:, i, j] - Kb[:, i, j]) for i, j in ents], axis=1)
             / local_scale(Kb, ents)).max(axis=1)
        gaps = between_rows(b)
        for k in held:
            w = si.frequency[k]
            if not any(g["omega"][0] < w < g["omega"][1] for g in gaps):
                assert e[k] <= 2 * rms + 0.03, (b.dofs, w, e[k])
        for g in gaps:
            assert f"{g['omega'][0]:.4g}-{g['omega'][1]:.4g} rad/s" in report


@pytest.mark.slow
def test_the_response_weighting_reproduces_the_response_peaks():
    """``--weighting response`` (cosim run's, for the paper's platform) at the paper's
    orders: the peaks of the steady-state unbalance response from the model within 1.5 %
    of those straight from the table on both BEM tables, with the table's K(0) and D1
    kept (measured 2026-12-17: at most 1.0 %, half-space u)."""
    for name in datasets.PAPER_CASES:
        ds = datasets.get(name)
        res = fit_table(ds.load(), FitOptions(order=ds.paper_order, weighting="response"),
                        **ds.conversion)
        assert is_passive_hamiltonian(res.model)
        worst = max(abs(c["peak_deviation"]) for c in res.response_check().values())
        assert worst < 0.015, (name, worst)
