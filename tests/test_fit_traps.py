"""The small traps of a fit: a dimensionless table holding SI values, a table without
some DOFs, and the two ways of giving hysteretic damping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim import api
from cosim.cli import main
from soil_fmu.cones import cone_table
from soil_fmu.tables import ImpedanceTable


def _write(table, path):
    path.write_text(table.to_csv())
    return path


def test_a_dimensionless_table_with_si_values_is_refused_with_the_reason(tmp_path, capsys):
    """An a0 column over N/m values fitted silently to K(0) = 1e16 N/m before: now the
    table's checks refuse it, naming the value and the fix (and a0 columns that look like
    rad/s)."""
    si = cone_table(5e7, 0.3, 2000.0, 2.0, omega=np.linspace(1.0, 150.0, 20))
    bad = ImpedanceTable(np.linspace(0.01, 1.0, 20), "a0", dict(si.components), source="x")
    path = _write(bad, tmp_path / "bad.csv")
    assert main(["fit", str(path), "--es", "2.5e6", "--diameter", "2", "--cs", "400",
                 "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err
    assert "look like SI values" in err and "omega [rad/s]" in err, err
    assert not (tmp_path / "m.json").exists()
    rads = ImpedanceTable(si.frequency, "a0", {k: v / 1e8 for k, v in si.components.items()},
                          source="y")
    with pytest.raises(api.Refused, match="looks like rad/s or Hz"):
        api.fit(_write(rads, tmp_path / "rads.csv"), es=2.5e6, diameter=2.0, cs=400.0)


def test_the_dofs_a_table_lacks_are_named_where_the_platform_is_held_in_them(tmp_path,
                                                                             capsys):
    full = cone_table(5e7, 0.3, 2000.0, 2.0, omega=np.linspace(1.0, 150.0, 20))
    c = full.components
    table = ImpedanceTable(full.frequency, "omega", {"zz": c["zz"], "hh": c["hh"]},
                           source="zz-hh")
    fit = api.fit(_write(table, tmp_path / "t.csv"))
    assert fit.model.dofs == ["w", "u"]
    (line,) = api.locked_dof_warnings(fit.model, "t.json")
    assert line.startswith("rocking (phi) locked: the table had no rr (t.json has the "
                           "DOFs w, u)"), line
    assert "the model has no phiL (the table has no rr): the check holds the platform in " \
        "it (locked)" in fit.report()
    fit.save(tmp_path / "t.json")
    assert main(["simulate", "--soil", str(tmp_path / "t.json"), "--beta0", "30",
                 "--t-e", "4", "--t-end", "4.5", "-o", str(tmp_path / "r.csv")]) == 0
    assert "WARNING: rocking (phi) locked" in capsys.readouterr().err
    assert api.locked_dof_warnings(api.fit(_write(full, tmp_path / "f.csv")).model) == []


def test_damping_ratio_and_loss_factor_mean_one_thing():
    """The generators' damping ratio zeta makes K (1 + 2 i zeta); the fit's loss factor
    eta makes Es* = Es (1 + i eta): an undamped dimensionless cone converted with the loss
    factor 2 zeta is the damped cone's SI table, to round-off."""
    G, nu, rho, r0, zeta = 5e7, 0.3, 2000.0, 2.0, 0.04
    cs = math.sqrt(G / rho)
    a0 = np.linspace(0.05, 1.5, 15)
    bare = cone_table(G, nu, rho, r0, omega=a0 * cs / r0, dimensionless=True)
    damped = cone_table(G, nu, rho, r0, omega=a0 * cs / r0, zeta=zeta)
    si = bare.to_si(G, r0, cs, 2 * zeta)
    for k, v in damped.components.items():
        assert np.allclose(si.components[k], v, rtol=1e-12, atol=1e-6 * np.abs(v).max()), k
    # the CLI's two names of the fit's option are one option
    from cosim.cli import build_parser

    p = build_parser()
    a = p.parse_args(["fit", "t.csv", "-o", "m.json", "--hysteretic-damping", "0.08"])
    b = p.parse_args(["fit", "t.csv", "-o", "m.json", "--loss-factor", "0.08"])
    assert a.loss_factor == b.loss_factor == 0.08


def test_a_response_check_off_the_table_ends_the_report_with_a_warning():
    """A fit whose response peaks are more than 3 % off the table's (the built-in
    half-space at order 2) ends its report with one warning per such DOF naming the
    interval between the rows and the likely cause; an exact fit (the cones) with none."""
    from soil_fmu import datasets

    ds = datasets.get("halfspace")
    fit = api.fit("halfspace", order=2, max_error=1.0)
    check = fit.result.response_check()
    off = [d for d, c in check.items() if abs(c["peak_deviation"]) > 0.03]
    assert off, check
    tail = fit.report().rstrip().splitlines()[-len(off):]
    for d, line in zip(off, tail):
        assert line.startswith(f"WARNING: response check: the {d} peak of the model is ")
        assert "rad/s (table's peak at" in line and "likely cause: " in line
    assert ds.paper_order  # the dataset is the paper's table
    exact = cone_table(5e7, 0.3, 2000.0, 2.0, omega=np.linspace(1.0, 150.0, 20))
    assert "WARNING: response check" not in api.fit(exact).report()
