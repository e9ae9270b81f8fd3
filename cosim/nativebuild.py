"""Native (C) soil FMU: compiling the engine once, writing the FMU around it.

The engine is C99 in two parts, as in the FMI Reference FMUs: the FMI 2.0 core
(``ssi_kernel/c/fmi2_core.c``: every fmi2 call, Model Exchange and Co-Simulation, the
life cycle, misuse answered with fmi2Error) and the model (``soil_fmu/native/
soil_model.c``: variables and exact stepping), with ``ssi_kernel/c/linalg.c``.  It is
compiled against the FMI headers that fmpy ships, links nothing but libc, and reads its
model from the FMU's ``resources/model.dat`` at instantiation, so one compiled binary
serves every soil model: it is built once per engine version and platform and cached
(``$XDG_CACHE_HOME/ssi-cosim``, else ``~/.cache/ssi-cosim``).

Each FMU carries that binary as ``binaries/<platform>/<modelIdentifier>.so`` and the C
sources under ``sources/`` (a source FMU: ``fmpy.build.build_platform_binary`` rebuilds
the binary for another platform).  The modelIdentifier is ``SoilImpedance_<hash>`` of the
model (or a given name), so FMUs of different models coexist in one importer.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import uuid
import zipfile
from datetime import datetime, timezone
from pathlib import Path
from xml.etree import ElementTree as ET

import ssi_kernel
import soil_fmu
from ssi_kernel.constants import DEFAULT_STEP, DOF_ORDER
from ssi_kernel.errors import SSIError

CORE_DIR = Path(ssi_kernel.__file__).parent / "c"
SOIL_NATIVE_DIR = Path(soil_fmu.__file__).parent / "native"
SOIL_SOURCES = (CORE_DIR / "fmi2_core.c", CORE_DIR / "linalg.c", CORE_DIR / "linalg.h",
                CORE_DIR / "model.h", SOIL_NATIVE_DIR / "soil_model.c")
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-fPIC", "-shared")


class NativeBuildError(SSIError, RuntimeError):
    """No C compiler, or the engine did not compile."""


def fmi_include_dir() -> Path:
    """The FMI 2.0 headers shipped with fmpy (``fmi2Functions.h`` and its two includes)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else the first of cc, gcc, clang on the PATH."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc)
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def platform_folder() -> str:
    """FMI 2.0 binaries folder of this platform (linux64, darwin64, win64)."""
    import fmpy

    return fmpy.platform


def _shared_suffix() -> str:
    return {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")


def engine_version(sources=SOIL_SOURCES) -> str:
    """Digest of the engine's sources and the FMI headers (the cache key)."""
    h = hashlib.sha256()
    for p in [*sources, *(fmi_include_dir() / n for n in ("fmi2Functions.h",
                                                            "fmi2FunctionTypes.h",
                                                            "fmi2TypesPlatform.h"))]:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    h.update(" ".join(CFLAGS).encode())
    return h.hexdigest()[:12]


def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ssi-cosim"


def compile_engine(sources=SOIL_SOURCES, *, compiler: str | None = None,
                   extra_flags=(), cache: bool = True) -> Path:
    """Compile the engine (cached per engine version, platform and flags).

    Parameters
    ----------
    sources : sequence of Path
        C sources and headers (the headers only enter the cache key).
    compiler : str, optional
        Path of the C compiler (default :func:`find_compiler`).
    extra_flags : sequence of str
        More compiler flags (e.g. ``-fsanitize=address``); part of the cache key.
    cache : bool
        Reuse a binary compiled before.

    Returns
    -------
    Path
        The shared library.
    """
    cc = compiler or find_compiler()
    if cc is None:
        raise NativeBuildError("no C compiler found (cc, gcc or clang; or set CC)")
    key = engine_version(sources) + "-" + hashlib.sha256(
        (cc + " ".join(extra_flags)).encode()).hexdigest()[:6]
    out = cache_dir() / "engines" / platform_folder() / key / ("soil" + _shared_suffix())
    if cache and out.exists():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    c_files = [str(p) for p in sources if p.suffix == ".c"]
    includes = {str(p.parent) for p in sources} | {str(fmi_include_dir())}
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    cmd = [cc, *CFLAGS, *extra_flags, *(f"-I{d}" for d in sorted(includes)), *c_files,
           "-o", str(tmp)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or not tmp.exists():
        tmp.unlink(missing_ok=True)
        raise NativeBuildError(f"the C engine did not compile ({' '.join(cmd)}):\n"
                               f"{proc.stderr.strip()}")
    warnings = proc.stderr.strip()
    if warnings and "-Werror" not in extra_flags:
        (out.parent / "compiler-warnings.txt").write_text(warnings)
    tmp.replace(out)
    return out


# ---------------------------------------------------------------------------- resources
def model_dat(model, guid: str) -> str:
    """The soil model as ``resources/model.dat`` (read by soil_model.c).

    Plain text: ``ssi-soil-model 1``, ``guid G``, ``n N``, ``nx NX``, then ``A``, ``B``,
    ``C``, ``D0``, ``D1`` each followed by its entries row-major (``repr`` of the doubles:
    exact round trip), then ``end``.
    """
    n, nx = len(model.dofs), model.A.shape[0]
    lines = ["ssi-soil-model 1", f"guid {guid}", f"n {n}", f"nx {nx}"]
    for name in ("A", "B", "C", "D0", "D1"):
        values = getattr(model, name).ravel()
        lines.append(name)
        lines += [" ".join(repr(float(v)) for v in values[i:i + 6])
                  for i in range(0, len(values), 6)]
    lines.append("end")
    return "\n".join(lines) + "\n"


def model_hash(model) -> str:
    return hashlib.sha256(model.to_json().encode()).hexdigest()[:10]


# ---------------------------------------------------------------------------- variables
INPUT_DOC = {"": "displacement", "v_": "velocity", "a_": "acceleration", "j_": "jerk"}
OUTPUT_DOC = (("f", "soil force (the platform applies it; it feels -f)"),
              ("m", "memory force C x"), ("dm", "rate of the memory force"),
              ("pf0", "projected force over the next interface_step (motion held), value"),
              ("pf1", "projected force over the next interface_step (motion held), rate"),
              ("pf2", "projected force over the next interface_step (motion held), 2nd rate"))


def soil_variables(dofs, nx: int) -> list[dict]:
    """The native soil FMU's variables in value-reference order (soil_model.c's layout).

    Each is a dict with ``name, causality, variability, description, unit`` and optional
    ``initial, start, derivative`` (the name of the state), ``kind`` (input, output,
    state_output, parameter, calculated, state, derivative).
    """
    from .fmubuild import soil_unit

    n = len(dofs)
    out = []

    def add(name, causality, variability, description, kind, unit=None, **kw):
        out.append({"name": name, "causality": causality, "variability": variability,
                    "description": description, "kind": kind,
                    "unit": unit if unit is not None else soil_unit(name), **kw})

    for prefix, doc in INPUT_DOC.items():
        for d in dofs:
            add(f"{prefix}{d}", "input", "continuous",
                f"{doc} of {d} at the start of the step", "input", start=0.0)
    for prefix, doc in OUTPUT_DOC:
        for d in dofs:
            add(f"{prefix}_{d}", "output", "continuous", f"{doc}, {d}", "output")
    add("work", "output", "continuous", "work done on the soil since the start, int f . dq "
        "(exact in co-simulation; a state in model exchange)", "state_output", initial="exact",
        start=0.0)
    add("work_memory", "output", "continuous", "part of the work done by the memory force "
        "C x", "state_output", initial="exact", start=0.0)
    add("interface_step", "parameter", "tunable", "communication step of the projected-force "
        "outputs and SJ", "parameter", start=DEFAULT_STEP)
    for name in ("D0", "D1"):
        for i in range(n):
            for j in range(n):
                add(f"{name}[{i + 1},{j + 1}]", "calculatedParameter", "fixed",
                    f"{name} entry (f_{dofs[i]}, {dofs[j]})", "calculated", initial="calculated")
    rows = [f"pf{k}_{d}" for k in range(3) for d in dofs]
    cols = [f"{p}_{d}" for p in ("v", "a", "j") for d in dofs]
    for r in range(3 * n):
        for c in range(3 * n):
            # d pf_k / d (v, a, j)_l: N/s^k per m/s^(l+1)
            k, lvl = r // n, c // n
            unit = _ratio_unit(k, lvl)
            add(f"SJ[{r + 1},{c + 1}]", "calculatedParameter", "tunable",
                f"d {rows[r]} / d {cols[c]} (follows interface_step)", "calculated",
                unit=unit, initial="calculated")
    for k in range(nx):
        add(f"x[{k + 1}]", "local", "continuous", f"internal soil state {k + 1}", "state",
            unit="m.s", initial="exact", start=0.0)
    for k in range(nx):
        add(f"der(x[{k + 1}])", "local", "continuous", f"rate of internal soil state {k + 1}",
            "derivative", unit="m", derivative=f"x[{k + 1}]")
    add("der(work)", "local", "continuous", "power into the soil, f . v", "derivative",
        unit="W", derivative="work")
    add("der(work_memory)", "local", "continuous", "power of the memory force, (C x) . v",
        "derivative", unit="W", derivative="work_memory")
    return out


def _ratio_unit(k: int, lvl: int) -> str:
    """Unit of d pf_k [N/s^k] / d (v, a, j)_lvl [m/s^(lvl+1)] = N.s^(lvl+1-k)/m."""
    p = lvl + 1 - k
    return {-2: "N/(m.s2)", -1: "N/(m.s)", 0: "N/m", 1: "N.s/m", 2: "N.s2/m",
            3: "N.s3/m"}[p]


NATIVE_UNITS = {"m.s": {"m": 1, "s": 1}, "W": {"kg": 1, "m": 2, "s": -3},
                "N/(m.s2)": {"kg": 1, "s": -4}, "N/(m.s)": {"kg": 1, "s": -3},
                "N.s2/m": {"kg": 1}, "N.s3/m": {"kg": 1, "s": 1}}


def soil_model_description(dofs, nx: int, model_identifier: str, guid: str,
                           sources: list[str], description: str) -> bytes:
    """modelDescription.xml of the native soil FMU (ME and CS, one binary)."""
    from .fmubuild import UNITS

    variables = soil_variables(dofs, nx)
    index = {v["name"]: k + 1 for k, v in enumerate(variables)}
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": "SoilImpedance", "guid": guid,
        "description": description, "author": "ssi-cosim",
        "generationTool": f"ssi-cosim native engine {engine_version()}",
        "generationDateAndTime": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    common = {"modelIdentifier": model_identifier, "canGetAndSetFMUstate": "true",
              "canSerializeFMUstate": "true", "canNotUseMemoryManagementFunctions": "true",
              "providesDirectionalDerivative": "false"}
    me = ET.SubElement(root, "ModelExchange", {**common,
                                               "completedIntegratorStepNotNeeded": "true"})
    cs = ET.SubElement(root, "CoSimulation", {
        **common, "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "true", "maxOutputDerivativeOrder": "0"})
    for el in (me, cs):
        sf = ET.SubElement(el, "SourceFiles")
        for name in sources:
            ET.SubElement(sf, "File", {"name": name})
    all_units = {**UNITS, **NATIVE_UNITS}
    units = ET.SubElement(root, "UnitDefinitions")
    for name in sorted({v["unit"] for v in variables if v["unit"]}):
        u = ET.SubElement(units, "Unit", {"name": name})
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in all_units[name].items()})
    cats = ET.SubElement(root, "LogCategories")
    for name, doc in (("logStatusError", "errors: misuse and refused calls"),
                      ("logAll", "everything (with logging on)")):
        ET.SubElement(cats, "Category", {"name": name, "description": doc})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stopTime": "250.0",
                                              "stepSize": repr(DEFAULT_STEP)})
    mv = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(variables):
        attrs = {"name": v["name"], "valueReference": str(vr),
                 "description": v["description"], "causality": v["causality"],
                 "variability": v["variability"]}
        if "initial" in v:
            attrs["initial"] = v["initial"]
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        real = {}
        if v["unit"]:
            real["unit"] = v["unit"]
        if "start" in v:
            real["start"] = repr(float(v["start"]))
        if "derivative" in v:
            real["derivative"] = str(index[v["derivative"]])
        ET.SubElement(sv, "Real", real)
    ms = ET.SubElement(root, "ModelStructure")
    q = [index[d] for d in dofs]
    vel = [index[f"v_{d}"] for d in dofs]
    xs = [index[f"x[{k + 1}]"] for k in range(nx)]
    deps_of = {"f": q + vel + xs, "m": xs, "dm": q + xs, "pf0": q + xs, "pf1": q + xs,
               "pf2": q + xs}

    def unknown(parent, name, deps=None):
        attrs = {"index": str(index[name])}
        if deps is not None:
            attrs["dependencies"] = " ".join(map(str, sorted(deps)))
            attrs["dependenciesKind"] = " ".join("dependent" for _ in deps)
        ET.SubElement(parent, "Unknown", attrs)

    outs = ET.SubElement(ms, "Outputs")
    for v in variables:
        if v["kind"] == "output":
            unknown(outs, v["name"], deps_of[v["name"].split("_")[0]])
        elif v["kind"] == "state_output":
            unknown(outs, v["name"], [index[v["name"]]])
    ders = ET.SubElement(ms, "Derivatives")
    for v in variables:
        if v["kind"] == "derivative":
            deps = {"work": q + vel + xs, "work_memory": vel + xs}.get(v["derivative"], q + xs)
            unknown(ders, v["name"], deps)
    init = ET.SubElement(ms, "InitialUnknowns")
    for v in variables:
        if v["kind"] in ("output", "calculated", "derivative"):
            unknown(init, v["name"])
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_native_soil_fmu(model, dest, name: str | None = None, *, engine: Path | None = None
                          ) -> Path:
    """Write the native soil FMU of ``model`` (see module docstring).

    Parameters
    ----------
    model : soil_fmu.model.SoilModel
        Stable.
    dest : path
        The ``.fmu`` to write (its folder is created; written through a temporary file).
    name : str, optional
        modelIdentifier (a C identifier); default ``SoilImpedance_<model hash>``.
    engine : Path, optional
        A compiled engine (default :func:`compile_engine`).

    Returns
    -------
    Path
    """
    dofs = [d for d in DOF_ORDER if d in model.dofs]
    if list(model.dofs) != dofs:
        raise NativeBuildError(f"the model's DOFs {model.dofs} are not in the order {DOF_ORDER}")
    ident = name or f"SoilImpedance_{model_hash(model)}"
    if not (ident.isidentifier() and ident.isascii()):
        raise NativeBuildError(f"FMU name {ident!r} must be a C identifier (letters, digits, _)")
    engine = engine or compile_engine()
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"ssi-cosim:{ident}:{model_hash(model)}:"
                                f"{engine_version()}")) + "}"
    description = ("Frequency-dependent soil impedance of a pile group as a rational model "
                   "with internal states (Cazzani & Ruge 2013); exact stepping in "
                   "co-simulation, its states for the importer's solver in model exchange")
    md = soil_model_description(dofs, model.A.shape[0], ident, guid,
                                [p.name for p in SOIL_SOURCES if p.suffix == ".c"], description)
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.{os.getpid()}.tmp")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", md)
            z.write(engine, f"binaries/{platform_folder()}/{ident}{_shared_suffix()}")
            z.writestr("resources/model.dat", model_dat(model, guid))
            z.writestr("resources/model.json", model.to_json())
            for p in SOIL_SOURCES:
                z.write(p, f"sources/{p.name}")
            for h in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
                z.write(fmi_include_dir() / h, f"sources/{h}")
        tmp.replace(dest)
    finally:
        tmp.unlink(missing_ok=True)
    return dest
