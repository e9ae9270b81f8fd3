"""No silent wrong answer, second round: studies that cannot mix, runs that cannot run
away, inputs that used to end in an internal error, files like any other, envelopes over
every step."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest
from conftest import network_model

from cosim.cli import main
from soil_fmu import datasets


def _run(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def models(tmp_path_factory, stratum_vf):
    """The stratum's vector fit and a spring-dashpot-mass network (another soil), as
    files."""
    d = tmp_path_factory.mktemp("guards")
    other, *_ = network_model(3, 2, seed=3)
    other.to_json(d / "other.json")
    return {"stratum": stratum_vf[1], "other": d / "other.json"}


SHORT = ["--beta0", "60", "--t-end", "2"]


@pytest.mark.slow
def test_a_sweep_folder_belongs_to_one_study(models, tmp_path, capsys):
    """Resuming with another soil, another base case or another step is refused with the
    difference named (it said "skipped 10 already finished" before); new values of the same
    parameter extend the study; --fresh starts over; a failed case has no over_limit."""
    out = tmp_path / "study"
    base = ["sweep", "--soil", str(models["stratum"]), "--workers", "1", *SHORT,
            "--step", "2e-3", "-o", str(out)]
    code, _, _ = _run([*base, "--vary", "m_f=18000,-1"], capsys)
    assert code == 0
    definition = json.loads((out / "study.json").read_text())
    assert definition["base"]["step"] == 2e-3 and len(definition["soil_sha256"]) == 64
    rows = {float(r.split(",")[1]): r for r in (out / "sweep.csv").read_text().splitlines()
            if r and r[0].isdigit()}
    assert rows[-1.0].split(",")[-2] == ""  # the failed case: no over_limit, not 0
    assert (out / "sweep.csv").read_text().startswith("# study: soil ")
    for extra, named in ((["--soil", str(models["other"])], "the soil model"),
                         (["--m-f", "36000"], "m_f"), (["--step", "1e-3"], "step")):
        argv = [*base, "--vary", "m_f=18000,-1", *extra]
        code, _, err = _run(argv, capsys)
        assert code == 2 and "holds another study" in err and named in err, (extra, err)
        assert "--fresh" in err
    code, out_text, _ = _run([*base, "--vary", "m_f=18000,20000"], capsys)
    assert code == 0 and "ran 1 cases" in out_text and "skipped 1" in out_text
    assert json.loads((out / "study.json").read_text())["varied"]["m_f"] == [
        -1.0, 18000.0, 20000.0]
    code, out_text, _ = _run([*base, "--vary", "m_f=18000", "--m-f", "36000", "--fresh"],
                             capsys)
    assert code == 0 and "ran 1 cases" in out_text
    assert len([r for r in (out / "sweep.csv").read_text().splitlines()
                if r and r[0].isdigit()]) == 1


@pytest.mark.slow
def test_fmus_of_another_model_are_refused(models, tmp_path, capsys):
    """`simulate --fmus DIR` with a --soil that is not the model inside the FMUs ran the
    FMUs' model without a word; now it is refused, naming both."""
    fmus = tmp_path / "fmus"
    assert main(["build-fmus", "--soil", str(models["other"]), "-o", str(fmus)]) == 0
    capsys.readouterr()
    code, _, err = _run(["simulate", "--soil", str(models["stratum"]), "--fmus", str(fmus),
                         "--mode", "cosim", *SHORT, "-o", str(tmp_path / "r.csv")], capsys)
    assert code == 2 and "holds another soil model than --soil" in err
    assert not (tmp_path / "r.csv").exists()
    code, _, err = _run(["simulate", "--soil", str(models["other"]), "--fmus", str(fmus),
                         "--mode", "cosim", *SHORT, "-o", str(tmp_path / "r.csv")], capsys)
    assert code == 0 and (tmp_path / "r.csv").exists()


@pytest.mark.parametrize("argv,expect", [
    (["simulate", "--soil", "MODEL", "--t-end", "1e9", "-o", "OUT/r.csv"], "days of work"),
    (["simulate", "--soil", "MODEL", "--step", "1e-9", "--t-end", "250", "-o", "OUT/r.csv"],
     "of work"),
    (["simulate", "--soil", "MODEL", "--t-end", "3000", "--step", "1e-5", "--output-step",
      "1e-5", "-o", "OUT/r.csv"], "rows"),
    (["sweep", "--soil", "MODEL", "--vary", "e_r=1e-4:1e-3:100000", "--vary",
      "m_f=1:2:10000", "-o", "OUT/s"], "this study of 1e+09 cases"),
])
def test_runaway_work_is_refused_with_an_estimate(models, tmp_path, capsys, argv, expect):
    """`simulate --t-end 1e9` wrote 137 MB of partial rows in 2 minutes on its way to fill
    the disk; a billion-case sweep or a run of 2.5e11 steps started without a word.  Each
    is refused before anything is written, with the estimate and the option that allows
    it."""
    argv = [a.replace("MODEL", str(models["stratum"])).replace("OUT", str(tmp_path))
            for a in argv]
    code, _, err = _run(argv, capsys)
    assert code == 2 and expect in err and "--allow-large" in err, err
    assert not any(tmp_path.rglob("*.csv"))


def test_fits_beyond_the_data_or_this_machine_are_refused(tmp_path, capsys):
    """`fit --order 60` on 41 frequencies (more parameters than data) and a table of
    100,000 rows (days of nested fits) are refused with the reason."""
    code, _, err = _run(["fit", "stratum", "--order", "60", "-o", str(tmp_path / "m.json")],
                        capsys)
    assert code == 2 and "fewer than" in err and "lower --order" in err
    om = np.linspace(0.1, 200.0, 100_000)
    big = tmp_path / "long.csv"
    k = 1e8 + 1j * 1e6 * om
    big.write_text("omega,zz_re,zz_im\n" + "\n".join(
        f"{w:.8g},{z.real:.8g},{z.imag:.8g}" for w, z in zip(om, k)) + "\n")
    code, _, err = _run(["fit", str(big), "-o", str(tmp_path / "m.json")], capsys)
    assert code == 2 and "would take about" in err and "--allow-large" in err
    assert not (tmp_path / "m.json").exists()


def test_inputs_that_ended_in_an_internal_error(models, tmp_path, capsys):
    """A table near the float range, a model with C near 1e300, `sweep --step nan`, a
    table whose Im K < 0 (its checks said FAILED and it was fitted anyway): one-line
    errors (exit 2), no traceback, nothing written."""
    t = datasets.get("stratum").load()
    comps = dict(t.components)
    comps["zz"] = comps["zz"] * 1e290
    big = tmp_path / "big.csv"
    type(t)(t.frequency, t.frequency_name, comps, source="big").to_csv(big)
    code, _, err = _run(["fit", str(big), "--es", "2.5e6", "--diameter", "2", "--cs", "400",
                         "--order", "3", "-o", str(tmp_path / "m.json")], capsys)
    assert code == 2 and "internal error" not in err and "units" in err, err
    d = json.loads(models["stratum"].read_text())
    d["C"] = (np.array(d["C"]) * 1e300).tolist()
    huge = tmp_path / "huge.json"
    huge.write_text(json.dumps(d))
    code, _, err = _run(["simulate", "--soil", str(huge), *SHORT, "-o",
                         str(tmp_path / "r.csv")], capsys)
    assert code == 2 and "internal error" not in err, err
    code, _, err = _run(["sweep", "--soil", str(models["stratum"]), "--vary", "e_r=1e-4",
                         "--step", "nan", "-o", str(tmp_path / "s")], capsys)
    assert code == 2 and "positive number" in err
    comps = dict(t.components)
    comps["zz"] = comps["zz"].real - 1j * np.abs(comps["zz"].imag)
    neg = tmp_path / "neg.csv"
    type(t)(t.frequency, t.frequency_name, comps, source="neg").to_csv(neg)
    code, out, err = _run(["fit", str(neg), "--es", "2.5e6", "--diameter", "2", "--cs",
                           "400", "--order", "3", "-o", str(tmp_path / "m.json")], capsys)
    assert code == 2 and "fails its checks" in err and "--force" in err
    assert not (tmp_path / "m.json").exists()


@pytest.mark.slow
def test_files_are_written_like_any_other_and_a_bom_table_reads(tmp_path, capsys):
    """Models and tables were written 0600 (mkstemp's mode) while other outputs were 0644;
    an Excel "CSV UTF-8" table (with a byte order mark) was refused as '\\ufeffa0'."""
    old = os.umask(0o022)
    try:
        assert main(["dataset", "stratum", "-o", str(tmp_path / "t.csv")]) == 0
        assert main(["fit", str(tmp_path / "t.csv"), "--es", "2.5e6", "--diameter", "2",
                     "--cs", "400", "--order", "7", "-o", str(tmp_path / "m.json")]) == 0
    finally:
        os.umask(old)
    for name in ("t.csv", "m.json"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + (tmp_path / "t.csv").read_bytes())
    capsys.readouterr()
    code, _, err = _run(["fit", str(bom), "--es", "2.5e6", "--diameter", "2", "--cs", "400",
                         "--order", "7", "-o", str(tmp_path / "b.json")], capsys)
    assert code == 0, err


def test_a_short_run_needs_only_its_end_time(models, tmp_path, capsys):
    """`--t-end 5` alone failed on the run-up's t_E = 180 s; now the run-up accelerates
    until the end of the shorter run; `--name` with Python FMUs is refused (it was
    ignored)."""
    code, out, err = _run(["simulate", "--soil", str(models["stratum"]), "--t-end", "5",
                           "-o", str(tmp_path / "r.csv")], capsys)
    assert code == 0 and "run-up 1 rad/s^2 for 5 s to 5 rad/s" in out, (out, err)
    code, _, err = _run(["build-fmus", "--soil", str(models["stratum"]), "--backend",
                         "python", "--name", "Mine", "-o", str(tmp_path / "f")], capsys)
    assert code == 2 and "--name sets the modelIdentifier of the native FMUs" in err


def test_the_envelope_comes_from_every_step(stratum_vf):
    """The report's envelopes came from the 5 ms output rows, which at 157 rad/s sample the
    motion every pi/4: a notch of -4.3 % in the half-space's envelopes.  The solver's
    envelope (max |q| over every step per 0.5 s window) from a run with 5 ms rows equals
    the envelope of the rows of the same run written at every step."""
    from cosim.monolithic import simulate_monolithic
    from ssi_kernel.platform import Platform
    from ssi_kernel.speed import run_up

    model, _ = stratum_vf
    prof = run_up(20.0, 8.0, 9.0)
    sparse = simulate_monolithic(model, Platform(), prof, 1e-3, output_step=5e-3)
    dense = simulate_monolithic(model, Platform(), prof, 1e-3)
    e = sparse.envelope
    win = np.floor(np.round(dense.t[1:] / 0.5, 9)).astype(int)  # window of each step end
    for i, d in enumerate(model.dofs):
        ref = np.array([np.abs(dense.q[1:, i][win == k]).max() for k in range(len(e["t"]))])
        assert np.allclose(e["env"][:, i], ref, rtol=1e-12, atol=0), d
        wr = np.floor(np.round(sparse.t[1:] / 0.5, 9)).astype(int)
        rows = np.array([np.abs(sparse.q[1:, i][wr == k]).max() for k in range(len(e["t"]))])
        assert np.all(rows <= e["env"][:, i] * (1 + 1e-12))
        assert (1 - rows / e["env"][:, i]).max() > 0.01, d  # the rows miss peaks


@pytest.mark.slow
def test_no_progress_bar_in_redirected_stderr(models, tmp_path):
    """Progress bars were written into a redirected stderr (a log file full of carriage
    returns); now only on a terminal."""
    import subprocess

    from conftest import COSIM

    res = subprocess.run([COSIM, "simulate", "--soil", str(models["stratum"]), "--mode",
                          "cosim", "--step", "1e-3", *SHORT, "-o", str(tmp_path / "r.csv")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "\r" not in res.stderr and "it/s" not in res.stderr and "step/s" not in res.stderr


def test_every_help_page_prints_its_percent_signs_once():
    """argparse %-formats the options' help but not a description: a description's '%%'
    reached the user as '%%' (build-fmus, modal)."""
    from cosim.cli import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.choices and isinstance(a.choices, dict)]
    for name, p in sub.choices.items():
        assert "%%" not in p.format_help(), name
