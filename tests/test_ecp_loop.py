"""The default algorithm's exchange loop in C (cosim/master/c/ecp_loop.c) makes the same
FMI calls as the Python loop: the same histories bit for bit, planar and in six DOFs, the
same refusal; without a compiler the Python loop runs."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import network_model

import cosim.master.algorithms.ecp as ecp
from cosim.fmi import FMUError
from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.master import platform_parameters, simulate_cosim
from cosim.nativebuild import NativeBuildError, find_compiler
from cosim.study6 import study_platform
from ssi_kernel.platform import Platform
from ssi_kernel.speed import run_up

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
SIX = ["ux", "uy", "uz", "rxL", "ryL", "rzL"]


def _pair(tmp_path, six: bool, scales=None):
    m, *_ = network_model(6 if six else 3, 2, seed=3, dofs=SIX if six else None)
    pl = study_platform().scaled(m.scaling_length) if six else Platform(L=m.scaling_length)
    prof = run_up(beta0=20.0, t_e=3.0, t_f=4.0)
    soil = build_soil_fmu(m, tmp_path / "S.fmu", backend="native", scales=scales)
    rotor = build_rotor_fmu(m.dofs, tmp_path / "R.fmu", platform_parameters(pl, prof),
                            backend="native")
    return soil, rotor, pl, prof


def _both(monkeypatch, run):
    out = {}
    for use in (True, False):
        monkeypatch.setattr(ecp, "USE_C_LOOP", use)
        out[use] = run()
    return out


@pytest.mark.parametrize("six", [False, True])
def test_the_c_loop_gives_the_python_loops_histories_bit_for_bit(tmp_path, monkeypatch, six):
    soil, rotor, pl, prof = _pair(tmp_path, six)
    assert ecp.c_loop() is not None
    res = _both(monkeypatch, lambda: simulate_cosim(soil, rotor, pl, prof, 1e-3).run)
    c, py = res[True], res[False]
    for name in ("t", "q", "v", "f_soil", "f_rotor"):
        assert np.array_equal(getattr(c, name), getattr(py, name)), name
    assert c.peaks == py.peaks and np.abs(c.q).max() > 0


def test_a_refused_step_stops_both_loops_with_the_same_message(tmp_path, monkeypatch):
    # nominals of 1e-15 m: the soil refuses the step once a state is 1e6 times that
    tiny = {"q": {"w": 1e-15, "u": 1e-15, "phi": 1e-15}, "omega": 60.0}
    soil, rotor, pl, prof = _pair(tmp_path, False, scales=tiny)

    def run():
        with pytest.raises(FMUError) as exc:
            simulate_cosim(soil, rotor, pl, prof, 1e-3)
        return str(exc.value)

    res = _both(monkeypatch, run)
    assert res[True] == res[False] and "step refused" in res[True], res


def test_without_a_compiler_the_python_loop_runs(tmp_path, monkeypatch):
    soil, rotor, pl, prof = _pair(tmp_path, False)

    def no_compiler(*args, **kwargs):
        raise NativeBuildError("no C compiler found")

    monkeypatch.setattr("cosim.nativebuild.compile_engine", no_compiler)
    monkeypatch.setattr(ecp, "_C_LOOP", [])
    assert ecp.c_loop() is None
    r = simulate_cosim(soil, rotor, pl, prof, 1e-3).run
    assert np.isfinite(r.q).all() and np.abs(r.q).max() > 0
