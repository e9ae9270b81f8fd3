"""The examples in examples/ run as a user runs them, and give the CLI's numbers."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main

pytestmark = pytest.mark.slow

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CASE = ["--profile", "constant", "--omega0", "140", "--t-end", "2"]


def run_example(name, *args, cwd):
    res = subprocess.run([sys.executable, str(EXAMPLES / name), *map(str, args)],
                         capture_output=True, text=True, cwd=cwd, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout


def differences(text, label="difference"):
    return {m.group(1): float(m.group(2)) for m in re.finditer(
        rf"^\s*(\w+): .*{label} ([-+0-9.e]+)%?", text, re.M)}


@pytest.fixture(scope="module")
def case(tmp_path_factory, stratum_vf):
    """The FMUs, and the results CSV of `cosim simulate` (exact, and co-simulated), of the
    stratum at a constant 140 rad/s for 2 s (near its horizontal resonances)."""
    _, model = stratum_vf  # the model JSON's path
    d = tmp_path_factory.mktemp("examples")
    assert main(["build-fmus", "--soil", str(model), "-o", str(d / "fmus"), *CASE]) == 0
    assert main(["simulate", "--soil", str(model), *CASE, "-o", str(d / "exact.csv")]) == 0
    assert main(["simulate", "--soil", str(model), *CASE, "--mode", "cosim",
                 "-o", str(d / "cosim.csv")]) == 0
    return d, model


def test_plain_fmpy_loop_at_the_declared_step_is_within_one_percent(case):
    """(a) The user's own fmpy loop (no import of this project) at the FMUs' declared step
    against `cosim simulate`: peaks within 1 % (measured 0.25 %, 0.48 %, 0.21 %)."""
    d, _ = case
    out = run_example("plain_fmpy.py", d / "fmus", d / "exact.csv", cwd=d)
    tree = ast.parse((EXAMPLES / "plain_fmpy.py").read_text())  # no import of this project
    imported = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import)
                for a in n.names} | {n.module.split(".")[0] for n in ast.walk(tree)
                                     if isinstance(n, ast.ImportFrom) and n.module}
    assert not imported & {"cosim", "soil_fmu", "rotor_fmu", "ssi_kernel"}, imported
    diff = differences(out)
    assert set(diff) == {"w", "u", "phi"} and max(diff.values()) < 1.0, out


def test_plain_fmpy_loop_runs_six_dof_fmus_within_one_percent(tmp_path):
    """(a') The same loop on six-DOF FMUs (it stopped with a traceback before 2026-12-25):
    every port's peak within 1 % of `cosim simulate` (measured 0.06-0.28 %)."""
    from conftest import network_model

    model = tmp_path / "m6.json"
    network_model(6, 2, seed=3, dofs=["ux", "uy", "uz", "rxL", "ryL", "rzL"])[0].to_json(model)
    case = ["--profile", "constant", "--omega0", "60", "--t-end", "2"]
    assert main(["build-fmus", "--soil", str(model), "-o", str(tmp_path / "fmus"), *case]) == 0
    assert main(["simulate", "--soil", str(model), *case, "-o", str(tmp_path / "exact.csv")]) == 0
    out = run_example("plain_fmpy.py", tmp_path / "fmus", tmp_path / "exact.csv", cwd=tmp_path)
    diff = differences(out)
    assert set(diff) == {"ux", "uy", "uz", "rx", "ry", "rz"} and max(diff.values()) < 1.0, out


def test_api_cosim_gives_the_clis_numbers(case):
    """(b) cosim.api.simulate (co-simulation, default coupling): the CLI's co-simulation
    rows to their 10 printed digits, and the exact run to 1e-6 (measured 7e-9 on the peaks,
    1.8e-6 on the history of phiL)."""
    d, model = case
    same = differences(run_example("api_cosim.py", model, d / "cosim.csv", "--omega0", 140,
                                   "--t-end", 2, cwd=d))
    assert max(same.values()) < 1e-9, same
    out = run_example("api_cosim.py", model, d / "exact.csv", "--omega0", 140, "--t-end", 2,
                      cwd=d)
    assert max(differences(out).values()) < 1e-7
    assert max(differences(out, "history").values()) < 2e-5, out


def test_own_closed_form_table_is_fitted_and_its_run_up_peaks_are_its_own(tmp_path):
    """(c) A closed-form table written by the script, fitted, built, run up: the peaks
    equal the closed form's steady peaks within 1 % (measured 0.01-0.10 %)."""
    out = run_example("own_table.py", tmp_path / "own", cwd=tmp_path)
    pct = [float(x) for x in re.findall(r"\(([-+0-9.]+)%\)", out)]
    assert len(pct) == 3 and max(abs(x) for x in pct) < 1.0, out
    assert (tmp_path / "own" / "fmus" / "SoilImpedance.fmu").exists()


def test_dask_sweep_rows_are_the_single_runs(tmp_path, stratum_vf):
    """(d) The two-parameter sweep on a local Dask cluster: nine rows, a chart, and the
    base case's peak equal to a single run of it (the sweep fits the built-in stratum at
    the paper's orders, as the fixture does)."""
    from cosim import api
    from ssi_kernel.speed import run_up

    out = run_example("dask_sweep.py", tmp_path / "sw", "--beta0", 30, cwd=tmp_path)
    rows = re.findall(r"^\s+(\d+)\s+([0-9.]+)\s+([0-9.e+-]+)\s+([0-9.]+)$", out, re.M)
    assert len(rows) == 9 and (tmp_path / "sw" / "sweep.png").exists(), out
    base = next(r for r in rows if r[0] == "18000" and r[1] == "1.00")
    sim = api.simulate(stratum_vf[0], profile=run_up(30.0, 6.0, 7.2))
    assert float(base[2]) == pytest.approx(sim.peaks["u"], rel=1e-4)  # 5 printed digits
    assert np.isfinite(float(base[3]))
