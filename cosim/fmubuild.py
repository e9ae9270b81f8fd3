"""Building the soil and rotor-platform FMUs with pythonfmu, and completing their XML.

Each FMU is a pythonfmu slave script (``soil_fmu/fmu_resources/soil_slave.py``,
``rotor_fmu/fmu_resources/rotor_slave.py``) plus the numpy-only kernel package
:mod:`ssi_kernel`, shipped whole and unmodified, and its data (the soil model JSON, the
platform's DOFs).  Two pythonfmu FMUs whose Python modules share a name clash in one
process (the second runs the first one's code), so the slave module and the kernel get
names derived from a hash of their sources: ``soilimpedance_<hash>`` and
``soilimpedance_<hash>_kernel``.  Equal names then mean equal code, and any number of soil
FMUs (different models: the model is read from each instance's own resources) and
platform FMUs run side by side.

pythonfmu writes a modelDescription.xml without units, without ``InitialUnknowns`` and
with outputs that depend on everything; :func:`complete_model_description` adds unit
definitions and units, the output dependencies (the soil's forces depend directly on its
inputs, the platform's outputs on none) and the initial unknowns, so that
``fmpy.validate_fmu`` reports no problem.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import rotor_fmu
import soil_fmu
import ssi_kernel
from soil_fmu.files import replacing
from soil_fmu.model import SoilModel
from ssi_kernel.constants import DOF6_ORDER, DOF_ORDER, PORT_OF_DOF
from ssi_kernel.errors import SSIError

from .units import BASE_UNITS, rotor_unit, soil_unit

KERNEL_DIR = Path(ssi_kernel.__file__).parent
ROTOR_DIR = Path(rotor_fmu.__file__).parent
SOIL_DIR = Path(soil_fmu.__file__).parent

class FMUBuildError(SSIError, RuntimeError):
    """Building or completing an FMU failed."""


# ---------------------------------------------------------------------------- build
def kernel_files() -> list[Path]:
    """The kernel package's source files, shipped whole in every Python FMU."""
    return sorted(KERNEL_DIR.glob("*.py"))


def _digest(paths: list[Path]) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:10]


def _build(template: Path, prefix: str, resources: dict[str, str], dest: Path,
           complete) -> Path:
    """Build one FMU; ``complete(xml_root)`` finishes its modelDescription.

    The slave script is copied as ``<prefix>_<hash>.py`` and the kernel package whole
    and unmodified beside it as ``<prefix>_<hash>_kernel`` (the slave imports it by its
    own module name), ``<hash>`` being a digest of all their sources.
    """
    from pythonfmu import FmuBuilder

    kernel = kernel_files()
    module = f"{prefix}_{_digest([template, *kernel])}"
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ssi_fmu_") as tmp:
        tmp = Path(tmp)
        src = tmp / "src"
        src.mkdir()
        script = src / f"{module}.py"
        shutil.copy2(template, script)
        pkg = src / f"{module}_kernel"
        pkg.mkdir()
        for p in kernel:
            shutil.copy2(p, pkg / p.name)
        extra = [pkg]
        for name, text in resources.items():
            (tmp / name).write_text(text)
            extra.append(tmp / name)
        out = tmp / "out"
        try:  # pythonfmu imports the script from its folder, where the kernel is
            with contextlib.redirect_stdout(io.StringIO()):
                built = FmuBuilder.build_FMU(script, dest=out, project_files=extra,
                                             canGetAndSetFMUstate=True,
                                             canSerializeFMUstate=True)
        except Exception as exc:  # pythonfmu raises plain exceptions
            raise FMUBuildError(f"pythonfmu could not build {dest.name}: {exc}") from exc
        finally:
            sys.path[:] = [p for p in sys.path if p != str(src)]  # pythonfmu added it
        _rewrite_model_description(Path(built), dest, complete)
    return dest


def _rewrite_model_description(src: Path, dest: Path, complete) -> None:
    with zipfile.ZipFile(src) as zin:
        items = {i.filename: zin.read(i.filename) for i in zin.infolist()}
    root = ET.fromstring(items["modelDescription.xml"])
    complete(root)
    ET.indent(root)
    items["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with replacing(dest) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for name, data in items.items():
            zout.writestr(name, data)


def complete_model_description(root: ET.Element, unit_of, depends_on) -> None:
    """Add units, unit definitions, output dependencies and initial unknowns.

    ``unit_of(name)`` gives a variable's unit (or None); ``depends_on(name, inputs)`` the
    names of the inputs an output depends on directly.
    """
    variables = root.find("ModelVariables")
    svs = list(variables)
    index = {sv.get("name"): k + 1 for k, sv in enumerate(svs)}  # 1-based
    used = set()
    for sv in svs:
        unit = unit_of(sv.get("name"))
        if unit is None and sv.find("Real") is not None:
            raise FMUBuildError(f"no unit for the FMU variable {sv.get('name')!r}")
        real = sv.find("Real")
        if unit is not None and real is not None:
            real.set("unit", unit)
            used.add(unit)
    # UnitDefinitions come before TypeDefinitions/LogCategories, right after CoSimulation
    old = root.find("UnitDefinitions")
    if old is not None:
        root.remove(old)
    units = ET.Element("UnitDefinitions")
    for name in sorted(used):
        u = ET.SubElement(units, "Unit", {"name": name})
        ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[name].items()})
    children = list(root)
    pos = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
    root.insert(pos, units)
    # model structure
    inputs = [sv.get("name") for sv in svs if sv.get("causality") == "input"]
    outputs = [sv.get("name") for sv in svs if sv.get("causality") == "output"]
    calculated = [sv.get("name") for sv in svs if sv.get("causality") == "calculatedParameter"]
    old = root.find("ModelStructure")
    if old is not None:
        root.remove(old)
    ms = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    for name in outputs:
        deps = [index[d] for d in depends_on(name, inputs)]
        ET.SubElement(outs, "Unknown", {"index": str(index[name]),
                                        "dependencies": " ".join(map(str, deps)),
                                        "dependenciesKind": " ".join("dependent" for _ in deps)})
    init = ET.SubElement(ms, "InitialUnknowns")
    for name in sorted(outputs + calculated, key=lambda n: index[n]):
        ET.SubElement(init, "Unknown", {"index": str(index[name])})


def _set_default_step(root: ET.Element, step: float | None) -> None:
    de = root.find("DefaultExperiment")
    if step and de is not None:
        de.set("stepSize", repr(float(step)))


BACKENDS = ("auto", "native", "python")


def resolve_backend(backend: str = "auto") -> tuple[str, str | None]:
    """``(backend, note)``: ``auto`` is ``native`` when a C compiler is found, else
    ``python`` with a one-line note for the user."""
    from .nativebuild import find_compiler

    if backend not in BACKENDS:
        raise FMUBuildError(f"unknown FMU backend {backend!r}; choose one of "
                            f"{', '.join(BACKENDS)}")
    if backend != "auto":
        if backend == "native" and find_compiler() is None:
            raise FMUBuildError("--backend native needs a C compiler (cc, gcc or clang on the "
                                "PATH, or CC); none was found. Install one, or use "
                                "--backend python")
        return backend, None
    if find_compiler() is not None:
        return "native", None
    return "python", ("note: no C compiler found (cc, gcc, clang or $CC): building Python "
                      "FMUs (pythonfmu; they need Python with numpy in the importing tool)")


def soil_scales(model: SoilModel, platform, profile) -> dict:
    """The motion the soil FMU of ``model`` will see on ``platform`` running ``profile``
    (:func:`ssi_kernel.nominals.platform_scales`), for the ``scales`` of
    :func:`build_soil_fmu`: ``{"q": {port: m or rad}, "omega": rad/s}``."""
    from ssi_kernel.nominals import platform_scales

    ports = [PORT_OF_DOF[d] for d in model.dofs]
    sc = platform_scales(platform, float(max(profile.omega)), ports)
    return {"q": dict(zip(ports, sc["q"].tolist())), "omega": sc["omega"]}


def build_soil_fmu(model: SoilModel, dest, backend: str = "auto", name: str | None = None,
                   default_step: float | None = None, scales: dict | None = None) -> Path:
    """Build the soil FMU of ``model``.

    Parameters
    ----------
    model : SoilModel
        Stable; it travels as ``resources/model.json`` (the contract; the native FMU also
        as ``model.dat`` in the physical ports).
    dest : path
        ``.../SoilImpedance.fmu``; its folder is created.
    backend : str
        ``native`` (C, :mod:`cosim.nativebuild`), ``python`` (pythonfmu) or ``auto``
        (native when a C compiler is found).
    name : str, optional
        modelIdentifier of a native FMU (default ``SoilImpedance_<model hash>``).
    default_step : float, optional
        DefaultExperiment stepSize [s] (default 1 ms).
    scales : dict, optional
        The motion behind the native FMU's nominals (:func:`soil_scales`).

    Returns
    -------
    Path
        ``dest``.
    """
    if not model.is_stable():
        raise FMUBuildError("the soil model is unstable; an FMU of it would diverge")
    backend, _ = resolve_backend(backend)
    if backend == "native":
        from .nativebuild import build_native_soil_fmu

        return build_native_soil_fmu(model, dest, name, scales=scales,
                                     **({} if default_step is None else
                                        {"default_step": default_step}))
    template = SOIL_DIR / "fmu_resources" / "soil_slave.py"
    ports = [PORT_OF_DOF[d] for d in model.dofs]

    from ssi_kernel.contract import parse_model, physical_matrices

    from .modelstructure import soil_dependencies

    pattern = soil_dependencies(*physical_matrices(parse_model(model.to_dict(), "model"))[1:])

    def inputs_of(name, inputs):  # co-simulation: the inputs an output depends on
        if name in ("work", "work_memory"):
            return []
        group, port = name.split("_", 1)
        p = pattern[("pf" if group.startswith("pf") else group, ports.index(port))]
        return [ports[j] for j in p["q"]] + [f"v_{ports[j]}" for j in p["v"]]

    def complete(root):
        complete_model_description(root, lambda nm: soil_unit(nm, ports), inputs_of)
        _set_default_step(root, default_step)

    return _build(template, "soilimpedance", {"model.json": model.to_json()},
                  Path(dest), complete)


def build_rotor_fmu(dofs, dest, parameters: dict | None = None, backend: str = "auto",
                    name: str | None = None, default_step: float | None = None,
                    stable_step: float | None = None) -> Path:
    """``dest`` (``.../RotorPlatform.fmu``) for the DOFs ``dofs`` (w, u, phiL or the ports
    w, u, phi; six DOFs ux .. rzL or ux .. rz); ``parameters`` override
    the start values (m_r, ..., h_f, profile, beta0, t_E, omega0, t_hold, max_substep; six
    DOFs :data:`ssi_kernel.rigid_platform.PLATFORM6_PARAMETERS` instead of m_r .. h_f;
    ``L`` is ignored: the ports are physical).
    ``backend``, ``name``, ``default_step`` as for :func:`build_soil_fmu`; ``stable_step``
    (native only; with ``default_step``): the largest stable step of plain coupling with
    the soil FMU built beside it, which the FMU then enforces (docs/fmus.md)."""
    six = any(d in dofs or PORT_OF_DOF[d] in dofs for d in DOF6_ORDER)
    order = DOF6_ORDER if six else DOF_ORDER
    ports = [PORT_OF_DOF[d] for d in order if d in dofs or PORT_OF_DOF[d] in dofs]
    if not ports:
        raise FMUBuildError("the platform needs at least one DOF of w, u, phi")
    par = {k: v for k, v in (parameters or {}).items() if k != "L"}
    backend, _ = resolve_backend(backend)
    if backend == "native":
        from .nativebuild import build_native_rotor_fmu

        return build_native_rotor_fmu(ports, dest, par, name,
                                      **({} if default_step is None else
                                         {"default_step": default_step,
                                          "stable_step": stable_step}))
    template = ROTOR_DIR / "fmu_resources" / "rotor_slave.py"
    cfg = {"dofs": ports, **par}

    def complete(root):
        complete_model_description(root, lambda nm: rotor_unit(nm, ports),
                                   lambda nm, inputs: [])
        _set_default_step(root, default_step)

    return _build(template, "rotorplatform", {"platform.json": json.dumps(cfg)},
                  Path(dest), complete)


def build_pair(model: SoilModel, platform, profile, folder, backend: str = "auto",
               default_step: float | None = None, name: str | None = None,
               stable_step: float | None = None):
    """Both FMUs of ``model`` on ``platform`` running ``profile`` and the SSP connecting
    them, in ``folder``: ``(SoilImpedance.fmu, RotorPlatform.fmu, system.ssp)`` paths.

    ``backend`` (``native``, ``python``; resolved by the caller), ``default_step`` (the
    step written into both FMUs and the SSP, or None) and ``name`` (the soil FMU's
    modelIdentifier, the platform's ``<name>_Platform``) as for :func:`build_soil_fmu`;
    ``stable_step`` (the largest stable step of plain coupling of the pair) goes into the
    native platform FMU, which refuses a plain step above it (:func:`build_rotor_fmu`);
    the soil FMU's nominals from the platform's motion (:func:`soil_scales`), the
    platform FMU's start values :func:`cosim.master.platform_parameters`."""
    from .master import platform_parameters
    from .ssp import write_ssp

    d = Path(folder)
    par = platform_parameters(platform, profile)
    soil = build_soil_fmu(model, d / "SoilImpedance.fmu", backend=backend, name=name,
                          default_step=default_step,
                          scales=soil_scales(model, platform, profile))
    rotor = build_rotor_fmu(model.dofs, d / "RotorPlatform.fmu", par, backend=backend,
                            name=f"{name}_Platform" if name else None,
                            default_step=default_step, stable_step=stable_step)
    ssp = write_ssp(d / "system.ssp", soil, rotor, model.dofs, par, profile.t_end,
                    step_size=default_step)
    return soil, rotor, ssp


def validate(path) -> list[str]:
    """Problems ``fmpy.validation.validate_fmu`` finds (empty list: valid).

    Its check of the variable names (fmpy's grammar of structured names: 1.4 s for the
    330 names of a planar pair) depends on the names alone, so a list of names that
    passed it once (a digest in the cache, :func:`cosim.nativebuild.cache_dir`, with
    fmpy's version) is not parsed again: the FMU then gets every other check of
    ``validate_fmu`` (the schema, the model structure, start values, causality and
    variability, units, the file paths)."""
    import fmpy
    from fmpy.model_description import ValidationError, read_model_description
    from fmpy.validation import validate_fmu

    from .nativebuild import cache_dir

    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        paths = [f.orig_filename for f in z.filelist]
    names = "\n".join(v.get("name", "") for v in root.iter("ScalarVariable"))
    key = hashlib.sha256(f"fmpy {fmpy.__version__}\n{names}".encode()).hexdigest()
    mark = cache_dir() / "validated-names" / key
    if not mark.exists():
        problems = list(validate_fmu(str(path)))
        if not problems:
            with contextlib.suppress(OSError):  # a read-only cache only costs time
                mark.parent.mkdir(parents=True, exist_ok=True)
                mark.touch()
        return problems
    problems = [f'The file path "{p}" contains a backslash.' for p in paths if "\\" in p]
    try:
        read_model_description(str(path), validate=True, validate_variable_names=False,
                               validate_model_structure=True)
    except ValidationError as exc:
        problems += list(exc.problems)
    except Exception as exc:  # as validate_fmu: anything that stops the reading
        problems.append(str(exc))
    return problems
