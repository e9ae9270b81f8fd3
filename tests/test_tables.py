"""Impedance tables: the CSV contract, its errors, SI conversion and selective scaling."""

from __future__ import annotations

import numpy as np
import pytest

from soil_fmu import datasets
from soil_fmu.checks import check_matrix_table, check_table
from soil_fmu.model import ModelError, SoilModel
from soil_fmu.tables import TableError, read_table

GOOD = """# a comment kept as provenance
a0,zz_re,zz_im,hh_re,hh_im,hr_re,hr_im,rr_re,rr_im
0.1,20,1,15,2,-20,-1,1400,100
0.2,19,3,14,4,-21,-2,1300,300
0.3,18,5,13,6,-22,-3,1200,500
"""


def _read(text, name="t.csv"):
    return read_table(name, text=text)


def test_good_table_reads_with_rh_defaulting_to_hr():
    t = _read(GOOD)
    assert t.dimensionless and t.dofs == ["w", "u", "phiL"]
    assert np.array_equal(t.components["rh"], t.components["hr"])
    assert t.comments == [" a comment kept as provenance"]


def test_si_conversion_uses_the_exponent_of_each_component():
    t = _read(GOOD)
    es, d, cs = 2.5e6, 2.0, 400.0
    si = t.to_si(es, d, cs)
    assert np.allclose(si.frequency, t.frequency * cs / d)
    for c, n in (("zz", 1), ("hh", 1), ("hr", 2), ("rh", 2), ("rr", 3)):
        assert np.allclose(si.components[c], t.components[c] * es * d ** n)
    back = si.to_dimensionless(es, d, cs)
    assert np.allclose(back.components["rr"], t.components["rr"])
    # hysteretic damping: Es* = Es (1 + i zeta)
    si2 = t.to_si(es, d, cs, hysteretic_damping=0.05)
    assert np.allclose(si2.components["hh"], si.components["hh"] * (1 + 0.05j))


def test_selective_scaling_eq10():
    text = "omega,hh_re,hh_im,hr_re,hr_im,rh_re,rh_im,rr_re,rr_im\n1,10,1,30,3,40,4,500,50\n"
    t = _read(text)
    dofs, K = t.scaled_matrix(5.0)
    assert dofs == ["u", "phiL"]
    # rows: forces f_u, f_phiL = M_y / L; columns: u, phiL = phi L
    assert K[0, 0, 0] == 10 + 1j
    assert K[0, 0, 1] == pytest.approx((40 + 4j) / 5)  # rh: force per rotation
    assert K[0, 1, 0] == pytest.approx((30 + 3j) / 5)  # hr: moment per displacement
    assert K[0, 1, 1] == pytest.approx((500 + 50j) / 25)


def test_csv_roundtrip(tmp_path):
    t = _read(GOOD)
    path = tmp_path / "x.csv"
    t.to_csv(path)
    u = read_table(path)
    for c in t.components:
        assert np.allclose(u.components[c], t.components[c], rtol=1e-9)


@pytest.mark.parametrize("text,match", [
    ("", "no header"),
    ("# only comments\n", "no header"),
    ("zz_re,zz_im\n1,2\n", "exactly one frequency column"),
    ("a0,omega,zz_re,zz_im\n1,1,1,1\n", "exactly one frequency column"),
    ("a0,zz_re,zz_im,foo\n0.1,1,1,1\n", "column 'foo': unknown column"),
    ("a0,zz_re\n0.1,1\n", "column 'zz_im': column missing"),
    ("a0,zz_re,zz_im\n", "no data rows"),
    ("a0,zz_re,zz_im\n0.1,abc,1\n", "line 2, column 'zz_re': 'abc' is not a number"),
    ("a0,zz_re,zz_im\n0.1,1,nan\n", "line 2, column 'zz_im': 'nan' is not finite"),
    ("a0,zz_re,zz_im\n0.1,1,inf\n", "not finite"),
    ("a0,zz_re,zz_im\n-0.1,1,1\n", "line 2, column 'a0': negative frequency"),
    ("a0,zz_re,zz_im\n0.1,1,1\n0.1,1,2\n", "line 3, column 'a0': repeated frequency"),
    ("a0,zz_re,zz_im\n0.2,1,1\n0.1,1,2\n", "line 3, column 'a0': frequencies not sorted"),
    ("a0,zz_re,zz_im\n0,1,0.3\n0.1,1,2\n", "line 2, column 'zz_im': at zero frequency"),
    ("a0,zz_re,zz_im\n0.1,1,1,4\n", "line 2: 4 cells but the header has 3"),
    ("a0,hh_re,hh_im,hr_re,hr_im\n0.1,1,1,1,1\n", "2x2 block is incomplete"),
    ("a0,hh_re,hh_im,rr_re,rr_im\n0.1,1,1,1,1\n", "coupling hr_re/hr_im is missing"),
    ("a0,zz_re,zz_im,zz_re,zz_im\n0.1,1,1,1,1\n", "repeated column"),
])
def test_bad_tables_give_clear_errors(text, match):
    with pytest.raises(TableError, match=match) as exc:
        _read(text, "bad.csv")
    assert "bad.csv" in str(exc.value)


def test_zero_frequency_with_real_values_is_accepted():
    t = _read("a0,zz_re,zz_im\n0,1,0\n0.1,1,2\n")
    assert t.frequency[0] == 0


def test_missing_file_and_missing_conversion():
    with pytest.raises(TableError, match="file not found"):
        read_table("/nonexistent/table.csv")
    with pytest.raises(TableError, match="needs `es`") as exc:
        _read(GOOD).to_si(diameter=2.0, cs=400.0)
    from cosim.cli import user_message

    assert "needs --es (Es, Pa)" in user_message(exc.value)  # the CLI names its flag
    with pytest.raises(TableError, match="must be a positive number"):
        _read(GOOD).to_si(-1.0, 2.0, 400.0)


def test_fewer_samples_than_unknowns_is_refused():
    from soil_fmu.fitting import FitOptions, fit_table
    from soil_fmu.pade import FitError

    with pytest.raises(FitError, match="fewer than"):
        fit_table(_read(GOOD), FitOptions(order=7), es=2.5e6, diameter=2.0, cs=400.0)


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=pytest.mark.slow) if n.startswith("pilegroup") and n.endswith("6dof")
    else n for n in datasets.names()])  # the six-DOF generator takes 5 s a table
def test_every_builtin_dataset_passes_the_checks(name):
    ds = datasets.get(name)
    table = ds.load()
    rep = check_matrix_table(table) if ds.six_dof else check_table(table)
    assert rep.ok, rep.lines()
    assert table.comments, "built-in data carry their provenance"


def test_checks_catch_energy_generation_and_negative_static_stiffness():
    rep = check_table(_read("a0,zz_re,zz_im\n0.1,-5,1\n0.2,5,-3\n0.3,5,2\n"))
    assert not rep.ok
    text = " ".join(rep.errors)
    assert "energy generation" in text and "static limit" in text


# ---------------------------------------------------------------- model JSON contract
def _tiny_model():
    A = np.array([[-5.0, 20.0], [-20.0, -5.0]])
    return SoilModel(A, [[1.0], [0.0]], [[1e5, 2e4]], [[1e7]], [[1e4]], ["w"],
                     metadata={"z": 1 + 2j, "arr": np.arange(3)})


def test_model_json_roundtrip(tmp_path):
    m = _tiny_model()
    p = tmp_path / "m.json"
    m.to_json(p)
    back = SoilModel.from_json(p)
    om = np.linspace(1, 100, 7)
    assert np.allclose(back.frequency_response(om), m.frequency_response(om), rtol=1e-15)
    assert back.metadata["z"] == [1.0, 2.0]


@pytest.mark.parametrize("mutate,match", [
    (lambda d: d.pop("A"), "missing field"),
    (lambda d: d.update(dofs=["x"]), "'dofs'"),
    (lambda d: d.update(dofs=["phiL", "w"]), "in that order"),
    (lambda d: d.update(B=[[1.0, 2.0]]), "'B' has shape"),
    (lambda d: d.update(D0=[["a"]]), "not a numeric"),
    (lambda d: d.update(C=[[float("nan"), 1.0]]), "NaN"),
    (lambda d: d.update(A=[[5.0, 0.0], [0.0, -1.0]]), "unstable"),
    (lambda d: d.update(scaling_length=-2), "scaling_length"),
])
def test_malformed_model_json_is_refused(mutate, match):
    d = _tiny_model().to_dict()
    mutate(d)
    with pytest.raises(ModelError, match=match):
        SoilModel.from_dict(d, source="bad.json")


def test_model_json_syntax_error(tmp_path):
    p = tmp_path / "m.json"
    p.write_text("{not json")
    with pytest.raises(ModelError, match="not valid JSON"):
        SoilModel.from_json(p)
