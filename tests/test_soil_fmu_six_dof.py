"""The soil FMU of a six-DOF model, every DOF in one coupled block (an asymmetric group):
ports ux .. rz, units, conformance, the bare C host, fmpy's model-exchange solver and the
Python backend against the closed form of the model."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import network_model
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from cosim.fmi import Slave
from cosim.fmubuild import build_soil_fmu
from cosim.harmonic import closed_form_force, drive_me_fmu, drive_soil_fmu
from cosim.nativebuild import find_compiler

pytestmark = pytest.mark.slow

PORTS = ["ux", "uy", "uz", "rx", "ry", "rz"]
DOFS6 = ["ux", "uy", "uz", "rxL", "ryL", "rzL"]
Q = np.array([1e-4, -6e-5, 2e-4, 3e-5, -5e-5, 4e-5])  # model DOFs [m]
needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")


@pytest.fixture(scope="module")
def six(tmp_path_factory):
    """A 6-DOF spring-dashpot network with 3 internal masses: one block coupling every
    DOF, 6 states; its native and Python soil FMUs."""
    model, *_ = network_model(6, 3, seed=7, dofs=DOFS6)
    d = tmp_path_factory.mktemp("six")
    out = {"model": model, "dir": d,
           "python": build_soil_fmu(model, d / "py" / "Soil6.fmu", backend="python")}
    if find_compiler() is not None:
        out["native"] = build_soil_fmu(model, d / "c" / "Soil6.fmu", backend="native")
    return out


def _scale(model):
    return np.array([model.scaling_length if d.endswith("L") else 1.0 for d in model.dofs])


@pytest.mark.parametrize("backend", ["native", "python"])
def test_six_dof_soil_fmu_has_the_ports_and_units_of_its_dofs(six, backend):
    if backend not in six:
        pytest.skip("no C compiler")
    fmu = six[backend]
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    var = {v.name: v for v in md.modelVariables}
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs[:12] == PORTS + [f"v_{p}" for p in PORTS]
    units = {p: var[p].declaredType.unit if var[p].declaredType else var[p].unit
             for p in PORTS}
    assert [var[p].unit for p in PORTS] == ["m"] * 3 + ["rad"] * 3, units
    assert [var[f"f_{p}"].unit for p in PORTS] == ["N"] * 3 + ["N.m"] * 3
    assert var["D0[1,4]"].unit == "N/rad" and var["D0[4,1]"].unit == "N"  # N m/m
    assert var["D0[6,6]"].unit == "N.m/rad" and var["D1[2,5]"].unit == "N.s/rad"
    assert all(v.unit or v.declaredType for v in md.modelVariables if v.type == "Real")


@needs_cc
def test_six_dof_native_fmu_passes_fmutool_check(six):
    fmutool = Path(sys.executable).with_name("fmutool")
    res = subprocess.run([str(fmutool), "-input", str(six["native"]), "-check"],
                         capture_output=True, text=True, timeout=120)
    log = res.stdout + res.stderr
    assert res.returncode == 0 and "No semantic error" in log, log


@needs_cc
def test_bare_c_host_gets_the_six_dof_force_K_Q(six, tmp_path):
    """The six-DOF binary in the bare C host (no Python), driven by q = Re(Q e^{iWt}) as a
    cubic Hermite per step, gives Re(K(iW) Q e^{iWt}) - Re(C e^{At} x_ss(0)) of the model
    JSON, every port coupled to every other."""
    from test_native import HOST_SRC, binary_of, run_host

    from cosim.nativebuild import fmi_include_dir

    exe = tmp_path / "host"
    subprocess.run([find_compiler(), "-std=c99", "-Wall", "-Wextra", "-O1",
                    f"-I{fmi_include_dir()}", str(HOST_SRC), "-o", str(exe), "-ldl", "-lm"],
                   check=True)
    model = six["model"]
    d = tmp_path / "unzipped"
    with zipfile.ZipFile(six["native"]) as z:
        z.extractall(d)
    guid = read_model_description(str(six["native"])).guid
    ts = _scale(model)
    W, h, N = 60.0, 1e-3, 2000
    res = run_host(exe, binary_of(d), guid, "file://" + str(d / "resources"), "harmonic",
                   W, h, N, *(Q / ts))
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[-1] == "maps: none"
    data = np.array([[float(x) for x in ln.split()] for ln in lines[:-1]])
    t, F = data[:, 0], data[:, 1:] / ts
    exact, _ = closed_form_force(model, Q, W, t)
    K = model.frequency_response([W])[0]
    off = ~np.eye(6, dtype=bool)
    assert np.all(np.abs(K[off]) > 1e-3 * np.abs(K).max())  # every port coupled
    err = np.abs(F - exact).max() / np.abs(exact).max()
    assert err < 5e-8, err  # 4.7e-9 here: the input's cubic interpolation
    res = run_host(exe, binary_of(d), guid, "file://" + str(d / "resources"), "misuse", 6)
    assert res.returncode == 0, res.stderr
    got = dict(ln.rsplit(": ", 1) for ln in res.stdout.splitlines() if ": " in ln)
    assert int(got["set output"]) == 3 and int(got["step after nan"]) == 3
    assert int(got["step after refusal"]) == 0 and int(got["get after refusal"]) == 3
    assert int(got["state unchanged by the refusal"]) == 1


@needs_cc
def test_six_dof_model_exchange_with_fmpys_cvode(six):
    model = six["model"]
    ts = _scale(model)
    W = 60.0
    t = np.arange(0.0, 0.5 + 1e-9, 1e-3)

    def inputs(tk):
        z = Q / ts * np.exp(1j * W * tk)
        return np.concatenate([z.real, (1j * W * z).real])

    F = drive_me_fmu(six["native"], inputs, PORTS + [f"v_{p}" for p in PORTS],
                     [f"f_{p}" for p in PORTS], t, 1e-10) / ts
    exact, _ = closed_form_force(model, Q, W, t)
    err = np.abs(F - exact).max() / np.abs(exact).max()
    assert err < 4e-8, err  # 4.1e-9 here, CVode at rtol 1e-10


def test_six_dof_python_fmu_gives_the_closed_form(six):
    model = six["model"]
    ts = _scale(model)
    h, W = 1e-3, 120.0
    with Slave(six["python"], "soil") as s:
        s.initialize(0.0, {"interface_step": h})
        t, F = drive_soil_fmu(s, PORTS, Q / ts, W, h, 1000)
    F = F / ts
    exact, _ = closed_form_force(model, Q, W, t)
    err = np.abs(F - exact).max() / np.abs(exact).max()
    assert err < 3e-7, err  # 3.3e-8 here (W h = 0.12: the cubic interpolation)
