"""The native (C) FMUs: conformance, a bare C host without Python, model exchange with
fmpy's CVode, misuse, sanitizers, the source FMU rebuilt by fmpy, and agreement with the
Python FMUs over the paper's run-up."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from cosim.fmi import FMUError, Slave
from cosim.fmubuild import build_rotor_fmu, build_soil_fmu, resolve_backend, validate
from cosim.harmonic import closed_form_force, drive_me_fmu
from cosim.master import platform_parameters, simulate_cosim
from cosim.master.run import matrix_names
from cosim.nativebuild import (
    ENGINES,
    NativeBuildError,
    compile_engine,
    find_compiler,
    fmi_include_dir,
)
from soil_fmu.model import SoilModel
from ssi_kernel.platform import Platform
from ssi_kernel.speed import constant, run_up

pytestmark = pytest.mark.slow  # subprocesses, clusters or whole runs

PORTS = ["w", "u", "phi"]
needs_cc = pytest.mark.skipif(find_compiler() is None,
                              reason="no C compiler: the Python backend is tested alone")
HOST_SRC = Path(__file__).parent / "c" / "fmu_host.c"
SANITIZE = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-g")
STRICT = ("-Werror", "-Wshadow", "-Wconversion", "-Wsign-conversion", "-Wstrict-prototypes",
          "-Wmissing-prototypes", "-Wdouble-promotion", "-Wcast-qual", "-Wformat=2", "-Wundef")


def port_scale(model):
    return np.array([model.scaling_length if d == "phiL" else 1.0 for d in model.dofs])


@pytest.fixture(scope="module")
def native(tmp_path_factory, stratum_vf):
    model, _ = stratum_vf
    d = tmp_path_factory.mktemp("native")
    pl = Platform()
    prof = run_up()
    return {"model": model, "dir": d, "platform": pl, "profile": prof,
            "soil": build_soil_fmu(model, d / "SoilImpedance.fmu", backend="native"),
            "rotor": build_rotor_fmu(model.dofs, d / "RotorPlatform.fmu",
                                     platform_parameters(pl, prof), backend="native")}


def unzip(fmu, dest: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(dest)
    return dest


def binary_of(unzipped: Path) -> Path:
    """The FMU's linux64 library (the C-host tests load it and read /proc: Linux only)."""
    if not sys.platform.startswith("linux"):
        pytest.skip("the C-host tests load the linux64 binary and read /proc (Linux only)")
    (so,) = (unzipped / "binaries").glob("linux64/*.so")
    return so


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    """The bare C host (tests/c/fmu_host.c) compiled by the test, and its sanitized twin."""
    cc = find_compiler()
    d = tmp_path_factory.mktemp("host")
    out = {}
    for tag, flags in (("plain", ("-O1",)), ("sanitized", SANITIZE)):
        exe = d / f"fmu_host_{tag}"
        subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", *flags, f"-I{fmi_include_dir()}",
                        str(HOST_SRC), "-o", str(exe), "-ldl", "-lm"], check=True)
        out[tag] = exe
    return out


def run_host(exe, lib, guid, uri, *args, env=None):
    return subprocess.run([str(exe), str(lib), guid, uri, *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=300)


# ---------------------------------------------------------------- conformance
@needs_cc
def test_native_fmus_pass_fmpy_validation_and_fmutool_check(native):
    fmutool = Path(sys.executable).with_name("fmutool")
    for key in ("soil", "rotor"):
        assert validate(native[key]) == [], key
        res = subprocess.run([str(fmutool), "-input", str(native[key]), "-check"],
                             capture_output=True, text=True, timeout=120)
        log = res.stdout + res.stderr
        assert res.returncode == 0, log
        assert "compliant with FMI-2.0" in log and "No semantic error" in log, log
        md = read_model_description(str(native[key]))
        assert md.modelExchange and md.coSimulation  # both interfaces in one FMU
        assert md.coSimulation.canInterpolateInputs
        with zipfile.ZipFile(native[key]) as z:
            names = z.namelist()
        assert any(n.startswith("sources/") and n.endswith(".c") for n in names)
        assert md.buildConfigurations  # declared source files (a source FMU)


@needs_cc
@pytest.mark.skipif(shutil.which("ldd") is None, reason="needs ldd (Linux)")
def test_engine_links_nothing_but_libc_and_libm(native, tmp_path):
    so = binary_of(unzip(native["soil"], tmp_path / "s"))
    res = subprocess.run(["ldd", str(so)], capture_output=True, text=True)
    libs = {ln.split()[0] for ln in res.stdout.splitlines() if ln.strip()}
    assert not {lb for lb in libs if "python" in lb or "stdc++" in lb}, libs
    assert libs <= {"linux-vdso.so.1", "libc.so.6", "libm.so.6",
                    "/lib64/ld-linux-x86-64.so.2"}, libs


@needs_cc
@pytest.mark.skipif(shutil.which("nm") is None, reason="needs nm (binutils)")
def test_only_the_fmi2_functions_are_exported(native, tmp_path):
    """The engines are built with hidden visibility: the dynamic symbol table holds the 44
    FMI 2.0 functions and nothing else (no model_*, la_*, res_* a host could bind to)."""
    for key in ("soil", "rotor"):
        so = binary_of(unzip(native[key], tmp_path / key))
        res = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                             text=True, check=True)
        code = [ln.split()[-1] for ln in res.stdout.splitlines()
                if ln.split() and ln.split()[-2] in ("T", "t", "W", "i")]
        assert code and all(name.startswith("fmi2") for name in code), code
        assert len(code) == 44, (key, len(code))


def _host_lines(res):
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout.splitlines()


@needs_cc
def test_fmus_loaded_with_rtld_global_in_one_process_run_their_own_code(native, host,
                                                                         tmp_path):
    """A C host that loads a soil FMU with RTLD_GLOBAL and then (a) the platform FMU,
    (b) the soil FMU of another model: each still runs its own code and gives, bit for bit,
    what it gives alone in a process."""
    from conftest import network_model

    other, *_ = network_model(3, 2, seed=5)
    other_fmu = build_soil_fmu(other, tmp_path / "Other.fmu", backend="native")
    soil = unzip(native["soil"], tmp_path / "soil")
    spec = "|".join([str(binary_of(soil)), read_model_description(str(native["soil"])).guid,
                     "file://" + str(soil / "resources")])
    for fmu, args in ((native["rotor"], ("steps", 1e-3, 200, 0, 6000.0, 126, 127, 128)),
                      (other_fmu, ("harmonic", 60, 1e-3, 200, 1e-4, 2e-4, 1e-5))):
        d = unzip(fmu, tmp_path / fmu.stem)
        call = (host["plain"], binary_of(d), read_model_description(str(fmu)).guid,
                "file://" + str(d / "resources"), *args)
        alone = _host_lines(run_host(*call))
        env = {"PATH": "/usr/bin:/bin", "FMU_HOST_PRELOAD": spec}
        together = _host_lines(run_host(*call, env=env))
        assert together[0] == "preloaded: ok"
        assert together[1:] == alone, fmu.name


def _decimal_comma_locale(tmp_path):
    """``(name, env)`` of a de_DE.UTF-8 locale: the system's, or one generated with
    localedef for the test; None if neither works."""
    have = subprocess.run(["locale", "-a"], capture_output=True, text=True).stdout.split()
    if any(x.lower().replace("-", "") == "de_de.utf8" for x in have):
        return "de_DE.UTF-8", {}
    if shutil.which("localedef") is None:
        return None
    out = tmp_path / "locales"
    out.mkdir()
    res = subprocess.run(["localedef", "-i", "de_DE", "-f", "UTF-8",
                          str(out / "de_DE.UTF-8")], capture_output=True, text=True)
    if not (out / "de_DE.UTF-8").exists():
        return None
    return "de_DE.UTF-8", {"LOCPATH": str(out)} if res.returncode in (0, 1) else None


@needs_cc
def test_a_host_in_a_decimal_comma_locale_gets_the_same_numbers(native, host, tmp_path):
    """A host running in de_DE.UTF-8 (decimal comma; generated for the test if the machine
    lacks it): both FMUs instantiate, give bit for bit what they give in the C locale, and
    their messages write numbers with a point."""
    found = _decimal_comma_locale(tmp_path)
    if found is None:
        pytest.skip("no de_DE.UTF-8 locale and localedef could not make one")
    name, extra = found
    env = {"PATH": "/usr/bin:/bin", **extra, "FMU_HOST_LOCALE": name}
    for fmu, args in ((native["soil"], ("harmonic", 60, 1e-3, 200, 1e-4, 2e-4, 1e-5)),
                      (native["rotor"], ("steps", 1e-3, 200, 0, 6000.0, 126, 127, 128))):
        d = unzip(fmu, tmp_path / fmu.stem)
        call = (host["plain"], binary_of(d), read_model_description(str(fmu)).guid,
                "file://" + str(d / "resources"), *args)
        plain = _host_lines(run_host(*call))
        comma = _host_lines(run_host(*call, env=env))
        assert comma[0] == "decimal point: ,"
        assert [ln.replace(",", ".") for ln in comma[1:]] == plain, fmu.name
    d = unzip(native["soil"], tmp_path / "misuse")
    res = run_host(host["plain"], binary_of(d), read_model_description(str(native["soil"])).guid,
                   "file://" + str(d / "resources"), "misuse", env=env)
    assert "the communication point 0.5 s is not the FMU's time 0 s" in res.stderr, res.stderr
    assert "0,5" not in res.stderr


@needs_cc
def test_model_identifiers_are_unique_per_model_and_can_be_named(native, tmp_path):
    other = SoilModel(native["model"].A * 1.01, native["model"].B, native["model"].C,
                      native["model"].D0, native["model"].D1, native["model"].dofs,
                      native["model"].scaling_length)
    a = read_model_description(str(native["soil"])).coSimulation.modelIdentifier
    b = read_model_description(str(build_soil_fmu(other, tmp_path / "o.fmu",
                                                  backend="native"))).coSimulation
    assert a != b.modelIdentifier and a.startswith("SoilImpedance_")
    named = build_soil_fmu(other, tmp_path / "n.fmu", backend="native", name="PileGroupA")
    assert read_model_description(str(named)).coSimulation.modelIdentifier == "PileGroupA"
    with pytest.raises(NativeBuildError, match="C identifier"):
        build_soil_fmu(other, tmp_path / "x.fmu", backend="native", name="no spaces")


# ---------------------------------------------------------------- a bare C host
@needs_cc
def test_bare_c_host_without_python_gets_the_force_K_Q(native, host, tmp_path):
    """The soil FMU's binary in a C program (no libpython in /proc/self/maps), driven by
    q = Re(Q e^{iWt}) as a cubic Hermite interpolant per step (error (W h)^4 / 384 =
    3.4e-8 of the motion at W = 60 rad/s, h = 1 ms), gives the closed-form force
    Re(K(iW) Q e^{iWt}) - Re(C e^{At} x_ss(0)) of the model JSON."""
    model = native["model"]
    d = unzip(native["soil"], tmp_path / "with space")
    guid = read_model_description(str(native["soil"])).guid
    uri = "file://" + str(d / "resources").replace(" ", "%20")
    Qs = np.array([1e-4, 2e-4, -5e-5])  # w, u, phiL [m]
    ts = port_scale(model)
    W, h, N = 60.0, 1e-3, 3000
    res = run_host(host["plain"], binary_of(d), guid, uri, "harmonic", W, h, N, *(Qs / ts))
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[-1] == "maps: none"  # no Python in the process
    data = np.array([[float(x) for x in ln.split()] for ln in lines[:-1]])
    t, F = data[:, 0], data[:, 1:] / ts
    exact, _ = closed_form_force(model, Qs, W, t)
    err = np.abs(F - exact).max() / np.abs(exact).max()
    assert err < 2e-7, err  # the input's interpolation error


@pytest.mark.parametrize("form", ["file:///{p}", "file:/{p}", "file://localhost/{p}",
                                  "file:///{p}/"])
@needs_cc
def test_resource_uri_forms_are_accepted(native, host, tmp_path, form):
    d = unzip(native["soil"], tmp_path / "a b%c")
    guid = read_model_description(str(native["soil"])).guid
    p = str(d / "resources").lstrip("/").replace("%", "%25").replace(" ", "%20")
    res = run_host(host["plain"], binary_of(d), guid, form.format(p=p), "instantiate")
    assert res.stdout.strip() == "instantiate: ok", res.stderr


@needs_cc
def test_wrong_guid_and_bad_uri_are_refused_with_a_message(native, host, tmp_path):
    d = unzip(native["soil"], tmp_path / "u")
    guid = read_model_description(str(native["soil"])).guid
    lib = binary_of(d)
    res = run_host(host["plain"], lib, "{wrong}", "file://" + str(d / "resources"),
                   "instantiate")
    assert res.stdout.strip() == "instantiate: null" and "does not match" in res.stderr
    res = run_host(host["plain"], lib, guid, "http://example.com/resources", "instantiate")
    assert res.stdout.strip() == "instantiate: null" and "not a local" in res.stderr
    (d / "resources" / "model.dat").write_text("ssi-soil-model 1\nguid x\nn 3\nnx 2\nA 1 2\n")
    res = run_host(host["plain"], lib, guid, "file://" + str(d / "resources"), "instantiate")
    assert res.stdout.strip() == "instantiate: null" and "model.dat" in res.stderr


EXPECTED_MISUSE = {"doStep before init": 3, "exit init": 0, "h = 0": 3, "h < 0": 3,
                   "h = nan": 3, "nan input": 3, "step after nan": 3, "finite input": 0,
                   "wrong communication point": 3, "two nan inputs": 3, "one set finite": 0,
                   "step with one nan left": 3, "other set finite": 0,
                   "vr out of range get": 3, "vr out of range set": 3, "set output": 3,
                   "null array": 3, "get state": 0, "set state": 0, "free state": 0,
                   "huge input": 0, "overflowing step": 3, "input restored": 0,
                   "get after refusal": 3, "state unchanged by the refusal": 1,
                   "step after refusal": 0, "terminate": 0, "step after terminate": 3}


@needs_cc
def test_misuse_is_answered_with_fmi2Error_and_the_instance_keeps_answering(native, host,
                                                                             tmp_path):
    d = unzip(native["soil"], tmp_path / "m")
    guid = read_model_description(str(native["soil"])).guid
    res = run_host(host["plain"], binary_of(d), guid, "file://" + str(d / "resources"),
                   "misuse")
    assert res.returncode == 0, res.stderr
    got = dict(ln.rsplit(": ", 1) for ln in res.stdout.splitlines() if ": " in ln)
    for key, status in EXPECTED_MISUSE.items():
        assert int(got[key]) == status, (key, got[key])
    assert int(got["step"]) == 0 and int(got["get"].split()[0]) == 0
    assert float(got["get"].split()[1]) != 0.0  # the force after w = 1 m
    # the refused step changed nothing (its serialized state is the same, bit for bit);
    # the outputs are refused until a step succeeds, so a host that ignores the error
    # reads no plausible numbers; the next step's force is a number again
    assert "the last fmi2DoStep was refused (step refused: the soil state" in res.stderr
    assert int(got["get after the next step"].split()[0]) == 0
    assert np.isfinite(float(got["get after the next step"].split()[1]))
    # every fmi2Error came with a logged message (two for the two NaN inputs of one call)
    assert int(got["errors logged"]) == sum(v == 3 for v in EXPECTED_MISUSE.values()) + 1


@needs_cc
def test_fixed_platform_parameters_are_refused_after_initialization(native):
    with Slave(native["rotor"], "platform") as p:
        p.initialize(0.0)
        with pytest.raises(FMUError, match="fixed parameter"):
            p.set({"m_f": 1000.0})
        with pytest.raises(FMUError, match="fixed parameter"):
            p.set({"profile": 2})
        assert p.get(["m_f"])[0] == 18000.0
        p.do_step(1e-3)  # still answering
    with Slave(native["rotor"], "platform") as p:
        with pytest.raises(FMUError, match="m_r = -5 must be positive"):
            p.initialize(0.0, {"m_r": -5.0})


@needs_cc
def test_sanitizers_find_nothing(native, host, tmp_path):
    """The engines and the host under AddressSanitizer and UBSan: the harmonic drive, the
    misuse sequence (soil) and a run-up with a parameter set after initialization
    (platform) run clean."""
    env = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1", "PATH": "/usr/bin:/bin"}
    for key, kind, args in (("soil", "soil", ("harmonic", 60, 1e-3, 500, 1e-4, 2e-4, 1e-5)),
                            ("soil", "soil", ("misuse",)),
                            ("rotor", "platform", ("steps", 1e-3, 500, 0, 6000.0, 126))):
        d = unzip(native[key], tmp_path / f"{kind}{len(args)}")
        lib = compile_engine(kind, extra_flags=SANITIZE)
        guid = read_model_description(str(native[key])).guid
        res = run_host(host["sanitized"], lib, guid, "file://" + str(d / "resources"), *args,
                       env=env)
        assert res.returncode == 0, res.stderr[-3000:]
        assert "runtime error" not in res.stderr and "AddressSanitizer" not in res.stderr


@needs_cc
@pytest.mark.parametrize("kind", sorted(ENGINES))
def test_the_engines_compile_without_a_warning(kind):
    """Both engines (the FMI core and each model) compile clean with warnings as errors,
    the conversion and shadowing warnings included (gcc and clang take these flags)."""
    try:
        compile_engine(kind, extra_flags=STRICT, cache=False)
    except NativeBuildError as exc:
        pytest.fail(f"{kind} engine: {exc}")


# ---------------------------------------------------------------- interface matrix
@pytest.mark.parametrize("backend", [pytest.param("native", marks=needs_cc), "python"])
def test_interface_matrix_follows_interface_step_closed_form(backend, tmp_path):
    """For K(s) = D0 + s D1 (the one state does not reach the force) the projection of
    D0 q + D1 q' onto quadratics is known: with tau^3 -> 3h/2 tau^2 - 3h^2/5 tau + h^3/20,
    SJ = [[D1, 0, D0 h^3/120], [D0, D1, -D0 h^2/10], [0, D0, D1 + D0 h/2]] (blocks by
    value, rate, 2nd rate x v, a, j), in the physical ports."""
    rng = np.random.default_rng(3)
    R = rng.normal(size=(3, 3))
    D0 = 1e8 * (R @ R.T + np.eye(3))
    D1 = 1e6 * np.eye(3)
    model = SoilModel([[-5.0]], [[1.0, 0.0, 0.0]], np.zeros((3, 1)), D0, D1,
                      ["w", "u", "phiL"], scaling_length=4.0)
    t = np.array([1.0, 1.0, 4.0])
    D0p, D1p = t[:, None] * D0 * t, t[:, None] * D1 * t
    fmu = build_soil_fmu(model, tmp_path / "k.fmu", backend=backend)
    Z = np.zeros((3, 3))
    with Slave(fmu, "soil") as s:
        s.initialize(0.0)
        for h in (1e-3, 4e-3):
            s.set({"interface_step": h})
            SJ = s.get(matrix_names("SJ", 9, 9)).reshape(9, 9)
            exact = np.block([[D1p, Z, D0p * h ** 3 / 120], [D0p, D1p, -D0p * h * h / 10],
                              [Z, D0p, D1p + D0p * h / 2]])
            assert np.abs(SJ - exact).max() < 1e-9 * np.abs(exact).max(), h


# ---------------------------------------------------------------- model exchange
@needs_cc
def test_model_exchange_cvode_soil_gives_K_Q(native):
    """fmpy's CVode integrates the soil FMU's states (model exchange) driven by
    q = Re(Q e^{iWt}), v = q': the force equals the closed form
    Re(K(iW) Q e^{iWt}) - Re(C e^{At} x_ss(0)) of the model JSON."""
    model = native["model"]
    ts = port_scale(model)
    Qs = np.array([1e-4, 2e-4, -5e-5])
    Qp = Qs / ts
    W = 60.0
    t = np.arange(0.0, 1.0 + 1e-9, 1e-3)

    def inputs(tk):
        z = Qp * np.exp(1j * W * tk)
        return np.concatenate([z.real, (1j * W * z).real])

    F = drive_me_fmu(native["soil"], inputs, PORTS + [f"v_{p}" for p in PORTS],
                    [f"f_{p}" for p in PORTS], t, 1e-10) / ts
    exact, _ = closed_form_force(model, Qs, W, t)
    err = np.abs(F - exact).max() / np.abs(exact).max()
    assert err < 2e-7, err  # measured 1.7e-8 at rtol 1e-10 (2026-12-16)


@needs_cc
def test_model_exchange_cvode_platform_closed_form(native):
    """The platform alone (no soil force) at constant speed: J q'' = Re(F e^{i W t}), at
    rest at t = 0, so q = Re(J^-1 F (1 + i W t - e^{i W t})) / W^2 (ports w, u, phi)."""
    import dataclasses

    from fmpy import simulate_fmu

    W, T = 50.0, 2.0
    pl1 = dataclasses.replace(native["platform"], L=1.0)  # the ports: phiL is phi
    par = platform_parameters(native["platform"], constant(W, T))
    res = simulate_fmu(str(native["rotor"]), fmi_type="ModelExchange", solver="CVode",
                       stop_time=T, start_values=par, output=PORTS,
                       output_interval=1e-3, relative_tolerance=1e-10)
    t = res["time"]
    got = np.column_stack([res[p] for p in PORTS])
    J = pl1.mass_matrix(["w", "u", "phiL"])
    a = np.linalg.solve(J, pl1.harmonic_force(W, ["w", "u", "phiL"]))
    exact = ((a[None] * (1 + 1j * W * t[:, None] - np.exp(1j * W * t[:, None]))) / W ** 2).real
    err = np.abs(got - exact).max(axis=0) / np.abs(exact).max(axis=0)
    assert err.max() < 1e-6, err  # measured 3.7e-7 (u, phi), 3e-9 (w) (2026-12-16)


# ---------------------------------------------------------------- the two backends agree
@needs_cc
def test_native_and_python_fmus_agree_over_a_run_up_through_the_resonances(native, tmp_path):
    """The master on native and on Python FMUs (ecp, h = 1 ms, the stratum fit, a run-up
    at 5 rad/s^2 to the paper's 180 rad/s: its resonances in 40 s, not 250): the same
    histories to 1e-12 of their peaks."""
    model, pl = native["model"], native["platform"]
    prof = run_up(beta0=5.0, t_e=36.0, t_f=40.0)
    py_soil = build_soil_fmu(model, tmp_path / "py" / "S.fmu", backend="python")
    py_rotor = build_rotor_fmu(model.dofs, tmp_path / "py" / "R.fmu",
                               platform_parameters(pl, prof), backend="python")
    rotor = build_rotor_fmu(model.dofs, tmp_path / "c" / "R.fmu",
                            platform_parameters(pl, prof), backend="native")
    a = simulate_cosim(native["soil"], rotor, pl, prof, 1e-3, output_step=0.01).run
    b = simulate_cosim(py_soil, py_rotor, pl, prof, 1e-3, output_step=0.01).run
    for j, d in enumerate(model.dofs):
        err = np.abs(a.q[:, j] - b.q[:, j]).max() / np.abs(b.q[:, j]).max()
        assert err < 1e-13, (d, err)  # measured <= 1.05e-14 (2026-12-25)
        assert a.peaks[d] == pytest.approx(b.peaks[d], rel=1e-12)


@needs_cc
def test_input_derivatives_set_the_motion_polynomial(native):
    """canInterpolateInputs: fmi2SetRealInputDerivatives of q (orders 1-3) and of v_q
    (orders 1-2) give the same step as setting v_q, a_q, j_q; beyond the cubic is refused
    with fmi2Error and a message."""
    rng = np.random.default_rng(5)
    q, v, a, j = (rng.normal(scale=1e-4, size=3) for _ in range(4))

    def run(use_derivatives):
        with Slave(native["soil"], "s") as s:
            s.initialize(0.0)
            f = s.fmu
            vr = {nm: s.vr(nm) for nm in PORTS + [f"{p}_{d}" for p in "vaj" for d in PORTS]}
            f.setReal([vr[p] for p in PORTS], list(q))
            if use_derivatives:
                f.setRealInputDerivatives([vr[p] for p in PORTS], [1, 1, 1], list(v))
                f.setRealInputDerivatives([vr[f"v_{p}"] for p in PORTS], [1, 1, 1], list(a))
                f.setRealInputDerivatives([vr[p] for p in PORTS], [3, 3, 3], list(j))
                from fmpy.fmi1 import FMICallException

                with pytest.raises(FMICallException):
                    f.setRealInputDerivatives([vr["w"]], [4], [1.0])
                assert "beyond the cubic" in s.messages[-1]
            else:
                f.setReal([vr[f"{p}_{d}"] for p in "vaj" for d in PORTS],
                          list(np.concatenate([v, a, j])))
            s.do_step(2e-3)
            return s.get([f"f_{p}" for p in PORTS] + ["work"])

    assert np.array_equal(run(True), run(False))


# ---------------------------------------------------------------- source FMU
LOADER_SRC = r"""
#include <dlfcn.h>
#include <stdio.h>
int main(int argc, char **argv)
{
    void *h = argc > 1 ? dlopen(argv[1], RTLD_NOW | RTLD_LOCAL) : NULL;
    if (!h) { printf("%s\n", dlerror()); return 1; }
    printf("loaded\n");
    return 0;
}
"""


@pytest.fixture(scope="module")
def loader(tmp_path_factory):
    """A C program that only dlopens a library (RTLD_NOW): linked without libm, so a
    library needing libm must say so (NEEDED) or fail with an undefined symbol."""
    d = tmp_path_factory.mktemp("loader")
    (d / "loader.c").write_text(LOADER_SRC)
    subprocess.run([find_compiler(), "-std=c99", str(d / "loader.c"), "-o", str(d / "loader"),
                    "-ldl"], check=True)
    return d / "loader"


def _rebuild_from_build_description(unzipped: Path, libraries: bool = True) -> Path:
    """Compile ``sources/`` as ``sources/buildDescription.xml`` says (source files,
    include folders, definitions, libraries), at -O0, into ``binaries/``."""
    import xml.etree.ElementTree as ET

    src = unzipped / "sources"
    bc = ET.parse(src / "buildDescription.xml").getroot().find("BuildConfiguration")
    fs = bc.find("SourceFileSet")
    assert fs.get("language") == "C99"
    cmd = [find_compiler(), "-std=c99", "-O0", "-shared", "-fPIC"]
    cmd += [f"-I{src / i.get('name')}" for i in fs.findall("IncludeDirectory")]
    cmd += [f"-D{p.get('name')}" + (f"={p.get('value')}" if p.get("value") else "")
            for p in fs.findall("PreprocessorDefinition")]
    cmd += [str(src / f.get("name")) for f in fs.findall("SourceFile")]
    out = unzipped / "binaries" / "linux64" / (bc.get("modelIdentifier") + ".so")
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd += ["-o", str(out)]
    if libraries:
        cmd += [f"-l{lib.get('name')}" for lib in bc.findall("Library")]
    subprocess.run(cmd, check=True, capture_output=True)
    return out


def _loads_and_matches(loader, host, lib, orig, rebuilt, guid, args, key):
    """The rebuilt ``lib`` loads in a program without libm, and the C host's run of it
    (the FMU unzipped in ``rebuilt``) equals the original binary's (in ``orig``) to
    1e-12."""
    res = subprocess.run([str(loader), str(lib)], capture_output=True, text=True)
    assert res.stdout.strip() == "loaded", res.stdout
    want = _numbers(_host_lines(run_host(host["plain"], binary_of(orig), guid,
                                         "file://" + str(orig / "resources"), *args)))
    got = _numbers(_host_lines(run_host(host["plain"], lib, guid,
                                        "file://" + str(rebuilt / "resources"), *args)))
    assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max(), key


def _numbers(lines):
    return np.array([[float(x) for x in ln.split()] for ln in lines if ln[0].isdigit()])


#: the bare host's runs of a rebuilt FMU against the original: the soil driven
#: harmonically, the platform stepped
REBUILD_RUNS = (("soil", ("harmonic", 60, 1e-3, 300, 1e-4, 2e-4, 1e-5)),
                ("rotor", ("steps", 1e-3, 300, 0, 6000.0, 126, 127, 128)))


@needs_cc
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="linux64 binaries")
def test_sources_rebuild_from_the_build_description_and_load_without_libm(native, host,
                                                                          loader, tmp_path):
    """Both FMUs rebuilt from ``sources/`` alone, as ``buildDescription.xml`` declares,
    load in a C program that has not loaded libm and give the original's results (a
    rebuild that leaves out the declared library does not load: the check is real)."""
    for key, args in REBUILD_RUNS:
        guid = read_model_description(str(native[key])).guid
        orig = unzip(native[key], tmp_path / f"{key}_orig")
        d = unzip(native[key], tmp_path / f"{key}_src")
        shutil.rmtree(d / "binaries")
        lib = _rebuild_from_build_description(d)
        _loads_and_matches(loader, host, lib, orig, d, guid, args, key)
        if key == "rotor":
            bare = _rebuild_from_build_description(d, libraries=False)
            res = subprocess.run([str(loader), str(bare)], capture_output=True, text=True)
            assert "undefined symbol" in res.stdout, res.stdout


def _cmake() -> str:
    found = shutil.which("cmake") or Path(sys.executable).with_name("cmake")
    if not Path(found).exists():
        pytest.fail("cmake (pip package 'cmake', a test dependency) is missing")
    return str(found)


@needs_cc
def test_sources_rebuild_with_their_cmakelists_and_give_the_same_results(native, host,
                                                                          loader, tmp_path):
    """Both FMUs rebuilt from ``sources/`` with the ``CMakeLists.txt`` they ship (``cmake
    -S sources -B build && cmake --build build``), as a Dymola or OpenModelica user
    rebuilds an FMU: the library lands in ``binaries/linux64/`` under the model
    identifier, loads without libm in the process, and gives the original's results."""
    cmake = _cmake()
    for key, args in REBUILD_RUNS:
        guid = read_model_description(str(native[key])).guid
        orig = unzip(native[key], tmp_path / f"{key}_orig")
        d = unzip(native[key], tmp_path / f"{key}_cmake")
        shutil.rmtree(d / "binaries")
        build = tmp_path / f"{key}_build"
        for cmd in ([cmake, "-S", str(d / "sources"), "-B", str(build)],
                    [cmake, "--build", str(build), "--config", "Release"]):
            res = subprocess.run(cmd, capture_output=True, text=True)
            assert res.returncode == 0, res.stdout + res.stderr
        lib = binary_of(d)
        assert lib.name == read_model_description(str(native[key])).coSimulation \
            .modelIdentifier + ".so"
        _loads_and_matches(loader, host, lib, orig, d, guid, args, key)


@needs_cc
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="linux64 binaries")
def test_fmpy_rebuild_with_libm_passed_to_cmake_gives_the_same_results(native, loader,
                                                                       tmp_path):
    """fmpy.build.build_platform_binary (cmake) reads the build description's sources
    but not its libraries: with ``cmake_options={"CMAKE_C_STANDARD_LIBRARIES": "-lm"}``
    (docs/fmus.md) the rebuilt platform loads without libm and gives the same motion."""
    from fmpy.build import build_platform_binary

    _cmake()
    d = unzip(native["rotor"], tmp_path / "src")
    shutil.rmtree(d / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(d, build_dir=tmp_path / "build",
                          cmake_options={"CMAKE_C_STANDARD_LIBRARIES": "-lm"})
    res = subprocess.run([str(loader), str(binary_of(d))], capture_output=True, text=True)
    assert res.stdout.strip() == "loaded", res.stdout

    def motion(unzipped):
        with Slave(native["rotor"], "p", unzip_dir=unzipped) as s:
            s.initialize(0.0)
            f = s.port([f"f_{p}" for p in PORTS])
            q = s.port(PORTS)
            rows = []
            for k in range(300):
                f.set(1e3 * np.sin(0.05 * k + np.arange(3)))
                s.do_step(1e-3)
                rows.append(q.get())
        return np.array(rows)

    orig = motion(unzip(native["rotor"], tmp_path / "orig"))
    assert np.abs(motion(d) - orig).max() <= 1e-12 * np.abs(orig).max()


# ---------------------------------------------------------------- no compiler
def test_without_a_compiler_the_python_backend_is_used_with_a_note(monkeypatch, tmp_path,
                                                                  stratum_vf, capsys):
    from cosim.cli import main

    model, model_json = stratum_vf
    monkeypatch.setenv("CC", "/nonexistent/cc")
    assert find_compiler() is None
    backend, note = resolve_backend("auto")
    assert backend == "python" and "no C compiler" in note
    assert main(["build-fmus", "--soil", str(model_json), "-o", str(tmp_path / "f")]) == 0
    out = capsys.readouterr()
    assert "no C compiler found" in out.err and "(python; fmpy.validate_fmu: valid)" in out.out
    fmu = build_soil_fmu(model, tmp_path / "p.fmu", backend="auto")
    assert "pythonfmu" in read_model_description(str(fmu)).generationTool.lower()
    from cosim.fmubuild import FMUBuildError

    with pytest.raises(FMUBuildError, match="needs a C compiler"):
        build_soil_fmu(model, tmp_path / "n.fmu", backend="native")
    for kind in ENGINES:  # the FMUs' engines and the master's exchange loop
        with pytest.raises(NativeBuildError, match="no C compiler"):
            compile_engine(kind, cache=False)
    assert set(ENGINES) == {"soil", "platform", "ecp-loop"}


@needs_cc
@pytest.mark.parametrize("algorithm", ["ecp", "jacobi", "jacobi-importer"])
def test_chunk_loops_through_the_c_functions_equal_the_step_loop(native, algorithm,
                                                                 monkeypatch):
    """The master's chunk loops (FMI calls on addresses, rows in place) give bit for bit
    the histories of the algorithms' plain step loops on the same FMUs."""
    from cosim.master.algorithms import ALGORITHM_CLASSES

    pl = native["platform"]
    prof = run_up(9.0, 2.0, 2.0)
    fast = simulate_cosim(native["soil"], native["rotor"], pl, prof, 2.5e-4,
                          algorithm=algorithm)
    monkeypatch.delattr(ALGORITHM_CLASSES[algorithm], "run_chunk")
    plain = simulate_cosim(native["soil"], native["rotor"], pl, prof, 2.5e-4,
                           algorithm=algorithm)
    assert np.array_equal(fast.run.q, plain.run.q)
    assert np.array_equal(fast.run.f_soil, plain.run.f_soil)
    # the books form the force seen per chunk (e = pf + SJ d for all rows at once): the
    # energy residual agrees to round-off of the rotor work
    assert abs(fast.energy_residual - plain.energy_residual) <= 1e-12 * abs(plain.rotor_work)


@needs_cc
def test_build_fmus_writes_the_accurate_importer_step_that_fmpy_runs(native, tmp_path,
                                                                          capsys):
    """`cosim build-fmus`: native FMUs by default, named ones with --name, the step of the
    plain Jacobi importer (the largest round step with the peaks within 1 %,
    cosim.accuracy) in the SSP's annotations and both FMUs' default experiment; fmpy's
    simulate_ssp validates the SSP and at that step stays bounded; at 1.25 x the stability
    limit the platform refuses the first step."""
    from fmpy.ssp.simulation import simulate_ssp

    from cosim.accuracy import accurate_step
    from cosim.cli import main
    from cosim.ssp import recommended_step
    from cosim.stability import critical_step

    model_json = tmp_path / "m.json"
    native["model"].to_json(model_json)
    out = tmp_path / "fmus"
    assert main(["build-fmus", "--soil", str(model_json), "-o", str(out),
                 "--name", "PileGroupB"]) == 0
    printed = capsys.readouterr().out
    assert "(native; fmpy.validate_fmu: valid)" in printed
    ssp = out / "system.ssp"
    h = recommended_step(ssp)
    h_c = critical_step(native["model"], native["platform"], "jacobi-importer")
    declared = accurate_step(native["model"], native["platform"], native["profile"])
    assert h == declared.h and 0 < h < 0.8 * h_c
    assert f"declared step {h * 1e3:g} ms" in printed and "stable step" in printed
    for fmu, ident in (("SoilImpedance.fmu", "PileGroupB"),
                       ("RotorPlatform.fmu", "PileGroupB_Platform")):
        md = read_model_description(str(out / fmu))
        assert md.coSimulation.modelIdentifier == ident
        assert float(md.defaultExperiment.stepSize) == h
    res = simulate_ssp(str(ssp), stop_time=1.0, step_size=h)
    u = np.abs(res["platform.u"])
    assert np.all(np.isfinite(u)) and np.max(u[len(u) // 2:]) < 1e3 * np.max(u[: len(u) // 4])
    # beyond the limit the platform FMU refuses the first step before it runs, naming the
    # stable and the declared step (before 2026-12-25 the coupling diverged until an FMU
    # refused a step that would make its state non-finite)
    with pytest.raises(Exception, match="fmi2DoStep"):
        simulate_ssp(str(ssp), stop_time=3.0, step_size=1.25 * h_c)
    log = capsys.readouterr().out
    assert f"above {h_c:g} s, the largest step at which plain coupling" in log, log
    assert f"the declared step, {h:g} s" in log and "non-finite" not in log, log


@needs_cc
@pytest.mark.skipif("win64" not in __import__("cosim.nativebuild").nativebuild
                    .find_cross_compilers(), reason="no mingw-w64 cross compiler")
def test_win64_binary_when_a_mingw_cross_compiler_is_present(native):
    """With x86_64-w64-mingw32-gcc on the PATH each native FMU also carries
    binaries/win64/<modelIdentifier>.dll: a PE DLL that exports every FMI 2.0 function and
    imports only the Windows C runtime and KERNEL32."""
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    for key in ("soil", "rotor"):
        ident = read_model_description(str(native[key])).coSimulation.modelIdentifier
        with zipfile.ZipFile(native[key]) as z:
            dll = z.read(f"binaries/win64/{ident}.dll")
        assert dll[:2] == b"MZ"
        if objdump:
            path = native["dir"] / f"{key}.dll"
            path.write_bytes(dll)
            info = subprocess.run([objdump, "-p", str(path)], capture_output=True,
                                  text=True).stdout
            for fn in ("fmi2Instantiate", "fmi2DoStep", "fmi2GetDerivatives",
                       "fmi2SerializeFMUstate"):
                assert f"] {fn}\n" in info, fn
            dlls = {ln.split(":")[1].strip().lower() for ln in info.splitlines()
                    if "DLL Name:" in ln}
            assert dlls <= {"kernel32.dll", "msvcrt.dll"}, dlls
