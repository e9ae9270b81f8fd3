"""Six-DOF tables: reading, blocks, the xz-yz completion, cones and the pile-group
generator in six DOFs, against closed forms and the planar chain."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from soil_fmu import datasets
from soil_fmu.checks import check_matrix_table
from soil_fmu.cones import cone, cone_matrix_table
from soil_fmu.matrix_table import DOFS, exponent, from_planar, read_matrix_table, unit
from soil_fmu.pilegroup import PileGroup, pile_group_table
from soil_fmu.pilegroup6 import (
    NU_PILE,
    _Torsion,
    group_stiffness6,
    pile_group_matrix_table,
    torsional_reaction,
)
from soil_fmu.tables import TableError, read_table

G, NU, RHO, R0 = 5e7, 0.33, 1900.0, 5.0


def test_exponents_and_units_follow_the_contract():
    assert [exponent(*rc) for rc in (("uz", "uz"), ("ux", "ry"), ("ry", "ux"),
                                     ("rz", "rz"))] == [1, 2, 2, 3]
    assert [unit(*rc) for rc in (("ux", "ux"), ("ux", "ry"), ("ry", "ux"),
                                 ("rx", "rx"))] == ["N/m", "N/rad", "N m/m", "N m/rad"]


def test_cone_torsion_against_its_closed_form():
    """Torsion of a disc on a half-space: static 16 G r0^3 / 3 (Reissner-Sagoci, exact),
    S = K [1 + 2x^2/3 + i x^3/3] / (1 + x^2) with x = Omega (9 pi r0 / 32) / cs, and the
    dashpot rho cs pi r0^4 / 2 at high frequency."""
    cs = math.sqrt(G / RHO)
    omega = np.linspace(0.01, 4.0, 60) * cs / R0
    t = cone_matrix_table(G, NU, RHO, R0, omega)
    K = 16 * G * R0 ** 3 / 3
    x = omega * (9 * math.pi * R0 / 32) / cs
    closed = K * (1 + 2 * x ** 2 / 3 + 1j * x ** 3 / 3) / (1 + x ** 2)
    got = t.entry("rz", "rz")
    assert np.max(np.abs(got - closed) / np.abs(closed)) < 1e-14
    w = 1e4 * cs / R0
    dashpot = cone("torsion", G, NU, RHO, R0).stiffness([w])[0].imag / w
    assert dashpot == pytest.approx(RHO * cs * math.pi * R0 ** 4 / 2, rel=1e-6)


def _full_and_partial_csv(table, tmp_path):
    """The table written whole, and with its x-z entries and torsion only."""
    full = tmp_path / "full.csv"
    table.to_csv(full)
    text = full.read_text().splitlines()
    header = next(i for i, ln in enumerate(text) if not ln.startswith("#"))
    cols = text[header].split(",")
    keep = [j for j, c in enumerate(cols) if "uy" not in c and "rx" not in c]
    part = tmp_path / "part.csv"
    part.write_text("\n".join(text[:header] + [",".join(row.split(",")[j] for j in keep)
                                                for row in text[header:]]) + "\n")
    return full, part


@pytest.mark.parametrize("which", ["pile-group", "cone"])
def test_xz_yz_completion_equals_the_explicit_entries(which, tmp_path):
    """A square group (quarter-turn symmetric) computed in six DOFs by the generator,
    whose y-z bending and cap kinematics are its own, against the x-z entries completed
    by `symmetry="xz-yz"` (uy_uy = ux_ux, rx_rx = ry_ry, rx_uy = -ry_ux, uy_rx = -ux_ry)."""
    if which == "pile-group":
        table = pile_group_matrix_table(PileGroup(), np.linspace(0.05, 1.0, 8))
        assert np.max(np.abs(table.entry("ry", "ux"))) > 1.0  # a real coupling to mirror
    else:
        table = cone_matrix_table(G, NU, RHO, R0, dimensionless=True)
    full, part = _full_and_partial_csv(table, tmp_path)
    explicit = read_matrix_table(full)
    completed = read_matrix_table(part, symmetry="xz-yz")
    assert completed.dofs == explicit.dofs == DOFS
    assert np.array_equal(completed.given, explicit.given)
    assert np.max(np.abs(completed.K - explicit.K)) <= 1e-12 * np.max(np.abs(explicit.K))
    # and against the generator's own values (the CSV keeps 10 digits: 3e-10 here)
    assert np.max(np.abs(completed.K - table.K)) <= 2e-9 * np.max(np.abs(table.K))
    without = read_matrix_table(part)
    assert without.dofs == ("ux", "uz", "ry", "rz")


def test_completion_refuses_an_entry_that_contradicts_the_symmetry(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("omega,ux_ux_re,ux_ux_im,uy_uy_re,uy_uy_im\n1,5,1,6,1\n")
    with pytest.raises(TableError, match="uy_uy is given and differs from ux_ux"):
        read_matrix_table(p, symmetry="xz-yz")
    assert read_matrix_table(p).blocks() == [("ux",), ("uy",)]


@pytest.mark.parametrize("name", ["halfspace", "stratum"])
def test_a_planar_table_reads_as_six_dofs_unchanged(name):
    """The planar columns are six-DOF entries: the BEM tables read by the six-DOF reader
    and turned back are the planar reader's, bit for bit."""
    text = (datasets.__file__.rsplit("/", 1)[0] + f"/data/{name}_3x3_theta10.csv")
    planar = read_table(text)
    six = read_matrix_table(text)
    assert six.dofs == ("ux", "uz", "ry")
    assert six.blocks() == [("ux", "ry"), ("uz",)]
    back = six.to_planar()
    assert set(back.components) == set(planar.components)
    for c, v in planar.components.items():
        assert np.array_equal(back.components[c], v), c
    assert np.array_equal(from_planar(planar).K, six.K)
    si6, si = six.to_si(es=2.5e6, diameter=2.0, cs=400.0), planar.to_si(2.5e6, 2.0, 400.0)
    assert np.array_equal(si6.entry("ry", "ux"), si.components["hr"])
    assert np.array_equal(si6.entry("ry", "ry"), si.components["rr"])
    assert np.array_equal(si6.frequency, si.frequency)


@pytest.mark.parametrize("stratum", [None, 15.0])
def test_six_dof_generator_keeps_the_planar_entries(stratum):
    """The paper's raked group: the six-DOF generator's uz, ux, ry entries equal the planar
    generator's (they share the x-z and axial models) to round-off."""
    g = PileGroup(rake_deg=10.0, stratum_H_over_d=stratum)
    a0 = np.array([0.05, 0.4, 0.9])
    six = pile_group_matrix_table(g, a0)
    planar = pile_group_table(g, a0)
    for c, (r, k) in {"zz": ("uz", "uz"), "hh": ("ux", "ux"), "hr": ("ry", "ux"),
                      "rh": ("ux", "ry"), "rr": ("ry", "ry")}.items():
        ref = planar.components[c]
        assert np.max(np.abs(six.entry(r, k) - ref) / np.abs(ref)) < 1e-12, c
    assert six.blocks() == [("ux", "ry"), ("uy", "rx"), ("uz",), ("rz",)]
    # the rakes are in x-z only: the y pair is not the x pair
    assert abs(six.entry("uy", "uy")[0] / six.entry("ux", "ux")[0] - 1) > 0.01


def _bar_head_stiffness(GJ, k, L, K_tip, fixed):
    """Torque per unit head twist of GJ th'' = k th on 0 <= z <= L (z down), by
    collocation (solve_bvp on the real and imaginary parts)."""
    def f(z, y):
        th = y[0] + 1j * y[1]
        dd = k / GJ * th
        return np.vstack([y[2], y[3], dd.real, dd.imag])

    def bc(ya, yb):
        th0 = ya[0] + 1j * ya[1]
        thL, dthL = yb[0] + 1j * yb[1], yb[2] + 1j * yb[3]
        tip = thL if fixed else GJ * dthL + K_tip * thL
        return np.array([th0.real - 1, th0.imag, tip.real, tip.imag])

    z = np.linspace(0, L, 400)
    sol = solve_bvp(f, bc, z, np.zeros((4, z.size)), tol=1e-10, max_nodes=200000)
    assert sol.success
    dth0 = sol.sol(0.0)[2] + 1j * sol.sol(0.0)[3]
    return -GJ * dth0


@pytest.mark.parametrize("stratum", [None, 15.0])
@pytest.mark.parametrize("a0", [0.05, 0.6])
def test_pile_torsion_against_a_collocation_solution(stratum, a0):
    """rz_rz of a single pile under the cap against the torsion bar solved by collocation,
    with the plane-strain reaction S_t (static 4 pi G r0^2, Novak) and the tip's disc."""
    g = PileGroup(rows=1, cols=1, stratum_H_over_d=stratum)
    Kz = group_stiffness6(g, a0)[5, 5]
    Ep = g.Ep_over_Es * (1 + 2j * g.pile_damping)
    Jp = math.pi / 32
    GJ = Ep / (2 * (1 + NU_PILE)) * Jp
    rho_p = (1.0 / (2 * (1 + g.nu))) / g.rho_s_over_rho_p
    k = torsional_reaction(g, a0) - a0 ** 2 * rho_p * Jp
    ref = _bar_head_stiffness(GJ, k, g.L_over_d, _Torsion(g, a0).K_tip, stratum is not None)
    assert abs(Kz - ref) / abs(ref) < 1e-12  # 1.1e-13 here
    # the cap's torsion of one pile carries no lateral lever arm
    assert np.all(np.abs(group_stiffness6(g, a0)[5, :5]) < 1e-12 * abs(Kz))


def test_torsional_reaction_limits():
    g = PileGroup(zeta=0.0)
    Gs = 1.0 / (2 * (1 + g.nu))
    assert torsional_reaction(g, 1e-7).real == pytest.approx(4 * math.pi * Gs * 0.25,
                                                               rel=1e-12)
    a = 400.0  # high frequency: the dashpot rho Vs 2 pi r0^3 (rho = G, Vs = 1)
    assert torsional_reaction(g, a).imag / a == pytest.approx(2 * math.pi * Gs * 0.125,
                                                                rel=1e-4)  # 9.4e-6


def test_a_block_with_a_missing_entry_is_refused_naming_it(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("omega,ux_ux_re,ux_ux_im,ry_ry_re,ry_ry_im,rz_rz_re,rz_rz_im,ux_rz_re,"
                 "ux_rz_im,ry_ux_re,ry_ux_im\n1,5,1,7,1,9,1,0.1,0,0.2,0\n")
    with pytest.raises(TableError, match=r"ry_rz_re/_im, rz_ry_re/_im missing"):
        read_matrix_table(p)
    p.write_text("omega,uy_rx_re,uy_rx_im,uy_uy_re,uy_uy_im\n1,5,1,7,1\n")
    with pytest.raises(TableError, match="rx_rx_re/_im missing"):
        read_matrix_table(p)


@pytest.mark.parametrize("header, message", [
    ("omega,zz_re,zz_im,uz_uz_re,uz_uz_im", "entry uz_uz is given twice"),
    ("omega,ux_ux_re,ux_uy_im", "column missing|needs its real and imaginary"),
    ("omega,ux_uw_re,ux_uw_im", "unknown column"),
])
def test_bad_headers_are_refused_naming_the_column(tmp_path, header, message):
    p = tmp_path / "t.csv"
    n = header.count(",")
    p.write_text(header + "\n" + ",".join(["1"] * (n + 1)) + "\n")
    with pytest.raises(TableError, match=message):
        read_matrix_table(p)


def test_coupled_blocks_are_found_from_the_data():
    """An asymmetric group couples more: entries above round-off join blocks."""
    t = cone_matrix_table(G, NU, RHO, R0, np.array([1.0, 2.0]))
    assert t.blocks() == [(d,) for d in DOFS]
    K = t.K.copy()
    i, j = DOFS.index("uz"), DOFS.index("rx")
    K[:, i, j] = K[:, j, i] = 1e-3 * np.sqrt(np.abs(K[:, i, i] * K[:, j, j]))
    t.K = K
    assert ("uy",) in t.blocks() and ("uz", "rx") in t.blocks()


def test_checks_find_energy_generation_in_a_block():
    t = pile_group_matrix_table(PileGroup(), np.array([0.2, 0.4, 0.6]))
    assert check_matrix_table(t).ok
    i, j = DOFS.index("uy"), DOFS.index("rx")
    t.K[1, i, j] += 3j * abs(t.K[1, i, j]) + 10 * np.sqrt(abs(t.K[1, i, i] * t.K[1, j, j]))
    rep = check_matrix_table(t)
    assert not rep.ok and "block {uy, rx}" in " ".join(rep.errors)


def test_the_symmetry_completes_a_builtin_or_given_planar_table_too():
    """`symmetry` applies to a built-in dataset and to a table object as to a CSV."""
    from cosim import api

    t = api.read_table("stratum", symmetry="xz-yz").table
    assert t.dofs == ("ux", "uy", "uz", "rx", "ry")
    assert np.array_equal(t.entry("uy", "uy"), t.entry("ux", "ux"))
    assert np.array_equal(t.entry("rx", "uy"), -t.entry("ry", "ux"))
    assert np.array_equal(t.entry("uy", "rx"), -t.entry("ux", "ry"))
    given = api.read_table(datasets.get("stratum").load(), symmetry="xz-yz").table
    assert np.array_equal(given.K, t.K)
    assert isinstance(api.read_table("stratum").table, type(datasets.get("stratum").load()))
