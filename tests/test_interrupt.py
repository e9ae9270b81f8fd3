"""Ctrl-C during a co-simulation: a clean stop at any moment (exit 130, FMUs freed, no
temporary folder left, the rows so far kept, a message saying how far it got)."""

from __future__ import annotations

import glob
import os
import re
import signal
import subprocess
import tempfile
import time

import pytest
from conftest import COSIM

from cosim.results import partial_path, read_results

pytestmark = pytest.mark.slow  # subprocesses, clusters or whole runs


@pytest.fixture(scope="module")
def model_path(stratum_vf):
    return stratum_vf[1]


def _wait_for(stage, out, before, tmp_root, proc, deadline=120.0):
    """Until the run reaches ``stage`` (observed, not guessed from a delay, so that a
    loaded machine does not shift the moment): ``fmus`` (its temporary FMU folder exists:
    the FMUs are being built), ``rows`` (its partial results have rows), ``mid`` (a few
    thousand rows)."""
    end = time.time() + deadline
    partial = partial_path(out)
    while time.time() < end and proc.poll() is None:
        if stage == "fmus" and set(glob.glob(f"{tmp_root}/cosim_fmus_*")) - before:
            return
        if stage in ("rows", "mid") and partial.exists():
            lines = partial.read_text().count("\n")
            if lines > (2 if stage == "rows" else 5000):
                return
        time.sleep(0.02)


@pytest.mark.parametrize("stage", ["fmus", "rows", "mid"])
def test_sigint_at_any_moment_stops_cleanly(model_path, tmp_path, stage):
    out = tmp_path / "cosim.csv"
    # a temporary folder of the run's own: other tests' runs (in parallel workers) make
    # and remove their temporary FMUs in the shared one meanwhile
    tmp_root = tmp_path / "tmp"
    tmp_root.mkdir()
    before = set(glob.glob(f"{tmp_root}/cosim_fmus_*"))
    proc = subprocess.Popen([COSIM, "simulate", "--soil",
                             str(model_path), "--mode", "cosim", "--step", "1e-3", "-o",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "TMPDIR": str(tmp_root)})
    _wait_for(stage, out, before, tmp_root, proc)
    assert proc.poll() is None, "the run ended before the signal"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (proc.returncode, err[-500:])  # not -11 (segfault)
    assert "interrupted" in err and "Traceback" not in err
    assert set(glob.glob(f"{tmp_root}/cosim_fmus_*")) == before  # temporary FMUs removed
    m = re.search(r"interrupted at t = ([0-9.e+]+) s", err)
    if m:  # stopped inside the run: the rows up to there are kept and said where
        kept = partial_path(out)  # the rows of a stopped run, the target name left alone
        assert str(kept) in err and not out.exists()
        rows = read_results(kept)
        assert 0 < len(rows["t"]) and rows["t"][-1] <= float(m.group(1)) + 1e-9


def test_sigint_in_a_monolithic_run(model_path, tmp_path):
    """The monolithic solver (pure numpy) stops at once: exit 130, the rows so far in the
    partial file, named in the message."""
    out = tmp_path / "mono.csv"
    proc = subprocess.Popen([COSIM, "simulate", "--soil", str(model_path), "--step", "2e-5",
                             "--output-step", "1e-3", "--allow-large", "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for("rows", out, set(), tempfile.gettempdir(), proc)
    assert proc.poll() is None, "the run ended before the signal"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "interrupted" in err, err[-300:]
    assert not out.exists()
    kept = partial_path(out)
    if kept.exists():  # rows were written before the signal: kept and said where
        assert str(kept) in err and len(read_results(kept)["t"]) > 0


def _maps_has(pid: int, name: str) -> bool:
    try:
        with open(f"/proc/{pid}/maps") as fh:
            return name in fh.read()
    except OSError:
        return False


def _cpu_seconds(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs /proc")
@pytest.mark.parametrize("stage", ["_multiarray_umath", "_flapack", "3 s of fitting"])
def test_sigint_during_a_fit_writes_nothing(tmp_path, stage):
    """Ctrl-C about 3 s into `cosim fit stratum` ended in "ImportError: initialization
    failed" (exit 70), and once the signal was swallowed and the model written.  Sent once
    the process has loaded numpy, once it has loaded LAPACK (scipy's), and once it has
    spent 3 s of CPU (inside the fit): exit 130, no model, no traceback."""
    out = tmp_path / "m.json"
    proc = subprocess.Popen([COSIM, "fit", "stratum", "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    end = time.time() + 120

    def reached():
        if stage.endswith("of fitting"):
            return _cpu_seconds(proc.pid) >= 3.0
        return _maps_has(proc.pid, stage)
    while time.time() < end and proc.poll() is None and not reached():
        time.sleep(0.005)
    assert proc.poll() is None, "the fit ended before the signal"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (proc.returncode, err[-500:])
    assert "interrupted" in err and "Traceback" not in err and not out.exists()
    assert not list(tmp_path.glob(".m.json.*"))  # no temporary file left
