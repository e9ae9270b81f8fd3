"""Six-DOF fits: the blocks the data couple, each fitted as a planar block is; an exactly
rational six-DOF soil is recovered to round-off at its true orders; a planar table read
as six DOFs gives today's model."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import network_model, network_response

from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table
from soil_fmu.matrix_table import DOFS, _assemble, read_matrix_table
from soil_fmu.model import SoilModel
from soil_fmu.tables import read_table

L = 5.0
#: the blocks of the test soil: an asymmetric group's sway-rocking-torsion block, the
#: y pair and the vertical, with the internal masses of each network
BLOCKS = ((("ux", "ry", "rz"), 2, 1), (("uy", "rx"), 1, 2), (("uz",), 2, 3))


def _six_dof_network(omega):
    """(table, closed form): a six-DOF table in SI from three spring-dashpot networks
    with internal masses (``network_model``: exactly rational, McMillan degree 2 x the
    masses), and a function giving the exact K(i Omega) [SI] from the networks' Schur
    complements, independent of any realization."""
    nets = []
    for dofs, masses, seed in BLOCKS:
        _, Kt, Ct, m = network_model(len(dofs), masses, seed=seed)
        nets.append((dofs, Kt, Ct, m))

    def exact(om):
        K = np.zeros((len(om), 6, 6), complex)
        for dofs, Kt, Ct, m in nets:
            Ks = network_response(Kt, Ct, m, len(dofs), 1j * np.asarray(om))
            t = np.array([L if d.startswith("r") else 1.0 for d in dofs])  # scaled -> SI
            ix = [DOFS.index(d) for d in dofs]
            K[np.ix_(range(len(om)), ix, ix)] = Ks * t[None, :, None] * t[None, None, :]
        return K

    K = exact(omega)
    entries = {(DOFS[i], DOFS[j]): K[:, i, j] for dofs, *_ in nets for i in
               [DOFS.index(d) for d in dofs] for j in [DOFS.index(d) for d in dofs]}
    return _assemble(omega, "omega", entries, [" six-DOF network"], "network",
                     where="network"), exact


def test_an_exactly_rational_six_dof_soil_is_recovered_at_its_true_orders(omega_grid):
    table, exact = _six_dof_network(omega_grid)
    assert table.blocks() == [("ux", "ry", "rz"), ("uy", "rx"), ("uz",)]
    res = fit_table(table, FitOptions(order="auto", tolerance=1e-6))
    assert res.model.dofs == ["ux", "uy", "uz", "rxL", "ryL", "rzL"]
    orders = {tuple(b.dofs): b.order for b in res.blocks}
    assert orders == {("ux", "ryL", "rzL"): 4, ("uy", "rxL"): 2, ("uz",): 4}
    for b in res.blocks:
        assert max(e["rel_rms"] for e in b.errors.values()) < 1e-14, b.dofs  # 4.5e-16
        assert b.passivity["passive"]
    # between the rows and beyond them, against the networks' closed form, in SI
    om = np.geomspace(0.05, 2000.0, 300)
    model = SoilModel.from_dict(res.model.to_dict())  # through the JSON contract
    t = np.array([L if d.endswith("L") else 1.0 for d in model.dofs])
    Km = model.frequency_response(om) * t[None, :, None] * t[None, None, :]
    Ke = exact(om)
    err = np.max(np.abs(Km - Ke)) / np.max(np.abs(Ke))
    assert err < 1e-14, err  # 3.3e-16 here
    # the blocks stay decoupled: no state of one block drives another's force
    assert np.all(Km[:, DOFS.index("uz"), DOFS.index("ux")] == 0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["stratum", "halfspace"])
def test_a_planar_table_read_as_six_dofs_gives_todays_model(name):
    path = datasets.__file__.rsplit("/", 1)[0] + f"/data/{name}_3x3_theta10.csv"
    conv = datasets.get(name).conversion
    opts = FitOptions(order={"w": 6, "u": 5})
    planar = fit_table(read_table(path), opts, **conv).model
    six = fit_table(read_matrix_table(path), opts, **conv).model
    assert six.dofs == planar.dofs == ["w", "u", "phiL"]
    for key in ("A", "B", "C", "D0", "D1"):
        assert np.array_equal(getattr(six, key), getattr(planar, key)), key


def test_a_six_dof_fit_refuses_the_planar_platforms_weighting():
    ds = datasets.get("cone-halfspace-6dof")
    with pytest.raises(Exception, match="weighting=relative"):
        fit_table(ds.load(), FitOptions(weighting="response"), **ds.conversion)


def test_the_planar_platforms_parameters_on_a_six_dof_model_are_refused(tmp_path, capsys):
    """A sweep of a planar platform parameter on a six-DOF model names the platform file's
    keys and writes nothing; the planar platform's flags on a six-DOF model are refused
    naming the platform file."""
    from cosim.cli import main

    model, *_ = network_model(6, 1, dofs=["ux", "uy", "uz", "rxL", "ryL", "rzL"])
    path = tmp_path / "six.json"
    model.to_json(path)
    for argv, words in (
            (["sweep", "--soil", str(path), "--vary", "e_r=5e-4,8e-4", "-o",
              str(tmp_path / "sweep")], ("six DOFs", "platform file", "rotor.position.x")),
            (["simulate", "--soil", str(path), "--m-r", "5000", "-o",
              str(tmp_path / "r.csv")], ("six DOFs", "--platform"))):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert all(w in err for w in words) and "Traceback" not in err, (argv, err)
    assert not (tmp_path / "r.csv").exists()
    assert not list((tmp_path / "sweep").glob("*"))  # the checked output folder, empty


@pytest.mark.slow
def test_the_six_dof_response_check_against_the_closed_form_platform_on_the_networks(
        omega_grid):
    """The six-DOF response check of the exactly rational soil: the model's peaks per DOF
    against the platform's response computed here in SI, unscaled, from the networks'
    closed form and the bodies' mass matrices written out by hand (slab, and the rotor
    moved and turned as the check platform), on a dense grid refined by golden section."""
    import math

    from scipy.optimize import minimize_scalar

    from ssi_kernel.rigid_platform import check_platform

    table, exact = _six_dof_network(omega_grid)
    res = fit_table(table, FitOptions(order="auto", tolerance=1e-6))
    check = res.response_check()
    assert list(check) == ["ux", "uy", "uz", "rxL", "ryL", "rzL"]  # every DOF responds

    def body(m, c, Ic):  # [[m I, -m [c]x], [m [c]x, Ic + m (c.c I - c c^T)]]
        c = np.asarray(c, float)
        X = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
        return np.block([[m * np.eye(3), -m * X], [m * X, Ic + m * (c @ c * np.eye(3)
                                                                  - np.outer(c, c))]])
    iy_r, iy_f = 196000.0 - 6000 * 25.0, 59960.0 - 18000 * 0.04
    th = math.radians(30.0)
    Rz = np.array([[math.cos(th), -math.sin(th), 0], [math.sin(th), math.cos(th), 0],
                   [0, 0, 1]])
    M = (body(18000.0, (0, 0, 0.2), np.diag([iy_f, iy_f, 2 * iy_f - 18000 * 0.16 / 6]))
         + body(6000.0, (1.0, 0, 5.0), Rz @ np.diag([iy_r / 2, iy_r, iy_r / 2]) @ Rz.T))
    assert np.allclose(M, check_platform().mass_matrix(), rtol=0, atol=1e-9)
    a = Rz @ np.array([0.0, 1.0, 0.0])
    me = 6000.0 * 5e-3 / 6
    F = me * (np.cross(a, [0, 0, 1]) + 1j * np.array([0, 0, 1.0]))  # Re(F e^{i psi})
    Fg = np.concatenate([F, np.cross([1.0, 0, 5.0], F)])
    scale = np.array([1, 1, 1, L, L, L])  # amplitude of rxL = L rx

    def amp(w, i):
        q = np.linalg.solve(exact(np.array([w]))[0] - w ** 2 * M, w ** 2 * Fg)
        return abs(q[i]) * scale[i]
    for i, d in enumerate(check):
        c = check[d]
        grid = np.linspace(*c["band"], 4001)
        vals = np.array([amp(w, i) for w in grid])
        k = int(np.argmax(vals))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        r = minimize_scalar(lambda w, i=i: -amp(w, i), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-10 * hi})
        peak = max(-r.fun, vals.max())
        # 8.9e-16 at worst: the same peak to round-off
        assert abs(c["peak_model"] / peak - 1) < 1e-14, (d, c["peak_model"], peak)


@pytest.mark.slow
def test_cosim_fit_takes_a_platform_file_for_a_six_dof_table(tmp_path, capsys):
    """``--platform FILE`` is the response check's platform of a six-DOF fit; beside the
    planar flags, or on a planar table, it is refused naming both; nothing is written."""
    from cosim.cli import main

    spec = {"foundation": {"mass": 18000.0, "centre_of_mass": [0, 0, 0.2],
                           "inertia": [[59240.0, 0, 0], [0, 59240.0, 0], [0, 0, 117999.0]]},
            "rotor": {"mass": 6000.0, "position": [0.0, 1.5, 5.0], "axis": [1.0, 0, 0],
                      "eccentricity": 1e-3, "inertia": [[46000.0, 0, 0], [0, 23000.0, 0],
                                                        [0, 0, 23000.0]]}}
    pf = tmp_path / "p.json"
    pf.write_text(json.dumps(spec))
    out = tmp_path / "m.json"
    for argv, words in ((["cone-halfspace-6dof", "--platform", str(pf), "--m-r", "5000"],
                         ("--m-r", "--platform")),
                        (["cone-halfspace", "--platform", str(pf)], ("planar", "--platform"))):
        assert main(["fit", *argv, "-o", str(out)]) == 2
        err = capsys.readouterr().err
        assert all(w in err for w in words) and "Traceback" not in err, err
        assert not out.exists()
    assert main(["fit", "cone-halfspace-6dof", "--platform", str(pf), "-o", str(out)]) == 0
    report = capsys.readouterr().out
    assert "response check: the steady-state unbalance response of the given platform" in report
    # the rotor's axis along x at (0, 1.5, 5) m: the force turns in the y-z plane, its
    # moment about B is about x only, and with the centre at x = 0 neither the mass nor the
    # cone soil couples (uy, uz, rx) to (ux, ry, rz): exactly those three respond
    lines = report.split("response check:")[1].splitlines()
    named = {ln.split()[0] for ln in lines[1:] if ln.startswith("  ") and "peak" in ln
             and not ln.strip().startswith("operating")}
    assert named == {"uy", "uz", "rxL"}, named


@pytest.mark.parametrize("dimensionless", [False, True])
def test_the_default_fit_recovers_an_exactly_rational_soil_at_its_true_orders(dimensionless):
    """All defaults (``cosim fit``: order auto with the 0.5 % tolerance): the tolerance is
    a bound, not a target, so order auto goes on while the error falls and stops at the
    networks' true orders, at round-off, in SI and as a dimensionless (a0) table; and the
    planar table of a two-DOF and a one-DOF network the same."""
    from soil_fmu.matrix_table import exponent

    om = np.geomspace(0.5, 200.0, 60)
    table, exact = _six_dof_network(om)
    conv = {}
    if dimensionless:  # k = K / (Es d^n) against a0 = Omega d / cs
        es, d, cs = 2.5e6, 2.0, 400.0
        entries = {(r, c): table.entry(r, c) / (es * d ** exponent(r, c))
                   for r in DOFS for c in DOFS if np.any(table.entry(r, c) != 0)}
        table = _assemble(om * d / cs, "a0", entries, [" six-DOF network"], "network",
                          where="network")
        conv = {"es": es, "diameter": d, "cs": cs}
    res = fit_table(table, **conv)
    orders = {tuple(b.dofs): b.order for b in res.blocks}
    assert orders == {("ux", "ryL", "rzL"): 4, ("uy", "rxL"): 2, ("uz",): 4}, [
        b.notes[0] for b in res.blocks]
    for b in res.blocks:
        assert max(e["rel_rms"] for e in b.errors.values()) < 1e-13, b.dofs  # 4e-16
    t = np.array([L if d_.endswith("L") else 1.0 for d_ in res.model.dofs])
    w = np.geomspace(0.05, 2000.0, 200)
    Km = res.model.frequency_response(w) * t[None, :, None] * t[None, None, :]
    assert np.max(np.abs(Km - exact(w))) / np.max(np.abs(exact(w))) < 1e-13
    # planar: zz of a one-mass network, hh/hr/rr of a two-mass one
    from soil_fmu.tables import ImpedanceTable

    _, Kv, Cv, mv = network_model(1, 1, seed=4)
    _, Kh, Ch, mh = network_model(2, 2, seed=5)
    zz = network_response(Kv, Cv, mv, 1, 1j * om)[:, 0, 0]
    H = network_response(Kh, Ch, mh, 2, 1j * om)
    planar = ImpedanceTable(om, "omega", {"zz": zz, "hh": H[:, 0, 0], "hr": H[:, 1, 0] * L,
                                          "rh": H[:, 0, 1] * L, "rr": H[:, 1, 1] * L ** 2},
                            source="networks")
    res = fit_table(planar)
    assert [b.order for b in res.blocks] == [2, 4], [b.notes[0] for b in res.blocks]
    assert max(max(e["rel_rms"] for e in b.errors.values()) for b in res.blocks) < 1e-13
