"""A process that loaded a Python-backend FMU exits without touching freed memory
(``cosim/pythonfmu_exit.py``), under valgrind's memcheck.

Control: the same FMU run by fmpy alone (``fmpy.simulate_fmu``) shows pythonfmu 0.7's
exit-time read of freed memory in ``finalizePythonInterpreter`` — so the check is real.
In a process that ran the FMU through ``cosim.fmi.Slave`` (what the master, the API and
the tests use) and then through fmpy alone, no invalid read or write has a frame in the
FMU's binary.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile

import pytest
from conftest import network_model

from cosim.fmubuild import build_soil_fmu
from cosim.pythonfmu_exit import SYMBOL, local_function_offset

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(shutil.which("valgrind") is None or
                                 not sys.platform.startswith("linux"),
                                 reason="valgrind on Linux")]

CONTROL = """
import sys
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=0.005, step_size=1e-3)
print("done")
"""
OURS = """
import sys
from cosim.fmi import Slave
with Slave(sys.argv[1], "s") as s:
    s.initialize(0.0)
    for _ in range(5):
        s.do_step(1e-3)
# and fmpy alone on the same FMU (its own copy of the binary), cosim.fmi imported
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=0.005, step_size=1e-3)
print("done")
"""


def memcheck(script: str, fmu, tmp_path) -> tuple[int, list[str]]:
    """Run ``script`` on ``fmu`` under memcheck: (exit code, the error blocks)."""
    path = tmp_path / "script.py"
    path.write_text(script)
    # only invalid accesses are looked for: without tracking undefined values memcheck
    # runs about twice as fast
    res = subprocess.run(["valgrind", "--error-limit=no", "--undef-value-errors=no",
                          sys.executable, str(path), str(fmu)],
                         capture_output=True, text=True, timeout=600,
                         env={"PYTHONMALLOC": "malloc", "PATH": "/usr/bin:/bin"})
    assert "done" in res.stdout, res.stdout + res.stderr[-3000:]
    return res.returncode, re.split(r"==\d+== \n", res.stderr)


def invalid_in_binary(blocks, binary_name: str) -> list[str]:
    """The invalid reads, writes and frees whose stack (before "Address") runs through
    the FMU's binary."""
    return [b for b in blocks
            if re.search(r"Invalid (read|write|free)", b) and binary_name in b.split("Address")[0]]


def test_a_python_fmu_process_exits_without_touching_freed_memory(tmp_path):
    fmu = build_soil_fmu(network_model(3, 2)[0], tmp_path / "Soil.fmu", backend="python")
    with zipfile.ZipFile(fmu) as z:
        (binary,) = [n for n in z.namelist() if n.startswith("binaries/linux64/")]
        z.extract(binary, tmp_path)
    # the symbol the fix calls, where nm (an independent reader) puts it
    nm = subprocess.run(["nm", str(tmp_path / binary)], capture_output=True, text=True).stdout
    (line,) = [ln for ln in nm.splitlines() if ln.endswith(" " + SYMBOL.decode())]
    assert local_function_offset(tmp_path / binary) == int(line.split()[0], 16)
    name = binary.rsplit("/", 1)[1]
    code, blocks = memcheck(CONTROL, fmu, tmp_path)
    control = invalid_in_binary(blocks, name)
    if not any(SYMBOL.decode() in b for b in control):
        pytest.skip("this pythonfmu no longer reads freed memory at exit: "
                    "cosim/pythonfmu_exit.py may go")
    # our adapter, then fmpy alone in the same process (cosim.fmi imported): two copies
    # of the binary loaded, both finalized safely at exit
    code, blocks = memcheck(OURS, fmu, tmp_path)
    assert code == 0
    assert invalid_in_binary(blocks, name) == [], invalid_in_binary(blocks, name)[0]
