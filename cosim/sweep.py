"""Parameter studies on Dask: the Cartesian product of varied parameters, one task a case.

A *case* is one run-up (monolithic or co-simulated) of the platform on the soil model,
with the base options of ``cosim simulate`` and the varied values.  Variable names are
those of the library: the planar platform's ``m_r, J_r, e_r, h_r, m_f, J_f, h_f`` (a
six-DOF model's platform: the platform file's numbers by their dotted keys,
:data:`ssi_kernel.rigid_platform.PLATFORM_FILE_KEYS`, e.g. ``rotor.position.x``,
``rotor.axis_angle``), the speed profile's ``beta0, t_e, t_end, omega0, t_hold``, and
``soil_stiffness``: a factor alpha on the soil's shear modulus with density and Poisson's
ratio kept, applied exactly to the fitted model
(:meth:`soil_fmu.model.SoilModel.scaled_stiffness`, no refit).  A six-DOF study's rows
carry the peaks of ``ux, uy, uz`` [m] and ``rx, ry, rz`` [rad].

:func:`run_sweep` sends the model to the workers once (``Client.scatter``, broadcast),
submits one task per case not yet finished, and appends each row to ``sweep.csv`` as it
completes, so a stopped study keeps its rows and a rerun with the same folder skips the
cases already done.  A folder belongs to one study: its definition (soil model digest,
base case, varied parameters and the values run, limits) is written beside the rows as
``study.json``; a resume with another soil, base case, set of varied parameters or limits
is refused, naming the difference (``fresh`` starts over), while new values of the same
parameters extend the study.  A failing
case writes its message in the ``status`` column; the
others go on.  Without a scheduler address a ``LocalCluster`` of single-threaded worker
processes runs on this machine.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ssi_kernel.constants import DOF_ORDER, PLATFORM_INPUTS
from ssi_kernel.errors import SSIError
from ssi_kernel.rigid_platform import DOFS as DOFS6
from ssi_kernel.rigid_platform import PLATFORM_FILE_KEYS

PLATFORM_PARAMS = PLATFORM_INPUTS
PROFILE_PARAMS = ("beta0", "t_e", "t_end", "omega0", "t_hold")
VARIABLES = PLATFORM_PARAMS + PROFILE_PARAMS + ("soil_stiffness",)
#: what a six-DOF study varies: the platform file's numbers, the profile, the soil
VARIABLES6 = tuple(PLATFORM_FILE_KEYS) + PROFILE_PARAMS + ("soil_stiffness",)

#: result columns of sweep.csv and their units
RESULT_UNITS = {
    **{f"peak_{d}": "m" for d in DOF_ORDER}, "peak_phi": "rad",
    **{f"omega_at_peak_{d}": "rad/s" for d in DOF_ORDER},
    **{f"peak_v_{d}": "m/s" for d in DOF_ORDER},
}
RESULT_COLUMNS = tuple(RESULT_UNITS)
#: a six-DOF study's result columns (physical rotations) and their units
RESULT_UNITS6 = {
    **{f"peak_{d}": "m" if d[0] == "u" else "rad" for d in DOFS6},
    **{f"omega_at_peak_{d}": "rad/s" for d in DOFS6},
    **{f"peak_v_{d}": "m/s" if d[0] == "u" else "rad/s" for d in DOFS6},
}


def result_units(six: bool) -> dict:
    """The result columns of sweep.csv and their units (planar or six DOFs)."""
    return RESULT_UNITS6 if six else RESULT_UNITS


class SweepError(SSIError, ValueError):
    """A malformed study (unknown parameter, bad values)."""


class SweepInterrupted(SSIError):
    """The study was stopped (Ctrl-C); the finished rows are in ``sweep.csv``."""


def parse_vary(spec: str) -> tuple[str, list[float]]:
    """``NAME=V1,V2,...`` or ``NAME=START:STOP:N`` (N values, linearly spaced).

    Returns
    -------
    name : str
    values : list of float
    """
    name, sep, rest = spec.partition("=")
    name = name.strip()
    if not sep or not rest.strip():
        raise SweepError(f"'{spec}': expected NAME=V1,V2,... or NAME=START:STOP:N")
    if name not in VARIABLES and name not in VARIABLES6:
        raise SweepError(f"'{name}' cannot be varied; choose one of {', '.join(VARIABLES)} "
                         "(a planar model), or of a six-DOF model's platform file "
                         f"{', '.join(PLATFORM_FILE_KEYS)}")
    try:
        if ":" in rest:
            a, b, n = rest.split(":")
            count = int(n)
            if count < 1:
                raise ValueError
            values = [float(f"{v:.12g}") for v in np.linspace(float(a), float(b), count)]
        else:
            values = [float(v) for v in rest.split(",")]
    except ValueError:
        raise SweepError(f"'{spec}': values must be numbers (START:STOP:N with N >= 1 an "
                         "integer)") from None
    if not all(math.isfinite(v) for v in values):
        raise SweepError(f"'{spec}': values must be finite")
    if len(set(values)) != len(values):
        raise SweepError(f"'{spec}': a value is given twice")
    return name, values


def check_variables(names, six: bool) -> None:
    """Refuse varied names that do not belong to the model's kind of platform.

    Raises
    ------
    SweepError
        A planar platform parameter on a six-DOF model, or a platform-file key on a
        planar one, with what to vary instead.
    """
    allowed = VARIABLES6 if six else VARIABLES
    bad = [n for n in names if n not in allowed]
    if bad and six:
        raise SweepError(f"{', '.join(bad)}: the soil model has six DOFs, and its platform "
                         "is the platform file's (--platform); vary its numbers by their "
                         f"keys: {', '.join(PLATFORM_FILE_KEYS)}")
    if bad:
        raise SweepError(f"{', '.join(bad)}: a key of the six-DOF platform file, and the soil "
                         "model is planar; vary the planar platform's "
                         f"{', '.join(PLATFORM_PARAMS)}")


def expand(varied: dict[str, list[float]]) -> list[dict]:
    """The Cartesian product of the varied values, the last name varying fastest."""
    names = list(varied)
    return [dict(zip(names, combo)) for combo in itertools.product(*varied.values())]


def case_key(case: dict, names) -> tuple:
    """The identity of a case in sweep.csv (its varied values, as written)."""
    return tuple(f"{float(case[n]):.12g}" for n in names)


# ---------------------------------------------------------------------------- one case
_FMU_CACHE: dict = {}  # per worker process: built FMUs, by model and DOFs


def run_case(model_dict: dict, base: dict, case: dict) -> dict:
    """Run one case; never raises (a failure is the row's ``status``).

    Parameters
    ----------
    model_dict : dict
        The soil model in the JSON contract.
    base : dict
        Base options: the platform and profile parameters, ``profile`` (kind), ``step``
        [s], ``mode`` (monolithic or cosim), ``algorithm``.
    case : dict
        The varied values.

    Returns
    -------
    dict
        The varied values, the :func:`result_units` columns (NaN for DOFs the model
        lacks) and ``status`` (``ok`` or the error message).
    """
    six = "platform_file" in base
    row = {**case, **{c: math.nan for c in result_units(six)}, "status": "ok"}
    try:
        row.update(_simulate(model_dict, {**base, **case}))
    except SSIError as exc:
        row["status"] = f"error: {exc}"
    except Exception as exc:  # a case must never stop the study
        row["status"] = f"error: {type(exc).__name__}: {exc}"
    return row


def _simulate(model_dict: dict, p: dict) -> dict:
    from soil_fmu.model import SoilModel
    from ssi_kernel.platform import Platform
    from ssi_kernel.rigid_platform import RigidPlatform, with_values
    from ssi_kernel.speed import profile_from_options

    from .monolithic import simulate_monolithic

    model = SoilModel.from_dict(model_dict)
    alpha = float(p.get("soil_stiffness", 1.0))
    if alpha != 1.0:
        model = model.scaled_stiffness(alpha)
    L = model.scaling_length
    if "platform_file" in p:  # six DOFs: the file's numbers, the varied ones put in
        data = with_values(p["platform_file"], {k: v for k, v in p.items()
                                                if k in PLATFORM_FILE_KEYS})
        platform = RigidPlatform.from_dict(data, "the platform of this case").scaled(L)
    else:
        platform = Platform(**{k: float(p[k]) for k in PLATFORM_PARAMS}, L=L)
    profile = profile_from_options(p["profile"], beta0=p["beta0"], t_e=p["t_e"],
                                   t_end=p["t_end"], omega0=p["omega0"], t_hold=p["t_hold"])
    step = float(p["step"])
    thin = step * max(1, round(0.1 / step))  # rows are not needed: peaks use every step
    if p.get("mode", "monolithic") == "monolithic":
        run = simulate_monolithic(model, platform, profile, step, output_step=thin)
    else:
        from .master import simulate_cosim

        soil, rotor = _fmus(model, platform, profile)
        run = simulate_cosim(soil, rotor, platform, profile, step, output_step=thin,
                             algorithm=p.get("algorithm", "ecp")).run
    out = {}
    for d in run.dofs:
        name, scale = (d, 1.0) if not d.endswith("L") or d == "phiL" else (d[:-1], 1.0 / L)
        out[f"peak_{name}"] = run.peaks[d] * scale
        out[f"omega_at_peak_{name}"] = float(profile.speed(run.peak_times[d]))
        out[f"peak_v_{name}"] = run.peak_velocities[d] * scale
    if "phiL" in run.dofs:
        out["peak_phi"] = run.peaks["phiL"] / L
    return out


def _fmus(model, platform, profile):
    """The soil and platform FMUs of this worker process for ``model`` (built once)."""
    import atexit
    import hashlib
    import json
    import shutil
    import tempfile

    from .fmubuild import build_rotor_fmu, build_soil_fmu
    from .master import platform_parameters

    key = hashlib.sha256(json.dumps(model.to_dict(), sort_keys=True).encode()).hexdigest()
    if key not in _FMU_CACHE:
        d = Path(tempfile.mkdtemp(prefix="sweep_fmus_"))
        atexit.register(shutil.rmtree, d, True)
        _FMU_CACHE[key] = (build_soil_fmu(model, d / "SoilImpedance.fmu"),
                           build_rotor_fmu(model.dofs, d / "RotorPlatform.fmu",
                                           platform_parameters(platform, profile)))
    return _FMU_CACHE[key]


# ---------------------------------------------------------------------------- the study
@dataclass
class SweepResult:
    """A finished (or partly finished) study.

    Attributes
    ----------
    csv : Path
        ``DIR/sweep.csv``.
    names : list of str
        The varied parameters.
    rows : list of dict
        Every row of the CSV (earlier runs included), values as floats.
    ran, skipped, failed : int
        Cases run now, skipped as already finished, and failed (of those run now).
    chart : Path or None
        ``DIR/sweep.png``.
    warnings : list of str
        Set by :func:`cosim.api.sweep`: cases whose rotor runs above the soil model's band.
    """

    csv: Path
    names: list
    rows: list = field(default_factory=list)
    ran: int = 0
    skipped: int = 0
    failed: int = 0
    chart: Path | None = None
    warnings: list = field(default_factory=list)


#: the translations a displacement or velocity limit applies to (planar, six DOFs)
LIMITED = ("w", "u", "ux", "uy", "uz")


def over_limit(row: dict, limits: dict) -> bool:
    """Whether a row exceeds ``limits`` (``displacement`` [m]: peak of a translation,
    w or u, six DOFs ux, uy or uz; ``velocity`` [m/s]: peak of its velocity)."""
    checks = (("displacement", tuple(f"peak_{d}" for d in LIMITED)),
              ("velocity", tuple(f"peak_v_{d}" for d in LIMITED)))
    for kind, cols in checks:
        lim = limits.get(kind)
        if lim is not None and any(float(row.get(c, math.nan)) > lim for c in cols):
            return True
    return False


def read_rows(path: Path) -> list[dict]:
    """The rows of an existing sweep.csv (comment lines skipped)."""
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    return list(csv.DictReader(lines))


def local_worker_config() -> dict:
    """Dask settings for the local cluster's workers.

    A case is a few hundred milliseconds of numpy on large temporary arrays.  Measured
    2026-12-16 (64 run-ups, ``bench/sweep_speed.py``), a worker with distributed's defaults
    ran them 1.5-2x slower than the same process without Dask: its statistical profiler
    (every 10 ms), the 20 ms event-loop tick and the 100 ms memory monitor interrupt the
    task, and ``MALLOC_TRIM_THRESHOLD_=65536`` (set for every worker by the nanny) turns
    off glibc's adaptive mmap threshold, so every large temporary array is mapped and
    zeroed anew.  These settings remove that; a user's own cluster keeps its own.
    """
    import dask

    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    return {"distributed.nanny.pre-spawn-environ": env,
            "distributed.worker.profile.enabled": False,
            "distributed.admin.tick.interval": "1s",
            "distributed.worker.memory.monitor-interval": "1s"}


#: the study definition beside sweep.csv
STUDY_FILE = "study.json"


def model_digest(model) -> str:
    """SHA-256 of the soil model's contract JSON (its matrices, DOFs, scaling length)."""
    import hashlib
    import json

    d = model.to_dict()
    core = {k: d[k] for k in ("dofs", "A", "B", "C", "D0", "D1", "scaling_length") if k in d}
    return hashlib.sha256(json.dumps(core, sort_keys=True).encode()).hexdigest()


def study_definition(model, base: dict, varied: dict, limits: dict, source: str) -> dict:
    """What makes a study: the soil model (its digest and where it came from), the base
    case (platform, profile, mode, step, algorithm), the varied values and the limits;
    written as ``DIR/study.json`` and compared on a resume (the values may grow)."""
    return {"format": "ssi-cosim sweep 1", "soil_sha256": model_digest(model),
            "soil": source, "base": {k: base[k] for k in sorted(base)},
            "varied": {k: list(v) for k, v in varied.items()},
            "limits": {k: limits.get(k) for k in ("displacement", "velocity")}}


def definition_differences(old: dict, new: dict) -> list[str]:
    """What differs between two study definitions, as phrases naming each difference."""
    out = []
    if old.get("soil_sha256") != new["soil_sha256"]:
        out.append(f"the soil model ({old.get('soil', '?')} there, {new['soil']} now)")
    ob, nb = old.get("base", {}), new["base"]
    for k in sorted(set(ob) | set(nb)):
        if ob.get(k) != nb.get(k):
            out.append(f"{k} ({ob.get(k)!r} there, {nb.get(k)!r} now)")
    if list(old.get("varied", {})) != list(new["varied"]):
        out.append(f"the varied parameters ({list(old.get('varied', {}))} there, "
                   f"{list(new['varied'])} now)")
    if old.get("limits") != new["limits"]:
        out.append(f"the limits ({old.get('limits')} there, {new['limits']} now)")
    return out


def run_sweep(model, base: dict, varied: dict, out_dir, *, scheduler: str | None = None,
              workers: int | None = None, limits: dict | None = None,
              progress: bool = False, fresh: bool = False,
              source: str = "the given model") -> SweepResult:
    """Run the study (module docstring).

    Parameters
    ----------
    model : SoilModel
    base : dict
        Base options, as for :func:`run_case`.
    varied : dict
        Name -> list of values (names from :data:`VARIABLES`).
    out_dir : path
        Folder of ``sweep.csv`` and ``sweep.png``; created if missing.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``); default: a
        ``LocalCluster``.
    workers : int, optional
        Worker processes of the local cluster (default: one per core).
    limits : dict, optional
        ``{"displacement": m, "velocity": m/s}``: cases above are marked.
    progress : bool
        Show a progress bar.
    fresh : bool
        Start over: the rows, chart and definition of an earlier study in ``out_dir``
        are deleted.
    source : str
        Where the soil model came from (a file or dataset name), for the definition.

    Returns
    -------
    SweepResult

    Raises
    ------
    SweepError
        A malformed study, or an ``out_dir`` that holds another study (another soil
        model, base case, grid or limits: named in the message) without ``fresh``.
    SweepInterrupted
        On Ctrl-C, after the pending cases were cancelled (the rows stay).
    """
    import dask
    from distributed import Client, LocalCluster, as_completed

    names = list(varied)
    if not names:
        raise SweepError("nothing to vary: give at least one NAME=VALUES")
    limits = limits or {}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "sweep.csv"
    study_path = out / STUDY_FILE
    definition = study_definition(model, base, varied, limits, source)
    if fresh:
        for p in (path, study_path, out / "sweep.png"):
            p.unlink(missing_ok=True)
    _check_study(path, study_path, definition)
    units = result_units("platform_file" in base)
    columns = ["case", *names, *units, "over_limit", "status"]
    old = read_rows(path)
    if old and list(old[0].keys()) != columns:
        raise SweepError(f"{path} belongs to a study with the columns {list(old[0].keys())}; "
                         "use another output folder, or --fresh to start over")
    _write_definition(study_path, definition)
    done = {case_key(r, names) for r in old if r["status"] == "ok"}
    cases = expand(varied)
    todo = [(i, c) for i, c in enumerate(cases) if case_key(c, names) not in done]
    result = SweepResult(path, names, skipped=len(cases) - len(todo))
    new_file = not path.exists()
    cluster = client = None
    bar = None
    try:
        with open(path, "a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=columns)
            if new_file:
                fh.write(f"# study: soil {source} (sha256 {definition['soil_sha256'][:12]}), "
                         + ", ".join(f"{k} = {v}" for k, v in definition["base"].items()
                                     if k != "platform_file")
                         + ("; the platform file's numbers" if "platform_file" in base
                            else "") + f"; the whole definition in {STUDY_FILE}\n")
                fh.write("# units: " + ", ".join(f"{c} [{u}]" for c, u in units.items())
                         + ("" if "platform_file" in base else "; peak_v_phiL is phi' L")
                         + "; over_limit: 1 above --limit-*, empty for a failed case\n")
                writer.writeheader()
                fh.flush()
            if todo:
                if scheduler:
                    client = Client(scheduler, timeout="20s")
                else:
                    with dask.config.set(local_worker_config()):
                        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1,
                                               threads_per_worker=1, processes=True,
                                               dashboard_address=None)
                    client = Client(cluster)
                model_f = client.scatter(model.to_dict(), broadcast=True)
                futures = [client.submit(run_case, model_f, base, c, pure=False,
                                         key=f"case-{i}-{os.getpid()}") for i, c in todo]
                index = {f.key: i for f, (i, _) in zip(futures, todo)}
                if progress:
                    from tqdm import tqdm

                    bar = tqdm(total=len(futures), desc="sweep", unit="case")
                try:
                    for fut in as_completed(futures):
                        row = fut.result()
                        row["case"] = index[fut.key]
                        row["over_limit"] = (int(over_limit(row, limits))
                                             if row["status"] == "ok" else "")
                        writer.writerow({c: row.get(c, "") for c in columns})
                        fh.flush()
                        result.ran += 1
                        result.failed += row["status"] != "ok"
                        if bar is not None:
                            bar.update(1)
                except KeyboardInterrupt:
                    client.cancel(futures)
                    raise SweepInterrupted(
                        f"stopped after {result.ran} of {len(todo)} cases; the finished rows "
                        f"are in {path}, and running the same study again skips them") from None
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    result.rows = read_rows(path)
    if any(r.get("status") == "ok" for r in result.rows):  # a chart of what ran
        from .sweepplot import plot_sweep

        result.chart = plot_sweep(result.rows, names, out / "sweep.png", limits,
                                  title=f"soil {source}, {base.get('mode', 'monolithic')}"
                                  f", step {base.get('step')} s")
    return result


def _write_definition(study_path: Path, definition: dict) -> None:
    """``study.json``: the definition, its grid the union of the values run so far (a
    study may grow: its cases are keyed by their values)."""
    from soil_fmu.files import write_text_atomic

    if study_path.exists():
        old = json.loads(study_path.read_text())
        definition = {**definition, "varied": {
            k: sorted(set(old.get("varied", {}).get(k, [])) | set(v))
            for k, v in definition["varied"].items()}}
    write_text_atomic(study_path, json.dumps(definition, indent=1) + "\n")


def _check_study(path: Path, study_path: Path, definition: dict) -> None:
    """Refuse a folder whose rows belong to another study (module docstring)."""
    if not path.exists():
        return
    if not study_path.exists():
        raise SweepError(f"{path} has no study definition ({STUDY_FILE}) beside it, so its "
                         "rows cannot be told to belong to this study; use another output "
                         "folder, or --fresh to start over")
    try:
        old = json.loads(study_path.read_text())
    except (OSError, ValueError) as exc:
        raise SweepError(f"{study_path} cannot be read ({exc}); use another output folder, "
                         "or --fresh to start over") from None
    diff = definition_differences(old, definition)
    if diff:
        raise SweepError(f"{path.parent} holds another study: it differs in "
                         + "; ".join(diff) + ". Use another output folder, or --fresh to "
                         "start over (its rows are deleted)")
