"""Parameter studies on Dask: rows against separate runs, the exact soil-stiffness scaling,
a real scheduler and workers on 127.0.0.1, resume, failing cases, Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import COSIM

from cosim.cli import main
from cosim.results import read_results
from cosim.sweep import SweepError, parse_vary, read_rows, run_sweep
from soil_fmu.fitting import FitOptions, fit_table
from soil_fmu.model import SoilModel

pytestmark = pytest.mark.slow  # subprocesses, clusters or whole runs

#: a short run-up through the resonances (6 rad/s^2 to 150 rad/s in 25 s)
PROFILE = ["--beta0", "6", "--t-e", "25", "--t-end", "26"]
BASE = {"m_r": 6000.0, "J_r": 196000.0, "e_r": 5.0 / 6.0 * 1e-3, "h_r": 5.0, "m_f": 18000.0,
        "J_f": 59960.0, "h_f": 0.4, "profile": "run-up", "beta0": 6.0, "t_e": 25.0,
        "t_end": 26.0, "omega0": 180.0, "t_hold": 20.0, "step": 2e-3, "mode": "monolithic",
        "algorithm": "ecp"}

@pytest.fixture(scope="module")
def stratum(stratum_vf):
    return stratum_vf


def _peaks_of(csv_path):
    r = read_results(csv_path)
    return {d: float(np.abs(r[d]).max()) for d in ("w", "u", "phiL")}


def test_parse_vary():
    assert parse_vary("e_r=1e-4,2e-4") == ("e_r", [1e-4, 2e-4])
    assert parse_vary("soil_stiffness=0.5:1.5:3") == ("soil_stiffness", [0.5, 1.0, 1.5])
    for bad, msg in (("zeta=1,2", "cannot be varied"), ("e_r", "expected NAME"),
                     ("e_r=a,b", "must be numbers"), ("beta0=1:2:0", "must be numbers"),
                     ("m_r=1,1", "twice")):
        with pytest.raises(SweepError, match=msg):
            parse_vary(bad)


def test_rows_equal_separate_simulate_runs(stratum, tmp_path, capsys):
    """Two cases (soil stiffness and eccentricity varied) on a local cluster: each row's
    peaks equal those of ``cosim simulate`` with the same options (an SI table scaled by
    hand for the stiffness: the simulate run uses the scaled model written to JSON)."""
    model, path = stratum
    out = tmp_path / "study"
    assert main(["sweep", "--soil", str(path), "--vary", "soil_stiffness=0.7",
                 "--vary", "e_r=5e-4,8e-4", "--step", "2e-3", "--workers", "2", *PROFILE,
                 "-o", str(out)]) == 0
    rows = {float(r["e_r"]): r for r in read_rows(out / "sweep.csv")}
    assert len(rows) == 2 and all(r["status"] == "ok" for r in rows.values())
    scaled = tmp_path / "scaled.json"
    model.scaled_stiffness(0.7).to_json(scaled)
    for e_r, row in rows.items():
        res = tmp_path / f"r{e_r}.csv"
        assert main(["simulate", "--soil", str(scaled), "--step", "2e-3", "--output-step",
                     "2e-3", "--e-r", str(e_r), *PROFILE, "-o", str(res)]) == 0
        for d, p in _peaks_of(res).items():
            assert float(row[f"peak_{d}"]) == pytest.approx(p, rel=1e-12), (e_r, d)
        assert float(row["peak_phi"]) == pytest.approx(float(row["peak_phiL"]) / 5.0)
    assert (out / "sweep.png").stat().st_size > 10000


def test_soil_stiffness_equals_a_refit_with_scaled_es_and_cs():
    """On exactly rational data (Wolf's cones of a disc, nu <= 1/3) the scaled model equals
    the fit of the cone table of a soil with alpha G at the same density (so alpha Es and
    sqrt(alpha) cs), to the round-off of the exact recovery."""
    from soil_fmu.cones import cone_table

    G, nu, rho, r0 = 8e7, 0.3, 1900.0, 1.5
    opts = FitOptions(method="vf", order={"w": 0, "u": 1})
    base = fit_table(cone_table(G, nu, rho, r0), opts).model
    w = np.linspace(1.0, 400.0, 60)
    for alpha in (0.5, 1.5):
        refit = fit_table(cone_table(alpha * G, nu, rho, r0), opts).model
        a = base.scaled_stiffness(alpha).frequency_response(w)
        b = refit.frequency_response(w)
        assert np.abs(a - b).max() < 1e-13 * np.abs(b).max(), alpha  # measured 7e-16
        # and it is K_alpha(w) = alpha K(w / sqrt(alpha))
        c = alpha * base.frequency_response(w / np.sqrt(alpha))
        assert np.abs(a - c).max() < 1e-12 * np.abs(c).max()


def test_resume_skips_finished_cases_and_failures_do_not_stop_the_study(stratum, tmp_path):
    model, _ = stratum
    out = tmp_path / "resume"
    first = run_sweep(model, BASE, {"m_f": [18000.0, 20000.0]}, out, workers=1)
    assert (first.ran, first.skipped, first.failed) == (2, 0, 0)
    # a superset with one impossible case (negative foundation mass)
    second = run_sweep(model, BASE, {"m_f": [18000.0, 20000.0, -1.0, 22000.0]}, out,
                       workers=2)
    assert (second.ran, second.skipped, second.failed) == (2, 2, 1)
    rows = {float(r["m_f"]): r for r in read_rows(out / "sweep.csv")}
    assert len(rows) == 4
    assert "m_f = -1.0 must be positive" in rows[-1.0]["status"]
    assert all(rows[m]["status"] == "ok" for m in (18000.0, 20000.0, 22000.0))
    with pytest.raises(SweepError, match="another output folder"):
        run_sweep(model, BASE, {"e_r": [1e-4]}, out, workers=1)


def _start(cmd, log):
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_a_real_scheduler_and_workers_give_the_local_rows(stratum, tmp_path):
    """'dask scheduler' and two 'dask worker' processes on 127.0.0.1, started here and
    stopped by process id: the same rows as the local cluster."""
    model, _ = stratum
    varied = {"soil_stiffness": [0.8, 1.2], "beta0": [5.0, 6.0]}
    local = run_sweep(model, BASE, varied, tmp_path / "local", workers=2)
    sched_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.log", "w")
    procs = [_start([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                     "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file",
                     str(sched_file)], log)]
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        import json

        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            procs.append(_start([sys.executable, "-m", "distributed.cli.dask_worker",
                                 address, "--nthreads", "1", "--no-dashboard", "--host",
                                 "127.0.0.1"], log))
        remote = run_sweep(model, BASE, varied, tmp_path / "remote", scheduler=address)
    finally:
        for p in reversed(procs):
            _stop(p)
        log.close()
    assert remote.ran == 4 and remote.failed == 0
    key = ("soil_stiffness", "beta0")
    a = {tuple(r[k] for k in key): r for r in local.rows}
    b = {tuple(r[k] for k in key): r for r in remote.rows}
    assert a.keys() == b.keys()
    for k in a:
        for col in ("peak_w", "peak_u", "peak_phiL", "peak_v_u", "omega_at_peak_u"):
            assert float(a[k][col]) == float(b[k][col]), (k, col)


def test_ctrl_c_keeps_the_finished_rows(stratum, tmp_path):
    """SIGINT while cases run: exit 130, a message, the finished rows kept; a rerun
    finishes the rest."""
    _, path = stratum
    out = tmp_path / "int"
    # enough cases that the study is still running when the signal comes (a case of this
    # short run-up takes about 0.1 s)
    cmd = [COSIM, "sweep", "--soil", str(path), "--vary",
           "e_r=1e-4:9e-4:60", "--step", "2e-3", "--workers", "1", *PROFILE, "-o", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    csv_path = out / "sweep.csv"
    deadline = time.time() + 120
    while time.time() < deadline and len(read_rows(csv_path)) < 2:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "skips them" in err
    kept = read_rows(csv_path)
    assert 2 <= len(kept) < 60
    assert main(["sweep", "--soil", str(path), "--vary", "e_r=1e-4:9e-4:60", "--step", "2e-3",
                 "--workers", "2", *PROFILE, "-o", str(out)]) == 0
    assert len(read_rows(csv_path)) == 60


def test_bad_sweep_input_is_one_line(stratum, tmp_path, capsys):
    _, path = stratum
    assert main(["sweep", "--soil", str(path), "--vary", "zeta=1", "-o",
                 str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "cannot be varied" in err and "Traceback" not in err
    assert main(["sweep", "--soil", str(path), "--vary", "e_r=1e-4", "--vary", "e_r=2e-4",
                 "-o", str(tmp_path / "x")]) == 2
    assert "twice" in capsys.readouterr().err
    assert SoilModel.from_json(path).n_dofs == 3


def test_sweep_charts_mark_each_peak_with_its_own_limit():
    """A case over the limit only in u was marked on the w and phiL charts too."""
    from cosim.sweepplot import _over

    rows = [{"peak_w": "1e-4", "peak_u": "6e-4", "peak_phiL": "1e-3", "peak_v_w": "0",
             "peak_v_u": "0"},
            {"peak_w": "7e-4", "peak_u": "1e-4", "peak_phiL": "1e-3", "peak_v_w": "0",
             "peak_v_u": "0"}]
    limits = {"displacement": 5e-4}
    assert list(_over(rows, "peak_u", limits)) == [True, False]
    assert list(_over(rows, "peak_w", limits)) == [False, True]
    assert list(_over(rows, "peak_phiL", limits)) == [False, False]
    assert list(_over(rows, "peak_u", {"velocity": 1e-3})) == [False, False]


def test_six_dof_sweep_over_platform_file_keys_equals_separate_runs(tmp_path, capsys):
    """A six-DOF soil and a platform file, the rotor's position and axis varied by the
    file's keys: each row's peaks (ux .. uz [m], rx .. rz [rad]) equal those of ``cosim
    simulate --platform`` on a platform file edited by hand for that case."""
    import json
    import math

    from conftest import network_model
    from test_monolithic_six_dof import _block_platform

    six = ["ux", "uy", "uz", "rxL", "ryL", "rzL"]
    soil, *_ = network_model(6, 2, seed=11, dofs=six)
    mpath = tmp_path / "six.json"
    soil.to_json(mpath)
    data = _block_platform().to_dict()
    pf = tmp_path / "p.json"
    pf.write_text(json.dumps(data))
    prof = ["--beta0", "20", "--t-e", "3", "--t-end", "4"]
    out = tmp_path / "study"
    assert main(["sweep", "--soil", str(mpath), "--platform", str(pf), "--vary",
                 "rotor.position.x=0,1.5", "--vary", "rotor.axis_angle=0,45", "--step",
                 "1e-3", "--workers", "2", *prof, "-o", str(out)]) == 0
    rows = read_rows(out / "sweep.csv")
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    head = (out / "sweep.csv").read_text().splitlines()[1]
    assert "peak_rx [rad]" in head and "peak_v_rz [rad/s]" in head
    for r in rows:
        x, angle = float(r["rotor.position.x"]), math.radians(float(r["rotor.axis_angle"]))
        case = json.loads(json.dumps(data))
        case["rotor"]["position"][0] = x
        case["rotor"]["axis"] = [-math.sin(angle), math.cos(angle), 0.0]
        cpath = tmp_path / f"p_{x}_{r['rotor.axis_angle']}.json"
        cpath.write_text(json.dumps(case))
        res = tmp_path / f"r_{cpath.stem}.csv"
        assert main(["simulate", "--soil", str(mpath), "--platform", str(cpath), "--step",
                     "1e-3", "--output-step", "1e-3", *prof, "-o", str(res)]) == 0
        hist = read_results(res)
        for d in ("ux", "uy", "uz", "rx", "ry", "rz"):
            assert float(r[f"peak_{d}"]) == pytest.approx(float(np.abs(hist[d]).max()),
                                                         rel=1e-12), (r["case"], d)
    assert (out / "sweep.png").stat().st_size > 10000


def test_six_dof_sweep_refusals_name_the_key(stratum, tmp_path, capsys):
    """Planar names on a six-DOF model, platform-file keys on a planar one, a case whose
    platform is impossible, planar flags beside a platform file: one line each, before a
    case runs or a row is written."""
    import json

    from conftest import network_model

    soil, *_ = network_model(6, 2, seed=11, dofs=["ux", "uy", "uz", "rxL", "ryL", "rzL"])
    six = tmp_path / "six.json"
    soil.to_json(six)
    _, planar = stratum
    pf = tmp_path / "p.json"
    from ssi_kernel.rigid_platform import RigidPlatform
    pf.write_text(json.dumps(RigidPlatform.paper().to_dict()))
    for argv, msg in (
            (["--soil", str(six), "--vary", "m_r=1000,2000"], "the soil model has six DOFs"),
            (["--soil", str(planar), "--vary", "rotor.mass=1000"],
             "a key of the six-DOF platform file, and the soil model is planar"),
            (["--soil", str(six), "--vary", "rotor.mass=1000,-5"],
             "'rotor.mass' = -5.0 must be a positive number"),
            (["--soil", str(six), "--platform", str(pf), "--m-r", "5000", "--vary",
              "rotor.mass=1000"], "together"),
            (["--soil", str(planar), "--platform", str(pf), "--vary", "e_r=1e-4"],
             "the soil model is planar")):
        out = tmp_path / "x"
        assert main(["sweep", *argv, "-o", str(out)]) == 2, argv
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err, (argv, err)
        assert not (out / "sweep.csv").exists()
