"""``cosim simulate``, ``cosim modal`` and ``cosim run`` end to end."""

from __future__ import annotations

import json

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


def test_run_produces_the_report(tmp_path):
    out = tmp_path / "res"
    assert main(["run", "-o", str(out)]) == 0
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
    assert cs["step"] == 5e-3 and max(cs["history_errors"].values()) < 2e-3
