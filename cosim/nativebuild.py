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
import uuid
import zipfile
from datetime import UTC, datetime
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

import rotor_fmu
import soil_fmu
import ssi_kernel
from soil_fmu.files import replacing
from ssi_kernel import fmu_layout
from ssi_kernel.constants import DEFAULT_STEP, DOF6_ORDER, DOF_ORDER, PORT_OF_DOF
from ssi_kernel.errors import SSIError

from . import units

#: rotor speed [rad/s] behind the soil FMU's rate nominals when no platform is known
DEFAULT_OMEGA = 100.0

CORE_DIR = Path(ssi_kernel.__file__).parent / "c"
SOIL_NATIVE_DIR = Path(soil_fmu.__file__).parent / "native"
ROTOR_NATIVE_DIR = Path(rotor_fmu.__file__).parent / "native"
MASTER_C_DIR = Path(__file__).parent / "master" / "c"
CORE_SOURCES = (CORE_DIR / "fmi2_core.c", CORE_DIR / "linalg.c", CORE_DIR / "resource.c",
                CORE_DIR / "stepmap.c", CORE_DIR / "linalg.h", CORE_DIR / "model.h",
                CORE_DIR / "resource.h", CORE_DIR / "stepmap.h")
#: the engines: kind -> (sources, libraries)
ENGINES = {"soil": (CORE_SOURCES + (SOIL_NATIVE_DIR / "soil_model.c",
                                     SOIL_NATIVE_DIR / "soil_config.h"), ("-lm",)),
           "platform": (CORE_SOURCES + (ROTOR_NATIVE_DIR / "platform_model.c",
                                        ROTOR_NATIVE_DIR / "platform_config.h",
                                        ROTOR_NATIVE_DIR / "platform6_config.h"), ("-lm",)),
           # not an FMU: the master's exchange loop of the default algorithm
           "ecp-loop": ((MASTER_C_DIR / "ecp_loop.c",), ())}
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-fPIC", "-shared",
          "-fvisibility=hidden")


class NativeBuildError(SSIError, RuntimeError):
    """No C compiler, or the engine did not compile."""


#: the FMI 2.0 standard's headers, shipped with the C sources (ssi_kernel/c/fmi2/README.md)
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


def fmi_include_dir() -> Path:
    """The FMI 2.0 headers (``fmi2Functions.h`` and its two includes) shipped with the
    project's C sources (``ssi_kernel/c/fmi2``)."""
    return CORE_DIR / "fmi2"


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


#: cross compilers: FMI 2.0 binaries folder -> compiler names tried on the PATH
CROSS_COMPILERS = {"win64": ("x86_64-w64-mingw32-gcc",)}


def find_cross_compilers() -> dict[str, str]:
    """The cross compilers present, ``{binaries folder: compiler path}`` (not for the
    platform we run on: that binary comes from :func:`find_compiler`)."""
    out = {}
    for folder, names in CROSS_COMPILERS.items():
        if folder == platform_folder():
            continue
        for name in names:
            path = shutil.which(name)
            if path:
                out[folder] = path
                break
    return out


def _shared_suffix(folder: str | None = None) -> str:
    folder = folder or platform_folder()
    return {"win64": ".dll", "win32": ".dll", "darwin64": ".dylib"}.get(folder, ".so")


def engine_version(sources=ENGINES["soil"][0]) -> str:
    """Digest of the engine's sources and the FMI headers (the cache key)."""
    h = hashlib.sha256()
    for p in [*sources, *(fmi_include_dir() / n for n in FMI_HEADERS)]:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    h.update(" ".join(CFLAGS).encode())
    return h.hexdigest()[:12]


def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ssi-cosim"


def compile_engine(kind: str = "soil", *, compiler: str | None = None,
                   extra_flags=(), cache: bool = True, target: str | None = None) -> Path:
    """Compile an engine (cached per engine version, platform and flags).

    Parameters
    ----------
    kind : str
        ``soil``, ``platform`` or ``ecp-loop`` (:data:`ENGINES`).
    compiler : str, optional
        Path of the C compiler (default :func:`find_compiler`).
    extra_flags : sequence of str
        More compiler flags (e.g. ``-fsanitize=address``); part of the cache key.
    cache : bool
        Reuse a binary compiled before.
    target : str, optional
        FMI binaries folder to build for (default this platform; ``win64`` with a
        mingw-w64 cross compiler, :func:`find_cross_compilers`).

    Returns
    -------
    Path
        The shared library.
    """
    sources, libs = ENGINES[kind]
    target = target or platform_folder()
    cc = compiler or (find_compiler() if target == platform_folder()
                      else find_cross_compilers().get(target))
    if cc is None:
        raise NativeBuildError(f"no C compiler found for {target} (cc, gcc or clang; or set "
                               "CC)")
    flags = CFLAGS if target == platform_folder() else tuple(
        f for f in CFLAGS if f != "-fPIC") + ("-static-libgcc",)
    key = engine_version(sources) + "-" + hashlib.sha256(
        (cc + " ".join(extra_flags)).encode()).hexdigest()[:6]
    out = cache_dir() / "engines" / target / key / (kind + _shared_suffix(target))
    if cache and out.exists():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    c_files = [str(p) for p in sources if p.suffix == ".c"]
    includes = {str(p.parent) for p in sources} | {str(fmi_include_dir())}
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    cmd = [cc, *flags, *extra_flags, *(f"-I{d}" for d in sorted(includes)), *c_files,
           "-o", str(tmp), *libs]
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
def model_dat(matrices, guid: str, nominal=None, band=None) -> str:
    """The soil model as ``resources/model.dat`` (read by soil_model.c).

    Plain text: ``ssi-soil-model 1``, ``guid G``, ``n N``, ``nx NX``, then ``A``, ``B``,
    ``C``, ``D0``, ``D1`` each followed by its entries row-major (``repr`` of the doubles:
    exact round trip), optionally ``nominal`` and the nx + 2 states' nominals
    (:func:`ssi_kernel.nominals.soil_state_nominals`; 1 without), optionally ``band``
    and the band [rad/s] the model was fitted on (:func:`soil_fmu.band.model_band`; the
    FMU logs it on instantiation), then ``end``.
    ``matrices`` = ``(A, B, C, D0, D1)`` in the physical ports
    (:func:`ssi_kernel.contract.physical_matrices`).
    """
    A, B, C, D0, D1 = matrices
    n, nx = D0.shape[0], A.shape[0]
    lines = ["ssi-soil-model 1", f"guid {guid}", f"n {n}", f"nx {nx}"]
    blocks = list(zip(("A", "B", "C", "D0", "D1"), matrices))
    if nominal is not None:
        blocks.append(("nominal", nominal))
    for name, mat in blocks:
        values = np.asarray(mat, float).ravel()
        lines.append(name)
        lines += [" ".join(repr(float(v)) for v in values[i:i + 6])
                  for i in range(0, len(values), 6)]
    if band is not None:
        lines += ["band", f"{float(band[0])!r} {float(band[1])!r}"]
    lines.append("end")
    return "\n".join(lines) + "\n"


def model_hash(model) -> str:
    return hashlib.sha256(model.to_json().encode()).hexdigest()[:10]




def platform_dat(ports, parameters: dict, guid: str, steps: dict | None = None) -> str:
    """The platform's start values as ``resources/platform.dat`` (platform_model.c):
    ``ssi-platform-model 1``, ``guid G``, ``dofs w u phi ;``, ``name value`` lines, ``end``;
    with ``steps`` also ``declared_step H`` and ``stable_step H`` [s] (plain coupling with
    the soil FMU built beside it: above the declared step the FMU warns once, above the
    stable step it refuses the step)."""
    lines = ["ssi-platform-model 1", f"guid {guid}", "dofs " + " ".join(ports) + " ;"]
    for k, v in (steps or {}).items():
        lines.append(f"{k} {float(v)!r}")
    for k, v in parameters.items():
        lines.append(f"{k} {int(v)}" if k in ("profile", "coupling") else f"{k} {float(v)!r}")
    lines.append("end")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- variables
def soil_variables(ports, nx: int) -> list[dict]:
    """The native soil FMU's variables in value-reference order: the blocks of
    :data:`ssi_kernel.fmu_layout.SOIL_LAYOUT` (which soil_model.c reads through
    ``soil_config.h``), with their units."""
    out = fmu_layout.variables(fmu_layout.SOIL_LAYOUT, ports, nx)
    for v in out:
        v["unit"] = units.soil_unit(v["name"], ports) if v["type"] == "Real" else None
        if v.get("start") == "parameter":  # interface_step
            v["start"] = DEFAULT_STEP
    return out


def platform_variables(ports, parameters: dict) -> list[dict]:
    """The native platform FMU's variables in value-reference order: the blocks of
    :data:`ssi_kernel.fmu_layout.PLATFORM_LAYOUT` (six DOFs ``PLATFORM6_LAYOUT``;
    platform_model.c reads them through ``platform_config.h``, ``platform6_config.h``),
    with their units and the parameters' start values."""
    six = _is_six(ports)
    default = {name: (value, doc) for name, value, _unit, doc in fmu_layout.fmu_parameters(six)}
    out = fmu_layout.variables(fmu_layout.PLATFORM6_LAYOUT if six else fmu_layout.PLATFORM_LAYOUT,
                               ports, docs={k: d for k, (_, d) in default.items()})
    for v in out:
        v["unit"] = units.rotor_unit(v["name"], ports) if v["type"] == "Real" else None
        if v.get("start") == "parameter":
            name = v["name"]
            if v["type"] == "Integer":
                v["start"] = int(parameters.get(name, 0))
            else:
                v["start"] = float(parameters.get(name, default[name][0]))
    return out


def model_description(variables: list[dict], model_name: str, model_identifier: str,
                      guid: str, sources: list[str], description: str, dependencies,
                      default_step: float = DEFAULT_STEP, stop_time: float = 250.0) -> bytes:
    """modelDescription.xml of a native FMU (Model Exchange and Co-Simulation, one binary).

    ``dependencies(variable, index)`` gives the indices (1-based) an output or derivative
    depends on; ``index`` maps names to indices.
    """
    index = {v["name"]: k + 1 for k, v in enumerate(variables)}
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_name, "guid": guid,
        "description": description, "author": "ssi-cosim",
        "generationTool": f"ssi-cosim native engine {engine_version()}",
        "generationDateAndTime": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    common = {"modelIdentifier": model_identifier, "canGetAndSetFMUstate": "true",
              "canSerializeFMUstate": "true", "canNotUseMemoryManagementFunctions": "true",
              "providesDirectionalDerivative": "true"}
    me = ET.SubElement(root, "ModelExchange", {**common,
                                               "completedIntegratorStepNotNeeded": "true"})
    cs = ET.SubElement(root, "CoSimulation", {
        **common, "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "true", "maxOutputDerivativeOrder": "0"})
    for el in (me, cs):
        sf = ET.SubElement(el, "SourceFiles")
        for name in sources:
            ET.SubElement(sf, "File", {"name": name})
    ud = ET.SubElement(root, "UnitDefinitions")
    for name in sorted({v["unit"] for v in variables if v["unit"]}):
        u = ET.SubElement(ud, "Unit", {"name": name})
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in units.BASE_UNITS[name].items()})
    cats = ET.SubElement(root, "LogCategories")
    for name, doc in (("logStatusError", "errors: misuse and refused calls"),
                      ("logAll", "everything (with logging on)")):
        ET.SubElement(cats, "Category", {"name": name, "description": doc})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stopTime": repr(stop_time),
                                              "stepSize": repr(float(default_step))})
    mv = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(variables):
        attrs = {"name": v["name"], "valueReference": str(vr),
                 "description": v["description"], "causality": v["causality"],
                 "variability": v["variability"]}
        if "initial" in v:
            attrs["initial"] = v["initial"]
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        typ = {}
        if v["unit"]:
            typ["unit"] = v["unit"]
        if "nominal" in v:
            typ["nominal"] = repr(float(v["nominal"]))
        if "start" in v:
            typ["start"] = str(v["start"]) if v["type"] == "Integer" else repr(float(v["start"]))
        if "derivative" in v:
            typ["derivative"] = str(index[v["derivative"]])
        ET.SubElement(sv, v["type"], typ)
    ms = ET.SubElement(root, "ModelStructure")

    def unknown(parent, v, deps=None):
        attrs = {"index": str(index[v["name"]])}
        if deps is not None:
            deps = sorted(set(deps))
            attrs["dependencies"] = " ".join(map(str, deps))
            attrs["dependenciesKind"] = " ".join("dependent" for _ in deps)
        ET.SubElement(parent, "Unknown", attrs)

    outs = ET.SubElement(ms, "Outputs")
    for v in variables:
        if v["kind"] in ("output", "state_output"):
            unknown(outs, v, dependencies(v, index))
    ders = ET.SubElement(ms, "Derivatives")
    for v in variables:
        if v["kind"] == "derivative":
            unknown(ders, v, dependencies(v, index))
    init = ET.SubElement(ms, "InitialUnknowns")
    for v in variables:
        if v["kind"] in ("output", "calculated", "derivative"):
            unknown(init, v)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_description(ident: str, sources, libs) -> bytes:
    """``sources/buildDescription.xml`` (the FMI 3.0 build description, which FMI 2.0 tools
    such as fmpy and fmi-bd2cmake read too): the C99 source files, the include folder
    (``sources/`` itself) and the libraries to link (``-lm`` -> ``m``).  No preprocessor
    definition is needed; the internal functions are hidden by an attribute in the
    sources, so no compiler option is needed either."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    bc = ET.SubElement(root, "BuildConfiguration", {
        "modelIdentifier": ident,
        "description": "one shared library exporting the FMI 2.0 functions"})
    fs = ET.SubElement(bc, "SourceFileSet", {"language": "C99"})
    for p in sources:
        if p.suffix == ".c":
            ET.SubElement(fs, "SourceFile", {"name": p.name})
    ET.SubElement(fs, "IncludeDirectory", {"name": "."})
    for lib in libs:
        ET.SubElement(bc, "Library", {"name": lib.removeprefix("-l"),
                                      "description": "the C math library (libm)"})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def cmake_lists(ident: str, sources, libs) -> str:
    """``sources/CMakeLists.txt``: the FMU's shared library rebuilt from ``sources/`` with
    CMake (as the FMI Reference FMUs ship one), into ``binaries/<platform>/`` beside
    ``sources/`` — ``cmake -S sources -B build && cmake --build build --config Release``.
    The same C99 files, include folder and libraries as :func:`build_description`; the
    internal functions hidden (``C_VISIBILITY_PRESET hidden``), the library named as the
    model identifier without a ``lib`` prefix."""
    files = " ".join(p.name for p in sources if p.suffix == ".c")
    links = " ".join(lib.removeprefix("-l") for lib in libs)
    return f"""# Rebuild this FMU's binary from its sources (FMI 2.0, C99), e.g.
#   cmake -S sources -B build && cmake --build build --config Release
# writes binaries/<platform>/{ident}.<so|dll|dylib> beside sources/.
cmake_minimum_required(VERSION 3.10)
project({ident} C)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()
if(WIN32)
  if(CMAKE_SIZEOF_VOID_P EQUAL 8)
    set(FMI_PLATFORM win64)
  else()
    set(FMI_PLATFORM win32)
  endif()
elseif(APPLE)
  set(FMI_PLATFORM darwin64)
elseif(CMAKE_SIZEOF_VOID_P EQUAL 8)
  set(FMI_PLATFORM linux64)
else()
  set(FMI_PLATFORM linux32)
endif()
set(FMI_BINARIES "${{CMAKE_CURRENT_SOURCE_DIR}}/../binaries/${{FMI_PLATFORM}}")
add_library({ident} SHARED {files})
target_include_directories({ident} PRIVATE "${{CMAKE_CURRENT_SOURCE_DIR}}")
set_target_properties({ident} PROPERTIES
  PREFIX ""
  C_VISIBILITY_PRESET hidden
  LIBRARY_OUTPUT_DIRECTORY "$<1:${{FMI_BINARIES}}>"
  RUNTIME_OUTPUT_DIRECTORY "$<1:${{FMI_BINARIES}}>")
if(NOT WIN32)
  target_link_libraries({ident} PRIVATE {links})
endif()
"""


def _write_fmu(dest: Path, md: bytes, engines: dict, ident: str, resources: dict,
               sources, libs=()) -> Path:
    dest = Path(dest)
    with replacing(dest) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md)
        for folder, engine in engines.items():
            z.write(engine, f"binaries/{folder}/{ident}{_shared_suffix(folder)}")
        for name, text in resources.items():
            z.writestr(f"resources/{name}", text)
        for p in sources:
            z.write(p, f"sources/{p.name}")
        z.writestr("sources/buildDescription.xml", build_description(ident, sources, libs))
        z.writestr("sources/CMakeLists.txt", cmake_lists(ident, sources, libs))
        for h in FMI_HEADERS:
            z.write(fmi_include_dir() / h, f"sources/{h}")
    return dest


def engines_for(kind: str, engine: Path) -> dict:
    """``{binaries folder: library}``: this platform's engine, and one per cross compiler
    found (a cross build that fails is left out with a warning, the FMU still works on
    the platforms it has)."""
    import warnings

    out = {platform_folder(): engine}
    for folder in find_cross_compilers():
        try:
            out[folder] = compile_engine(kind, target=folder)
        except NativeBuildError as exc:
            warnings.warn(f"no {folder} binary: {exc}", stacklevel=2)
    return out


def _identifier(name: str | None, default: str) -> str:
    ident = name or default
    if not (ident.isidentifier() and ident.isascii()):
        raise NativeBuildError(f"FMU name {ident!r} must be a C identifier (letters, digits, _)")
    return ident


def _guid(*parts) -> str:
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, ":".join(["ssi-cosim", *parts]))) + "}"


def soil_nominals(variables, ports, state_nominals, motion, omega) -> None:
    """Set ``nominal`` on the soil FMU's inputs (motion scale ``motion`` per port, its rates
    times ``omega`` [rad/s] per derivative order) and states (``state_nominals``: nx + 2)."""
    nx = len(state_nominals) - 2
    scale = dict(zip(ports, motion))
    for v in variables:
        name = v["name"]
        if v["kind"] == "input":
            prefix, port = (name.split("_", 1) if "_" in name else ("", name))
            order = {"": 0, "v": 1, "a": 2, "j": 3}[prefix]
            v["nominal"] = scale[port] * omega ** order
        elif v["kind"] == "state":
            v["nominal"] = state_nominals[int(name[2:-1]) - 1]
        elif name in ("work", "work_memory"):
            v["nominal"] = state_nominals[nx + (name == "work_memory")]


def build_native_soil_fmu(model, dest, name: str | None = None, *,
                          default_step: float = DEFAULT_STEP, scales: dict | None = None) -> Path:
    """Write the native soil FMU of ``model`` (see module docstring).

    Parameters
    ----------
    model : soil_fmu.model.SoilModel
        Stable.
    dest : path
        The ``.fmu`` to write (its folder is created; written through a temporary file).
    name : str, optional
        modelIdentifier (a C identifier); default ``SoilImpedance_<model hash>``.
    default_step : float
        DefaultExperiment stepSize [s].
    scales : dict, optional
        ``{"q": {port: motion [m, rad]}, "omega": rad/s}``, the motion the soil will see
        (:func:`ssi_kernel.nominals.platform_scales` of the platform): the nominals of its
        states and inputs.  Default 1 mm (1 mrad) and 100 rad/s.

    Returns
    -------
    Path
    """
    from soil_fmu.band import band_description, model_band
    from ssi_kernel.contract import parse_model, physical_matrices
    from ssi_kernel.nominals import DEFAULT_MOTION, soil_state_nominals

    from .modelstructure import soil_dependencies

    data = parse_model(model.to_dict(), "model")
    ports, A, B, C, D0, D1 = physical_matrices(data)
    ident = _identifier(name, f"SoilImpedance_{model_hash(model)}")
    sources, libs = ENGINES["soil"]
    engine = compile_engine("soil")
    scales = scales or {}
    motion = np.array([float(scales.get("q", {}).get(p, DEFAULT_MOTION)) for p in ports])
    omega = float(scales.get("omega", DEFAULT_OMEGA))
    nominal = soil_state_nominals(A, B, D0, motion)
    guid = _guid(ident, model_hash(model), engine_version(sources), repr(nominal.tolist()))
    nx = A.shape[0]
    variables = soil_variables(ports, nx)
    soil_nominals(variables, ports, nominal, motion, omega)
    pattern = soil_dependencies(A, B, C, D0, D1)

    def deps(v, index):
        name = v["name"]
        if v["kind"] == "state_output":
            return [index[name]]
        if v["kind"] == "derivative":
            target = v["derivative"]
            key = (("der_" + target, 0) if target in ("work", "work_memory")
                   else ("der_x", int(target[2:-1]) - 1))
        else:
            group, port = name.split("_", 1)
            key = ("pf" if group.startswith("pf") else group, ports.index(port))
        p = pattern[key]
        return ([index[ports[j]] for j in p["q"]] + [index[f"v_{ports[j]}"] for j in p["v"]]
                + [index[f"x[{k + 1}]"] for k in p["x"]])

    band = model_band(model)
    md = model_description(
        variables, "SoilImpedance", ident, guid, [p.name for p in sources if p.suffix == ".c"],
        "Frequency-dependent soil impedance of a pile group as a rational model with internal "
        "states (Cazzani & Ruge 2013); exact stepping in co-simulation, its states for the "
        "importer's solver in model exchange; ports " + ", ".join(ports) + "; "
        + band_description(band), deps, default_step)
    return _write_fmu(dest, md, engines_for("soil", engine), ident,
                      {"model.dat": model_dat((A, B, C, D0, D1), guid, nominal, band),
                       "model.json": model.to_json()}, sources, libs)


def _is_six(ports) -> bool:
    """Whether ``ports`` are six-DOF ones (``ux .. rz``)."""
    return any(p in {PORT_OF_DOF[d] for d in DOF6_ORDER} for p in ports)


def platform_nominals(variables, ports, parameters: dict) -> None:
    """Set ``nominal`` on the platform FMU's states and inputs from the start values
    (:func:`ssi_kernel.nominals.platform_scales`; the C model computes the states' nominals
    with the same formula from its current parameters)."""
    from ssi_kernel.constants import PAPER_PLATFORM
    from ssi_kernel.nominals import platform_scales, top_speed
    from ssi_kernel.platform import Platform
    from ssi_kernel.rigid_platform import platform_from_parameters

    if _is_six(ports):
        platform = platform_from_parameters(parameters).scaled(1.0)
    else:
        platform = Platform(**{k: float(parameters.get(k, PAPER_PLATFORM[k][0]))
                               for k in PAPER_PLATFORM if k != "L"})
    sc = platform_scales(platform, top_speed(parameters), ports)
    omega = sc["omega"]
    for i, d in enumerate(ports):
        rate = {"": (sc["q"][i], 0), "v_": (sc["v"][i], 0), "f_": (sc["f"][i], 0),
                "df_": (sc["f"][i], 1), "pf0_": (sc["f"][i], 0), "pf1_": (sc["f"][i], 1),
                "pf2_": (sc["f"][i], 2)}
        for v in variables:
            for prefix, (base, order) in rate.items():
                if v["name"] == f"{prefix}{d}" and v["kind"] in ("input", "state_output"):
                    v["nominal"] = base * omega ** order


def build_native_rotor_fmu(ports, dest, parameters: dict | None = None,
                           name: str | None = None, *,
                           default_step: float = DEFAULT_STEP,
                           stable_step: float | None = None) -> Path:
    """Write the native rotor-platform FMU for the ports ``ports`` (w, u, phi; or six
    DOFs ux, uy, uz, rx, ry, rz).

    Parameters
    ----------
    ports : sequence of str
        The platform's ports, a subset of ``w, u, phi`` or of ``ux .. rz``.
    dest : path
        The ``.fmu`` to write.
    parameters : dict, optional
        Start values of the parameters (m_r, ..., h_f, profile, beta0, t_E, omega0, t_hold,
        max_substep; six DOFs :data:`ssi_kernel.rigid_platform.PLATFORM6_PARAMETERS` instead
        of m_r .. h_f); the scaling length ``L`` is ignored (the ports are physical).
    name : str, optional
        modelIdentifier; default ``RotorPlatform_<hash of the ports and start values>``.
    default_step : float
        DefaultExperiment stepSize [s].
    stable_step : float, optional
        The largest stable step [s] of plain (Jacobi) coupling with the soil FMU built
        beside it (:func:`cosim.stability.critical_step`): the FMU then refuses a step
        above it in plain coupling (``coupling = 0``) and warns once above
        ``default_step`` (docs/fmus.md).

    Returns
    -------
    Path
    """
    six = _is_six(ports)
    steps = ({"declared_step": default_step, "stable_step": stable_step}
             if stable_step is not None and stable_step >= default_step else None)
    order = [PORT_OF_DOF[d] for d in (DOF6_ORDER if six else DOF_ORDER)]
    ports = [p for p in order if p in ports]
    if not ports:
        raise NativeBuildError("the platform needs at least one port of w, u, phi (or of "
                               "ux .. rz)")
    par = {k: v for k, v in (parameters or {}).items() if k != "L"}
    digest = hashlib.sha256(repr((ports, sorted(par.items()), steps)).encode()).hexdigest()[:10]
    ident = _identifier(name, f"RotorPlatform_{digest}")
    sources, libs = ENGINES["platform"]
    engine = compile_engine("platform")
    guid = _guid(ident, digest, engine_version(sources))
    variables = platform_variables(ports, par)
    known = {v["name"] for v in variables}
    bad = sorted(set(par) - known)
    if bad:
        raise NativeBuildError(f"unknown platform parameters: {', '.join(bad)}")

    start = {v["name"]: v["start"] for v in variables if v["kind"] == "parameter"
             and "[" not in v["name"]}
    platform_nominals(variables, ports, start)

    def deps(v, index):
        states = [index[d] for d in ports] + [index[f"v_{d}"] for d in ports]
        if v["kind"] == "state_output":
            return [index[v["name"]]]
        if v["kind"] == "derivative":
            d = v["derivative"]
            if not d.startswith("v_"):
                return [index[f"v_{d}"]]  # der(q) = v
            # J der(v) = f_rotor - K_if q - (C_if + omega G1) v - f: planar, the vertical
            # decouples from the horizontal-rocking pair in J; six DOFs, J couples every
            # DOF in general (K_if, C_if are parameters: any pattern)
            if six:
                block = ports
            else:
                block = ["w"] if d == "v_w" else [p for p in ports if p != "w"]
            return states + [index[f"f_{p}"] for p in block]
        return []  # fr, pv, omega_r, psi depend on time and the past

    md = model_description(
        variables, "RotorPlatform", ident, guid, [p.name for p in sources if p.suffix == ".c"],
        ("Rigid rotor platform in six DOFs (a rigid foundation and an unbalanced rotor "
         "anywhere on it, gyroscopic terms; docs/theory.md) running up; exact stepping; "
         "ports ux, uy, uz [m], rx, ry, rz [rad]") if six else
        "Rigid rotor platform (Cazzani & Ruge 2013, eq. 19-25) with an unbalanced rotor "
        "running up; exact stepping; ports w, u [m], phi [rad]", deps, default_step)
    return _write_fmu(dest, md, engines_for("platform", engine), ident,
                      {"platform.dat": platform_dat(ports, start, guid, steps)}, sources, libs)
