"""Impedance sources: Wolf cones (half-space, layer) and the pile-group generator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.cli import main
from soil_fmu.cones import ConeError, cone, cone_table
from soil_fmu.pilegroup import PileGroup, PileGroupError, pile_group_table, single_pile, winkler
from soil_fmu.tables import read_table

G, NU, RHO, R0 = 6e7, 0.3, 1900.0, 2.0
CS = math.sqrt(G / RHO)


# ---------------------------------------------------------------- cones
@pytest.mark.parametrize("motion,kausel", [("horizontal", lambda H: 1 + R0 / (2 * H)),
                                           ("vertical", lambda H: 1 + 1.28 * R0 / H)])
def test_layer_cone_static_stiffness_matches_kausel(motion, kausel):
    c = cone(motion, G, NU, RHO, R0)
    for H in (4.0, 8.0, 16.0):
        K = c.layer_stiffness(np.array([1e-6 * CS / R0]), H)[0]
        assert K.real / c.K == pytest.approx(kausel(H), rel=0.05)
        assert abs(K.imag) < 1e-4 * K.real


def test_layer_cone_has_no_radiation_below_cutoff():
    H = 8.0
    c = cone("horizontal", G, NU, RHO, R0)
    w_cut = math.pi * CS / (2 * H)
    below = np.linspace(0.05, 0.8, 10) * w_cut
    above = np.linspace(1.5, 3.0, 10) * w_cut
    Kb, Ka = c.layer_stiffness(below, H), c.layer_stiffness(above, H)
    # radiation: dashpot coefficient Im K / Omega relative to the half-space's C
    assert np.all(Kb.imag / below < 0.15 * c.C)
    assert np.mean(Ka.imag / above) > 0.5 * c.C
    # layer resonances: the real part oscillates above the cut-off
    assert np.ptp(Ka.real) > 0.1 * c.K


def test_trapped_mass_for_incompressible_soil():
    c = cone("vertical", G, 0.45, RHO, R0)
    assert c.trapped_mass == pytest.approx(2.4 * (0.45 - 1 / 3) * RHO * math.pi * R0 ** 3)
    assert c.c == pytest.approx(2 * CS)
    w = np.array([10.0, 100.0])
    S = c.stiffness(w)
    assert np.allclose(S, c.K + 1j * w * c.C - w ** 2 * c.trapped_mass, rtol=1e-14)


def test_cone_bad_parameters():
    with pytest.raises(ConeError, match="nu"):
        cone("vertical", G, 0.5, RHO, R0)
    with pytest.raises(ConeError, match="r0"):
        cone("vertical", G, NU, RHO, -1.0)
    with pytest.raises(ConeError, match="depth"):
        cone_table(G, NU, RHO, R0, depth=-3.0)


# ---------------------------------------------------------------- single pile
def test_long_pile_matches_hetenyi_closed_form():
    """Semi-infinite beam on Winkler springs (Hetenyi): head flexibility
    u = 2 H lam / k - 2 M lam^2 / k, phi = -2 H lam^2 / k + 4 M lam^3 / k (phi about -y)."""
    g = PileGroup(rows=1, cols=1, L_over_d=80.0, pile_damping=0.0)
    a0 = 1e-3
    k_lat, _ = single_pile(g, a0)
    EI = g.Ep_over_Es * math.pi / 64
    rho_p = 1 / (2 * (1 + g.nu)) / g.rho_s_over_rho_p
    k = winkler(g, a0)[0] - a0 ** 2 * rho_p * math.pi / 4  # the dynamic Winkler modulus
    lam = (k / (4 * EI)) ** 0.25
    # in our convention (rotation and moment about +y) the off-diagonal terms change sign
    F = np.array([[2 * lam / k, 2 * lam ** 2 / k], [2 * lam ** 2 / k, 4 * lam ** 3 / k]])
    assert np.allclose(k_lat, np.linalg.inv(F), rtol=1e-6)


def test_flexible_pile_static_stiffness_against_gazetas():
    """Gazetas (1991), flexible pile in homogeneous soil: K_HH = d Es (Ep/Es)^0.21,
    K_MM = 0.15 d^3 Es (Ep/Es)^0.75, K_HM = -0.22 d^2 Es (Ep/Es)^0.5."""
    for ratio in (300.0, 1000.0, 3000.0):
        g = PileGroup(rows=1, cols=1, L_over_d=40.0, Ep_over_Es=ratio, zeta=0.0,
                      pile_damping=0.0)
        k, _ = single_pile(g, 1e-7)
        assert k[0, 0].real == pytest.approx(ratio ** 0.21, rel=0.15)
        assert k[1, 1].real == pytest.approx(0.15 * ratio ** 0.75, rel=0.15)
        assert k[0, 1].real == pytest.approx(-0.22 * ratio ** 0.5, rel=0.15)


def test_axial_pile_against_the_bar_closed_form():
    """Floating pile: K = EA mu (W + tanh mu L)/(1 + W tanh mu L), W = K_tip/(EA mu)."""
    g = PileGroup(rows=1, cols=1, zeta=0.0, pile_damping=0.0)
    a0 = 1e-8
    _, kax = single_pile(g, a0)
    EA = g.Ep_over_Es * math.pi / 4
    mu = math.sqrt(0.6 * (1 + 0.5 * math.sqrt(a0)) / EA)
    W = 1 / (1 - g.nu ** 2) / (EA * mu)
    t = math.tanh(mu * g.L_over_d)
    assert kax.real == pytest.approx(EA * mu * (W + t) / (1 + W * t), rel=1e-6)
    end_bearing = PileGroup(rows=1, cols=1, zeta=0.0, pile_damping=0.0, stratum_H_over_d=15)
    _, kfix = single_pile(end_bearing, a0)
    assert kfix.real == pytest.approx(EA * mu / math.tanh(mu * 15.0), rel=1e-6)


# ---------------------------------------------------------------- groups
def test_group_effects_have_the_right_trends():
    a0 = np.array([0.01])
    single = pile_group_table(PileGroup(rows=1, cols=1), a0)
    group = pile_group_table(PileGroup(), a0)
    for c in ("zz", "hh"):
        # interaction: a group is softer than 9 independent piles
        assert group.components[c][0].real < 9 * single.components[c][0].real
        assert group.components[c][0].real > single.components[c][0].real
    stratum = pile_group_table(PileGroup(stratum_H_over_d=15.0), a0)
    for c in ("zz", "hh", "rr"):  # end-bearing piles in a stratum: stiffer at low frequency
        assert stratum.components[c][0].real > group.components[c][0].real


def test_stratum_has_no_radiation_damping_below_cutoff():
    a_s = math.pi / (2 * 15.0)  # shear cut-off of the layer
    a0 = np.array([0.3, 0.6, 0.8]) * a_s
    quiet = dict(zeta=0.0, pile_damping=0.0)
    st = pile_group_table(PileGroup(stratum_H_over_d=15.0, **quiet), a0)
    hs = pile_group_table(PileGroup(**quiet), a0)
    for c in ("zz", "hh", "rr"):
        ratio_st = np.abs(st.components[c].imag / st.components[c].real)
        ratio_hs = np.abs(hs.components[c].imag / hs.components[c].real)
        assert np.all(ratio_st < 1e-2), (c, ratio_st)
        assert np.all(ratio_hs > 10 * ratio_st), c


def test_raked_piles_add_coupling_and_horizontal_stiffness():
    a0 = np.array([0.01])
    vert = pile_group_table(PileGroup(stratum_H_over_d=15.0), a0)
    raked = pile_group_table(PileGroup(stratum_H_over_d=15.0, rake_deg=10.0), a0)
    assert raked.components["hh"][0].real > vert.components["hh"][0].real
    # outward raking: compression and tension of the outer rows make a positive moment per
    # horizontal displacement (the BEM table of the stratum has hr = +225 Es d^2)
    assert raked.components["hr"][0].real > 0 > vert.components["hr"][0].real


@pytest.mark.parametrize("kwargs,match", [
    ({"s_over_d": 0.8}, "s/d"), ({"L_over_d": -1.0}, "L/d"), ({"nu": 0.55}, "nu"),
    ({"rows": 0}, "rows"), ({"zeta": -0.1}, "damping"), ({"rake_deg": 60.0}, "rake"),
    ({"stratum_H_over_d": 10.0}, "reach the rock"),
])
def test_pile_group_bad_parameters(kwargs, match):
    with pytest.raises(PileGroupError, match=match):
        PileGroup(**kwargs)


# ---------------------------------------------------------------- CLI
def test_impedance_commands(tmp_path, capsys):
    out, png = tmp_path / "pg.csv", tmp_path / "pg.png"
    assert main(["impedance", "pile-group", "--stratum", "15", "--rake", "10", "--points",
                 "20", "-o", str(out), "--plot", str(png)]) == 0
    t = read_table(out)
    assert t.dimensionless and len(t) == 20 and png.stat().st_size > 10000
    out2 = tmp_path / "cone.csv"
    assert main(["impedance", "cone", "--layer-depth", "20", "-o", str(out2)]) == 0
    t2 = read_table(out2)
    assert not t2.dimensionless and set(t2.components) >= {"zz", "hh", "rr"}
    assert main(["impedance", "pile-group", "--s-over-d", "0.5", "-o", str(out)]) == 2
    assert "s/d must exceed 1" in capsys.readouterr().err
