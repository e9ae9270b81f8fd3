"""Right answers by default and never a silent wrong one: the passive fit by default, a
gate on bad models, no file lost or changed by a refused command, user errors as one-line
errors (exit 2), negative numbers parsed as numbers."""

from __future__ import annotations

import json

import pytest
from conftest import network_model

from cosim.cli import main
from soil_fmu import datasets
from soil_fmu.model import SoilModel
from soil_fmu.passivity import is_passive_hamiltonian


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    d = tmp_path_factory.mktemp("trust")
    path = d / "stratum.csv"
    datasets.get("stratum").load().to_csv(path)
    return path


CONV = ["--es", "2.5e6", "--diameter", "2", "--cs", "400"]
ORDER = ["--order", "7"]  # the checks here are not about the order (auto is slower)


def _run(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_default_fit_is_passive_and_pade_is_refused_without_force(table, tmp_path, capsys):
    good = tmp_path / "vf.json"
    code, _, _ = _run(["fit", str(table), *CONV, *ORDER, "-o", str(good)], capsys)
    assert code == 0
    model = SoilModel.from_json(good)
    assert model.metadata["method"] == "vf" and is_passive_hamiltonian(model)
    bad = tmp_path / "pade.json"
    bad.write_text("keep me")
    code, _, err = _run(["fit", str(table), *CONV, "--method", "pade", "-o", str(bad)], capsys)
    assert code == 2 and "model not written" in err and "not passive" in err
    assert "--force" in err and bad.read_text() == "keep me"
    code, _, err = _run(["fit", str(table), *CONV, "--method", "pade", "--force", "-o",
                         str(bad)], capsys)
    assert code == 0 and "WARNING" in err and "not passive" in err
    assert SoilModel.from_json(bad).metadata["method"] == "pade"


@pytest.mark.slow
def test_extreme_value_and_order_zero_are_refused(table, tmp_path, capsys):
    lines = table.read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if not ln.startswith("#")) + 3
    cells = lines[i].split(",")
    cells[1] = "1e300"
    lines[i] = ",".join(cells)
    big = tmp_path / "big.csv"
    big.write_text("\n".join(lines) + "\n")
    out = tmp_path / "m.json"
    code, _, err = _run(["fit", str(big), *CONV, "-o", str(out)], capsys)
    assert code == 2 and "check the units" in err and "RuntimeWarning" not in err
    assert not out.exists()
    code, _, err = _run(["fit", str(table), *CONV, "--order", "0", "-o", str(out)], capsys)
    assert code == 2 and "above --max-error 15%" in err and not out.exists()


def test_refused_simulate_options_leave_the_old_result_alone(table, tmp_path, capsys):
    model = tmp_path / "m.json"
    assert main(["fit", str(table), *CONV, *ORDER, "-o", str(model)]) == 0
    res = tmp_path / "r.csv"
    res.write_text("an older result, 48 MB in real life\n")
    for bad, msg in ((["--step", "0"], "must be a positive number"),
                     (["--step", "300"], "longer than the run"),
                     (["--step", "1e-3", "--output-step", "1.5e-3"], "positive multiple"),
                     (["--step", "0.0007"], "does not divide")):
        code, _, err = _run(["simulate", "--soil", str(model), *bad, "-o", str(res)], capsys)
        assert code == 2 and msg in err, (bad, err)
        assert res.read_text() == "an older result, 48 MB in real life\n"
        assert not (tmp_path / "r.partial.csv").exists()


@pytest.mark.slow
def test_outputs_that_would_lose_a_file_or_cannot_be_written(table, tmp_path, capsys):
    model = tmp_path / "m.json"
    assert main(["fit", str(table), *CONV, *ORDER, "-o", str(model)]) == 0
    before = table.read_bytes(), model.read_bytes()
    cases = [
        (["fit", str(table), *CONV, "-o", str(table)], "would overwrite an input"),
        (["simulate", "--soil", str(model), "-o", str(model)], "would overwrite an input"),
        (["fit", str(table), *CONV, "-o", str(tmp_path / "x.json"), "--plot",
          str(tmp_path / "fig.xyz")], "unknown figure format '.xyz'"),
        (["build-fmus", "--soil", str(model), "-o", str(table)], "is a file; -o needs a folder"),
        (["simulate", "--soil", str(model), "-o", "/proc/none/r.csv"], "cannot create the folder"),
        (["fit", str(table), *CONV, "-o", str(tmp_path)], "is a folder; give a file name"),
    ]
    for argv, msg in cases:
        code, _, err = _run(argv, capsys)
        assert code == 2 and msg in err and "internal error" not in err, (argv, err)
        assert len(err.strip().splitlines()) == 1
    assert (table.read_bytes(), model.read_bytes()) == before
    assert not (tmp_path / "x.json").exists()  # the plot name was checked before the fit
    # a missing output folder is created, by every command alike
    code, _, _ = _run(["fit", str(table), *CONV, "-o", str(tmp_path / "new" / "deep" /
                                                          "m.json")], capsys)
    assert code == 0 and (tmp_path / "new" / "deep" / "m.json").exists()


@pytest.mark.slow
def test_negative_numbers_reach_the_value_check_and_useless_options_warn(table, tmp_path,
                                                                         capsys):
    code, _, err = _run(["fit", str(table), "--es", "-2.5e6", "--diameter", "2", "--cs", "400",
                         "-o", str(tmp_path / "m.json")], capsys)
    assert code == 2 and "Es = -2500000.0 must be a positive number" in err
    si = tmp_path / "si.csv"
    ds = datasets.get("stratum")
    ds.load().to_si(**ds.conversion).to_csv(si)
    code, _, err = _run(["fit", str(si), "--es", "2.5e6", "-o", str(tmp_path / "s.json")],
                        capsys)
    assert code == 0 and "--es ignored" in err


def test_simulate_warns_loudly_on_a_non_passive_model(tmp_path, capsys):
    model, *_ = network_model(3, 3, seed=1, scale=(3e8, 2e6, 3e3))
    bad = SoilModel(model.A, model.B, -0.5 * model.C, model.D0, model.D1, model.dofs)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad.to_dict()))
    res = tmp_path / "r.csv"
    code, _, err = _run(["simulate", "--soil", str(path), "--t-e", "1", "--t-end", "1",
                         "--deflate-coupled", "-o", str(res)], capsys)
    assert "WARNING: the soil model" in err and "is NOT passive" in err
    assert code == 0 and "is NOT passive" in res.read_text().splitlines()[1]  # header too
