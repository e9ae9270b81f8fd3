"""The six-DOF rotor-platform FMUs (native C and Python) alone, against solve_ivp of the
platform's equations (docs/theory.md section 7) with a prescribed soil force:

    M q'' + G(omega(t)) q' = F_rotor(t) - [0; J_p beta a] - f,

on a platform whose rotor sits off the centre with its axis turned (every DOF moves) and
spins (J_p > 0), at constant speed and through a run-up; co-simulation and model
exchange; their parameters refused with the parameter's name; the engine under the
sanitizers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_monolithic_six_dof import _block_platform
from test_native import SANITIZE, host, run_host, unzip  # noqa: F401 (host: a fixture)

from cosim.fmi import FMUError, Slave
from cosim.fmubuild import build_rotor_fmu, validate
from cosim.master import platform_parameters
from cosim.nativebuild import compile_engine, find_compiler
from ssi_kernel import fmu_layout
from ssi_kernel.rigid_platform import DOFS
from ssi_kernel.speed import constant, run_up

pytestmark = pytest.mark.slow  # FMUs built and stepped
needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
SIX = ["ux", "uy", "uz", "rxL", "ryL", "rzL"]
POLAR = 4.0e3  # kg m^2
F_SOIL = np.array([2e3, -1e3, 5e2, 3e2, -4e2, 1e2])  # N, N m: held constant
H = 1e-3
PROFILES = {"constant": lambda: constant(60.0, 1.0),
            "run-up": lambda: run_up(beta0=20.0, t_e=3.0, t_f=4.0)}


def _exact(platform, prof, t):
    """solve_ivp (DOP853, rtol 1e-12) of the equations above, the speed's own G(omega(t))
    at every instant; displacements at ``t``, shape (len(t), 6)."""
    M = platform.mass_matrix()
    rot = platform.rotor
    me, e1, r = rot.body.mass * rot.eccentricity, rot.e1, np.asarray(rot.body.centre)
    a, ez = np.asarray(rot.axis), np.array([0.0, 0.0, 1.0])

    def rhs(t, z):
        w, b, psi = prof.scalar_state(t)
        F = (me * (b * math.sin(psi) + w * w * math.cos(psi)) * e1
             + me * (b * math.cos(psi) - w * w * math.sin(psi)) * ez)
        gen = np.concatenate([F, np.cross(r, F) - rot.polar_inertia * b * a])
        return np.concatenate([z[6:], np.linalg.solve(
            M, gen - F_SOIL - rot.gyroscopic(w) @ z[6:])])
    sol = solve_ivp(rhs, (0, t[-1]), np.zeros(12), method="DOP853", rtol=1e-12, atol=1e-16,
                    t_eval=t)
    return sol.y[:6].T


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """``runs(backend, profile)``: the FMU (checked by fmpy), its co-simulation steps of 1
    ms and the exact solution (computed once each)."""
    d = tmp_path_factory.mktemp("platform6")
    platform = _block_platform(polar=POLAR)
    done = {}

    def get(backend, name):
        if (backend, name) not in done:
            prof = PROFILES[name]()
            path = build_rotor_fmu(SIX, d / f"{backend}_{name}.fmu",
                                   platform_parameters(platform.scaled(1.0), prof),
                                   backend=backend)
            assert validate(path) == []
            m = round(prof.t_end / H)
            with Slave(path, "platform") as sl:
                sl.initialize(0.0, {"max_substep": H})
                sl.port([f"f_{p}" for p in DOFS]).set(F_SOIL)
                out = sl.port(list(DOFS))
                q = []
                for _ in range(m):
                    sl.do_step(H)
                    q.append(out.get())
            t = H * np.arange(1, m + 1)
            key = ("exact", name)
            if key not in done:
                done[key] = _exact(platform, prof, t)
            done[backend, name] = (path, t, np.array(q), done[key])
        return done[backend, name]
    return get


@pytest.mark.parametrize("backend", [pytest.param("native", marks=needs_cc), "python"])
@pytest.mark.parametrize("name, bound", [("constant", 5e-8), ("run-up", 2e-7)])
def test_the_six_dof_platform_fmus_against_solve_ivp(runs, backend, name, bound):
    """Co-simulation steps of 1 ms, each DOF's history within ``bound`` of its peak.  What
    is left: the rotor force's Hermite form, (60 h)^4 / 384 = 3.4e-8; in the run-up also
    G held per step at the mid speed rounded to 0.05 rad/s (2.9e-8 on rz, 3e-10 on the
    others)."""
    _, _, q, ref = runs(backend, name)
    err = np.abs(q - ref).max(axis=0) / np.abs(ref).max(axis=0)
    # constant: 1.1e-8 (both backends); run-up: 2.9e-8 (rz), <= 3.6e-10 (the others)
    assert err.max() < bound, err


@needs_cc
@pytest.mark.parametrize("name", ["constant", "run-up"])
def test_native_and_python_six_dof_platform_fmus_agree(runs, name):
    """The same algorithm in C and in numpy: the histories agree to round-off."""
    _, _, qn, ref = runs("native", name)
    _, _, qp, _ = runs("python", name)
    err = np.abs(qn - qp).max(axis=0) / np.abs(ref).max(axis=0)
    assert err.max() < 1e-11, err  # 1.3e-12 (2026-12-18)


@needs_cc
def test_the_native_six_dof_platform_in_model_exchange_against_solve_ivp(runs):
    """Model exchange (fmpy's CVode, rtol 1e-10) through the run-up: the derivatives take
    G(omega(t)) at the exact speed."""
    from fmpy import simulate_fmu

    path, t, _, ref = runs("native", "run-up")
    par = {f"f_{p}": float(v) for p, v in zip(DOFS, F_SOIL)}
    res = simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode",
                       stop_time=float(t[-1]), start_values=par, output=list(DOFS),
                       output_interval=H, relative_tolerance=1e-10)
    got = np.column_stack([np.interp(t, res["time"], res[p]) for p in DOFS])
    err = np.abs(got - ref).max(axis=0) / np.abs(ref).max(axis=0)
    assert err.max() < 1e-7, err  # 9.8e-9 (rz; 2.9e-9 and less on the others, 2026-12-18)


@needs_cc
@pytest.mark.parametrize("start, message", [
    ({"a_x": 0.9}, r"rotor axis \(a_x, a_y\) = \(0.9, 0.866025\) must be a unit vector"),
    ({"I_f_xx": -1.0}, "the foundation inertia I_f_xx .. I_f_zz is not positive definite"),
    ({"I_r_xy": 2e4}, "the rotor inertia I_r_xx .. I_r_zz is not positive definite"),
    ({"m_r": 0.0}, "platform parameter m_r = 0 must be positive"),
    ({"J_p": -1.0}, "platform parameter J_p = -1 must not be negative")])
def test_bad_six_dof_parameters_are_refused_naming_them(runs, start, message):
    """An impossible platform is refused at initialization with the parameter's name, and
    the instance keeps answering: the same instance set right initializes and steps."""
    path, *_ = runs("native", "constant")
    with Slave(path, "platform") as sl:
        with pytest.raises(FMUError, match=message):
            sl.initialize(0.0, start)
    with Slave(path, "platform") as sl:
        sl.initialize(0.0)
        with pytest.raises(FMUError, match="fixed parameter"):
            sl.set({"J_p": 1.0})
        sl.do_step(H)
        assert np.all(np.isfinite(sl.port(list(DOFS)).get()))


@needs_cc
def test_the_six_dof_platform_engine_under_the_sanitizers(runs, host, tmp_path):  # noqa: F811
    """AddressSanitizer and UBSan: the bare C host sets J_p at initialization (a spinning
    rotor through the run-up: a new step map per speed bin) and steps 2000 times."""
    from fmpy import read_model_description

    path, *_ = runs("native", "run-up")
    d = unzip(path, tmp_path / "u")
    names = [v["name"] for v in fmu_layout.variables(fmu_layout.PLATFORM6_LAYOUT, DOFS)]
    lib = compile_engine("platform", extra_flags=SANITIZE)
    env = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1", "PATH": "/usr/bin:/bin"}
    res = run_host(host["sanitized"], lib, read_model_description(str(path)).guid,
                   "file://" + str(d / "resources"), "steps", H, 2000, names.index("J_p"),
                   8000.0, *(names.index(p) for p in DOFS), env=env)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "runtime error" not in res.stderr and "AddressSanitizer" not in res.stderr
    rows = [line.split() for line in res.stdout.splitlines() if line[:1].isdigit()]
    assert len(rows) == 2000 and all(math.isfinite(float(x)) for x in rows[-1])
    assert "set after init: 3" in res.stdout  # fmi2Error


@needs_cc
def test_the_native_six_dof_platform_fmu_passes_fmutool_check(runs):
    """fmutool's check of the modelDescription (both interfaces in one source FMU)."""
    import subprocess
    import sys
    from pathlib import Path

    from fmpy import read_model_description

    path, *_ = runs("native", "run-up")
    res = subprocess.run([str(Path(sys.executable).with_name("fmutool")), "-input",
                          str(path), "-check"], capture_output=True, text=True, timeout=120)
    log = res.stdout + res.stderr
    assert res.returncode == 0 and "No semantic error" in log, log
    md = read_model_description(str(path))
    assert md.modelExchange and md.coSimulation and md.buildConfigurations
    assert [v.name for v in md.modelVariables if v.causality == "output"][:6] == list(DOFS)
