"""The master's one adapter to fmpy (``cosim/fmi.py``): what it uses of fmpy checked with
a clear message, nothing else in ``cosim/master`` touching fmpy, and the FMI call trace."""

from __future__ import annotations

import ast
import importlib
import types
from pathlib import Path

import numpy as np
import pytest
from conftest import network_model

import cosim
from cosim.fmi import FMPY_RANGE, FMPY_USES, FMUError, check_fmpy


def test_an_fmpy_whose_parts_moved_gets_a_clear_error():
    real = {name: importlib.import_module(name) for name in FMPY_USES}
    check_fmpy(real)  # the installed fmpy has everything
    moved = dict(real)
    fmi2 = types.SimpleNamespace(**{k: getattr(real["fmpy.fmi2"], k)
                                    for k in FMPY_USES["fmpy.fmi2"] if k != "fmi2FMUstate"})
    fmi2.FMU2Slave = type("FMU2Slave", (), {})  # a class without the methods
    moved["fmpy.fmi2"] = fmi2
    with pytest.raises(FMUError) as err:
        check_fmpy(moved)
    msg = str(err.value)
    assert "fmpy.fmi2.fmi2FMUstate" in msg and "FMU2Slave.instantiate" in msg
    assert f"fmpy{FMPY_RANGE}" in msg and real["fmpy"].__version__ in msg


def test_the_master_reaches_fmpy_only_through_the_adapter():
    """No module of ``cosim/master`` imports fmpy or reaches into an fmpy object (its
    private ``_functions``, the loaded ``dll``)."""
    master = Path(cosim.__file__).parent / "master"
    for path in master.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + [getattr(node, "module", "") or ""]
                assert not any(n.split(".")[0] == "fmpy" for n in names), path
            if isinstance(node, ast.Attribute):
                assert node.attr not in ("_functions", "dll", "fmu"), (path, node.attr)


@pytest.mark.slow
def test_trace_fmi_writes_every_call_and_changes_nothing(tmp_path):
    from cosim.cli import main
    from cosim.results import read_results

    model = tmp_path / "m.json"
    network_model(3, 2)[0].to_json(model)
    run = ["simulate", "--soil", str(model), "--mode", "cosim", "--beta0", "30",
           "--t-end", "0.05", "--step", "1e-3"]
    assert main(run + ["-o", str(tmp_path / "plain.csv")]) == 0
    assert main(run + ["-o", str(tmp_path / "traced.csv"), "--trace-fmi",
                       str(tmp_path / "trace.txt")]) == 0
    lines = (tmp_path / "trace.txt").read_text().splitlines()[1:]
    calls = [ln.split("] ", 1)[1].split("(", 1)[0] for ln in lines]
    assert all(ln.startswith(("[soil] ", "[platform] ")) for ln in lines)
    # each call with its status (fmi2FreeInstance returns nothing)
    assert all(" -> " in ln for ln in lines if "fmi2FreeInstance" not in ln)
    assert calls.count("fmi2DoStep") == 2 * 50  # both FMUs, every step
    for fn in ("fmi2Instantiate", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
               "fmi2ExitInitializationMode", "fmi2SetReal", "fmi2GetReal", "fmi2Terminate",
               "fmi2FreeInstance"):
        assert fn in calls, fn
    a, b = read_results(tmp_path / "plain.csv"), read_results(tmp_path / "traced.csv")
    assert all(np.array_equal(a[k], b[k]) for k in a)  # the same run, bit for bit
