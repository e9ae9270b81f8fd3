"""``cosim simulate``, ``cosim modal`` and ``cosim run`` end to end."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.results import read_results

pytestmark = pytest.mark.slow  # subprocesses, clusters or whole runs


def _fit(tmp_path, case="stratum", method="vf"):
    out = tmp_path / f"{case}.json"
    # the paper's orders, as cosim run (order auto, the default, is tested in test_fit.py)
    order = ["--order", "7"] if method == "vf" else []
    assert main(["fit", case, "-o", str(out), "--method", method, *order]) == 0
    return out


def test_simulate_writes_the_results_contract(tmp_path, capsys):
    model = _fit(tmp_path)
    out = tmp_path / "r.csv"
    rc = main(["simulate", "--soil", str(model), "--mode", "monolithic", "--step", "1e-3",
               "--t-e", "9", "--beta0", "20", "--t-end", "10", "--output-step", "2e-3",
               "-o", str(out)])
    assert rc == 0
    cols = read_results(out)
    assert list(cols)[:7] == ["t", "w", "u", "phiL", "v_w", "v_u", "v_phiL"]
    first = out.read_text().splitlines()[0]
    assert first.startswith("# units: t [s]; w, u, phiL [m]") and "fr_phiL = fr_u h_r / L" in first
    assert len(cols["t"]) == 5001 and np.allclose(np.diff(cols["t"]), 2e-3)
    assert "peak |u|" in capsys.readouterr().out
    # the velocity column integrates to the displacement column
    t, u, v = cols["t"], cols["u"], cols["v_u"]
    u_int = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    assert np.abs(u_int - u).max() < 0.02 * np.abs(u).max()


def test_coast_down_reports_the_peak_after_the_start_up_transient(tmp_path, capsys):
    model = _fit(tmp_path)
    out = tmp_path / "cd.csv"
    assert main(["simulate", "--soil", str(model), "--profile", "coast-down", "--omega0", "100",
                 "--beta0", "20", "--t-hold", "5", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "include the start-up transient; during the coast-down (t >= t_hold)" in text


def test_simulate_bad_parameters_are_one_line_errors(tmp_path, capsys):
    model = _fit(tmp_path)
    out = str(tmp_path / "r.csv")
    for extra, msg in ((["--m-r", "-5"], "m_r"), (["--t-e", "300"], "t_E"),
                       (["--step", "0"], "step"), (["--step", "400"], "longer than the run")):
        assert main(["simulate", "--soil", str(model), "-o", out] + extra) == 2
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"dofs": ["w"], "A": [[1.0]], "B": [[1.0]], "C": [[1.0]],
                               "D0": [[1.0]], "D1": [[1.0]]}))
    assert main(["simulate", "--soil", str(bad), "-o", out]) == 2
    assert "unstable" in capsys.readouterr().err


def test_modal_command_writes_csv_and_markdown(tmp_path, capsys):
    model = _fit(tmp_path, "halfspace")
    csv, md = tmp_path / "m.csv", tmp_path / "m.md"
    assert main(["modal", str(model), "--csv", str(csv), "--markdown", str(md)]) == 0
    head = csv.read_text().splitlines()[0]
    assert head == "block,j,alpha,beta,abs_lambda,nu,significant,deflated,note"
    assert "horizontal-rocking" in md.read_text()


#: the output folder of a whole ``cosim run`` made before the tests: .ci/run runs it once
#: (from the wheel, outside the source tree) and names it here, so that the test suite
#: does not repeat the study's two minutes on every run
RUN_OUTPUT = "SSI_COSIM_RUN_OUTPUT"


@pytest.mark.skipif(not os.environ.get(RUN_OUTPUT),
                    reason=f"checks the output of a whole `cosim run`, made once in CI: "
                    f"cosim run -o DIR && {RUN_OUTPUT}=DIR python -m pytest "
                    "tests/test_cli_study.py")
def test_run_produces_the_report():
    """The report and summaries of ``cosim run`` (all defaults): the paper's two cases by
    both fits, their run-ups against the tables' steady state, the six-DOF study, its
    co-simulation against the converged reference."""
    out = Path(os.environ[RUN_OUTPUT])
    page = (out / "report.html").read_text()
    assert "half-space against stratum" in page.lower() and "data:image/png;base64" in page
    assert "<h2>Conclusions" in page and "<h2>Inputs" in page and "Against the paper" in page
    assert "vertical**" not in page and "horizontal-rocking**" not in page
    summary = json.loads((out / "summary.json").read_text())
    for case in ("halfspace", "stratum"):
        for method in ("pade", "vf"):
            peaks = summary["cases"][case]["methods"][method]["peaks_m"]
            steady = summary["cases"][case]["steady_state_from_table_peaks_m"]
            # the run-up peaks agree with the steady-state response of the tables: within
            # 2.3 % (measured 2026-12-17: the stratum's phiL on the vector fit; 1.1 % at
            # most for the others)
            for d in ("w", "u", "phiL"):
                assert abs(peaks[d] / steady[d] - 1) < 0.05, (case, method, d)

    # the six-DOF study beside it: every DOF responds; the slow run-up's peaks (time
    # domain) are the model's steady-state peaks (frequency domain) within 0.42 % (the
    # stratum's rz, measured 2026-12-17), and those straight from the tables within the
    # fit's response check (7.7 % at most: the stratum's rz)
    assert "id='six-dof'>Six degrees of freedom" in page and "Campbell" in page
    six = json.loads((out / "summary_6dof.json").read_text())
    assert set(six) == {"halfspace-6dof", "stratum-6dof"}
    for case, s in six.items():
        for d in ("ux", "uy", "uz", "rx", "ry", "rz"):
            peak = s["peaks_m_rad"][d]
            model = s["steady_state_from_model_peaks_m_rad"][d]
            table = s["steady_state_from_table_peaks_m_rad"][d]
            assert peak > 0 and abs(peak / model - 1) < 0.01, (case, d, peak, model)
            assert abs(peak / table - 1) < 0.1, (case, d, peak, table)
    cs = six["halfspace-6dof"]["cosim"]
    # 1 ms: 0.73-1.5e-6 of the peaks, every DOF (2026-12-18)
    assert cs["step"] == 1e-3 and max(cs["history_errors"].values()) < 1.5e-5


def test_the_six_dof_study_takes_the_users_platform_file(tmp_path, capsys):
    """``cosim run --platform FILE``: the six-DOF study runs on the file's platform (its
    run-up without the spin, its polar inertia the Campbell diagram's): the study's peaks
    are those of the monolithic run on that platform, its critical speeds those of the
    Campbell diagram at that J_p; a bad file, or the file with --no-six-dof, is refused in
    one line before anything is written (the output folder is created first, as for every
    command)."""
    import dataclasses

    from cosim.campbell import campbell
    from cosim.monolithic import simulate_monolithic
    from cosim.study6 import run_study6
    from ssi_kernel.rigid_platform import RigidPlatform
    from ssi_kernel.speed import run_up

    mine = RigidPlatform.paper().with_rotor((0.5, -1.0, 4.0), (-0.6, 0.8, 0.0))
    mine = dataclasses.replace(mine, rotor=dataclasses.replace(mine.rotor,
                                                               polar_inertia=2.0e4))
    prof = run_up(beta0=6.0, t_e=25.0, t_f=26.0)
    st = run_study6(None, cases=("halfspace-6dof",), profile=prof, cosim=False,
                    platform=mine, source="mine.json", log=lambda line: None)
    assert st.polar_inertia == 2.0e4 and st.platform.rotor.polar_inertia == 0.0
    c = st.cases["halfspace-6dof"]
    L = c.fit.model.scaling_length
    spinless = dataclasses.replace(mine, rotor=dataclasses.replace(mine.rotor,
                                                                   polar_inertia=0.0))
    run = simulate_monolithic(c.fit.model, spinless.scaled(L), prof, 1e-3, output_step=0.1)
    assert run.peaks == c.run.peaks
    cb = campbell(c.fit.model, mine.scaled(L), np.linspace(0.0, 200.0, 201))
    assert cb.critical == c.campbell.critical and cb.critical
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**mine.to_dict(), "rotor": {**mine.to_dict()["rotor"],
                                                           "axis": [1.0, 1.0, 0.0]}}))
    good = tmp_path / "p.json"
    good.write_text(json.dumps(mine.to_dict()))
    for argv, msg in ((["--platform", str(bad)], "'rotor.axis' = [1.0, 1.0, 0.0] must be"),
                      (["--platform", str(good), "--no-six-dof"], "--no-six-dof")):
        out = tmp_path / "r"
        assert main(["run", "-o", str(out), *argv]) == 2
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err, err
        assert not out.exists() or not any(out.iterdir())  # nothing written
