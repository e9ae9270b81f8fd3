"""The public Python API: everything the ``cosim`` commands do, as functions.

The commands are thin layers over these (argparse and printing only), so a script gets
the same checks, refusals and defaults as the command line::

    from cosim import api

    table = api.read_table("stratum")                  # a built-in table, or a CSV path
    fit = api.fit(table)                               # default vector fit, checked
    fmus = api.build_fmus(fit.model, "fmus")           # native FMUs + SSP, declared step
    sim = api.simulate(fit.model, mode="cosim")        # the paper's run-up, co-simulated
    print(sim.run.peaks)                               # {'w': m, 'u': m, 'phiL': m}

Units are SI throughout (m, rad, N, N m, s, rad/s); the soil model's DOFs are the paper's
``w, u, phiL`` (``phiL = L phi`` [m], the scaling length ``L`` of the model); the FMUs' ports
are physical (``w, u`` [m], ``phi`` [rad]).  Refusals raise :class:`Refused` (a subclass
of :class:`ssi_kernel.errors.SSIError`) with the problems named; ``force=True`` accepts
what can be accepted and returns the problems as warnings.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from soil_fmu import datasets
from soil_fmu.checks import check_matrix_table, check_table
from soil_fmu.matrix_table import MatrixTable, completed, read_impedance
from soil_fmu.model import SoilModel
from soil_fmu.tables import ImpedanceTable
from ssi_kernel.constants import DOF6_ORDER, PORT_OF_DOF, dof_family
from ssi_kernel.errors import SSIError
from ssi_kernel.platform import Platform
from ssi_kernel.speed import SpeedProfile, run_up

from .budget import check_fit, check_run, setup_seconds, step_seconds
from .grid import output_every, step_count
from .gyroscopic import varying_gyroscopic
from .master import ALGORITHMS, DEFAULT_ALGORITHM
from .phases import phase

__all__ = ["Refused", "Table", "read_table", "Fit", "fit", "model_problems", "FMUs",
           "build_fmus", "Simulation", "simulate", "reference", "modal", "stability",
           "sweep", "study", "load_model", "campbell"]


class Refused(SSIError, ValueError):
    """The checks refuse an input or a result; ``problems`` names each reason."""

    def __init__(self, message: str, problems=()):
        super().__init__(message)
        self.problems = list(problems)


# ---------------------------------------------------------------------------- tables
@dataclass
class Table:
    """An impedance table as read, with what converts it to SI.

    Attributes
    ----------
    table : ImpedanceTable or MatrixTable
        As given (planar, or six DOFs): dimensionless (``a0``, ``K / (Es d^n)``) or SI
        (``omega``, N/m ...).
    conversion : dict
        ``es`` [Pa], ``diameter`` [m], ``cs`` [m/s] (None where not needed or not known).
    source : str
        The CSV path or ``builtin:NAME``.
    dataset : soil_fmu.datasets.Dataset or None
        The built-in dataset, if it is one.
    checks : soil_fmu.checks.TableChecks
        Static limit, dissipation sign, symmetry (errors and warnings).
    warnings : list of str
        E.g. conversion parameters given for an SI table (ignored).
    """

    table: ImpedanceTable | MatrixTable
    conversion: dict
    source: str
    dataset: object = None
    checks: object = None
    warnings: list = field(default_factory=list)

    def si(self) -> ImpedanceTable | MatrixTable:
        """The table in SI units (``omega`` [rad/s], N/m, N, N m; six DOFs also N/rad,
        N m/m, N m/rad)."""
        if self.table.frequency_name == "omega":
            return self.table
        return self.table.to_si(self.conversion.get("es"), self.conversion.get("diameter"),
                                self.conversion.get("cs"))


def read_table(source, *, es: float | None = None, diameter: float | None = None,
               cs: float | None = None, symmetry: str = "none") -> Table:
    """Read an impedance table: a CSV path (the CSV contract, docs/contracts.md) or the
    name of a built-in dataset (``NAME`` or ``builtin:NAME``, see ``cosim datasets``).

    Parameters
    ----------
    source : str, path, ImpedanceTable or MatrixTable
        A planar table (columns zz, hh, hr, rh, rr) reads as an ``ImpedanceTable``, a
        six-DOF one (``<row>_<col>`` over ux, uy, uz, rx, ry, rz) as a
        :class:`soil_fmu.matrix_table.MatrixTable`.
    es, diameter, cs : float, optional
        Young's modulus of the soil [Pa], pile diameter [m], shear-wave velocity [m/s]: the
        conversion of a dimensionless table (``K / (Es d^n)`` against ``a0 = Omega d / cs``)
        to SI; a built-in dataset carries its own (given values override them).
    symmetry : {"none", "xz-yz"}
        Complete a six-DOF table of a quarter-turn symmetric group from its x-z entries
        and torsion (:func:`fit`).

    Returns
    -------
    Table
    """
    if isinstance(source, Table):
        return source
    ds = None
    if isinstance(source, (ImpedanceTable, MatrixTable)):
        table, name = source, "the given table"
    else:
        spec = str(source)
        name = spec
        if Path(spec).exists() or spec.endswith(".csv"):
            table = read_impedance(spec, symmetry=symmetry)
        else:
            ds = datasets.get(spec[len("builtin:"):] if spec.startswith("builtin:") else spec)
            table, name = ds.load(), f"builtin:{ds.name}"
    conv = {"es": es, "diameter": diameter, "cs": cs}
    warnings = []
    given = [f"`{k}`" for k, v in conv.items() if v is not None]
    if table.frequency_name == "omega" and given:
        warnings.append(f"{', '.join(given)} ignored: {name} is in SI units (frequency "
                        "column omega); they convert dimensionless (a0) tables only")
    if ds is not None:
        conv = {k: (v if v is not None else ds.conversion[k]) for k, v in conv.items()}
    if symmetry != "none" and (ds is not None or not isinstance(source, (str, Path))):
        table = completed(table, symmetry)  # a CSV was completed as it was read
    checks = (check_matrix_table(table) if isinstance(table, MatrixTable) else
              check_table(table))
    return Table(table, conv, name, ds, checks, warnings)


# ---------------------------------------------------------------------------- fit
@dataclass
class Fit:
    """A checked fit: ``result`` (soil_fmu.fitting.FitResult), the table, and the
    problems accepted with ``force`` (empty otherwise) as ``warnings``."""

    result: object
    table: Table
    warnings: list

    @property
    def model(self) -> SoilModel:
        return self.result.model

    def report(self) -> str:
        """The fit report (soil_fmu.fitreport): errors per entry, K(0), D1, passivity,
        the response check."""
        from soil_fmu.fitreport import format_report

        return format_report(self.result)

    def save(self, path) -> Path:
        """Write the model JSON (through a temporary file)."""
        self.model.to_json(path)
        return Path(path)


def model_problems(result, max_error: float = 0.15, allow_unstable: bool = False) -> list[str]:
    """What makes a fitted model unfit to be written: non-finite numbers, instability
    (unless allowed), non-passivity (the Hamiltonian gate with its margin), a worst RMS
    local relative error (``|dK| / sqrt(|K_ii| |K_jj|)`` over the frequencies) above
    ``max_error``.

    Parameters
    ----------
    result : soil_fmu.fitting.FitResult
    max_error : float
        Largest accepted worst-entry RMS local relative error (0.15 = 15 %).
    allow_unstable : bool

    Returns
    -------
    list of str
        Empty: the model may be written.
    """
    from soil_fmu.passivity import passivity_problem

    m = result.model
    if not all(np.all(np.isfinite(a)) for a in (m.A, m.B, m.C, m.D0, m.D1)):
        return ["non-finite numbers in the model (check the table for extreme values)"]
    bad = [f"{'/'.join(b.dofs)} {k}" for b in result.blocks for k, e in b.errors.items()
           if not np.isfinite(e["rel_rms"])]
    if bad:
        return [f"non-finite fit error for {', '.join(bad)} (check the table for extreme "
                "values)"]
    out = []
    if not m.is_stable():
        if not allow_unstable:
            out.append(f"unstable (max Re pole {m.max_real_pole():.4g} 1/s)")
    else:
        problem = passivity_problem(m)
        if problem:
            out.append(f"not passive: {problem}")
    worst = max(((e["local_rms"], f"{'/'.join(b.dofs)} {k}") for b in result.blocks
                 for k, e in b.errors.items() if np.isfinite(e["local_rms"])), default=(0, ""))
    if worst[0] > max_error:
        out.append(f"worst RMS local relative error {worst[0]:.1%} ({worst[1]}) above "
                   f"`max_error` {max_error:.0%}")
    return out


def _orders(order, order_vertical, order_horizontal, method, ds):
    if order is None and method == "vf":
        order = "auto"
    elif order is None:
        order = dict(ds.paper_order) if ds is not None and ds.paper_order else 7
    order = dict(order) if isinstance(order, dict) else {"w": order, "u": order,
                                                          "phiL": order}
    if order_vertical is not None:
        order["w"] = order_vertical
    if order_horizontal is not None:
        order["u"] = order["phiL"] = order_horizontal
    order.setdefault("phiL", order.get("u", 7))
    for k, v in order.items():
        if not (v == "auto" or (isinstance(v, (int, np.integer)) and v >= 0)):
            raise SSIError(f"`order` of {k} = {v!r} must be a non-negative integer or 'auto'")
    return order


def fit(source, *, method: str = "vf", order=None, order_vertical=None, order_horizontal=None,
        tolerance: float = 0.005, response_tolerance: float = 0.01, max_order: int = 20,
        scaling_length: float = 5.0, es: float | None = None, diameter: float | None = None,
        cs: float | None = None, hysteretic_damping: float = 0.0, symmetrize: bool = True,
        deflate: bool = True, refit: bool = False, enforce_passivity: bool = True,
        weighting: str = "relative", free_limits: bool = False,
        keep_damping_from: float | None = None,
        operating_speed: float = 180.0, platform: Platform | None = None,
        max_error: float = 0.15, force: bool = False, allow_unstable: bool = False,
        allow_large: bool = False, progress: bool = False, symmetry: str = "none") -> Fit:
    """Fit a stable (vf: passive) rational soil model to an impedance table, checked as
    ``cosim fit`` checks it (docs/fitting.md).

    The model is ``x' = A x + B q``, ``f = D0 q + D1 q' + C x`` in selectively scaled SI
    units (``phiL = L phi``, ``f_phiL = M / L``), i.e. ``K(s) = D0 + s D1 + C (sI - A)^-1 B``.

    Parameters
    ----------
    source : str, path, ImpedanceTable or Table
        The table (:func:`read_table`).
    method : {"vf", "pade"}
        Vector fitting (stable by construction, passivity enforced; the default) or the
        paper's ``Q^-1 P`` least squares with deflation (not passive in general).
    order, order_vertical, order_horizontal : int or "auto", optional
        Denominator degree per block (``auto`` for vf by default: the smallest passive
        order reaching ``tolerance``; pade: the paper's orders for its cases, else 7).
    tolerance : float
        ``order="auto"``: the worst entry's error to reach (0.005 = 0.5 %).
    response_tolerance : float
        ``weighting="response"``: the largest deviation of the steady response peaks.
    max_order : int
        ``order="auto"``: the highest order tried.
    scaling_length : float
        ``L`` [m] of the selective scaling (eq. 10).
    es, diameter, cs : float, optional
        Conversion of a dimensionless table (:func:`read_table`).
    hysteretic_damping : float
        Extra material damping as a loss factor ``eta``: ``Es* = Es (1 + i eta)`` (the
        paper's zeta; ``2 zeta`` in terms of the damping ratio ``zeta`` of the generators,
        :func:`soil_fmu.cones.cone_table`, whose tables are ``K (1 + 2 i zeta)``).
    symmetrize, deflate, refit, enforce_passivity : bool
        Mean of hr and rh; pade: shift unstable modes, refit C, D0, D1 after; vf: enforce
        passivity (else only check it).
    weighting : {"relative", "response", "uniform"}
        vf weights: local relative (default), the platform's response sensitivity, or
        per-entry RMS.
    free_limits : bool
        vf: fit K(0) and D1 freely instead of keeping them from the table.
    keep_damping_from : float, optional
        [Hz]: hold the table's loss factor from this frequency to its top row by
        relaxation terms (:mod:`soil_fmu.relaxation`); ``Re K`` then drifts as causality
        demands (the table's at this frequency, ``K(0)`` the causal model's).  Default:
        ``K(0)`` kept, the damping given up below the frequency the report names.
    operating_speed : float
        The rotor's top speed [rad/s] for the response check.
    platform : Platform or RigidPlatform, optional
        The platform of the response check and weighting (default: the paper's); for a
        six-DOF table a :class:`ssi_kernel.rigid_platform.RigidPlatform` (default:
        :func:`ssi_kernel.rigid_platform.check_platform`, the paper's with its rotor off
        the centre and its axis turned, so that every DOF responds).
    max_error : float
        Refuse a model whose worst RMS local relative error exceeds this.
    force : bool
        Accept a table failing its checks and a model with problems (not a non-finite one);
        the problems are returned as ``warnings``.
    allow_unstable : bool
        Accept an unstable model.
    allow_large : bool
        Fit even if the estimated time is above an hour.
    progress : bool
        Progress bars on stderr.
    symmetry : {"none", "xz-yz"}
        A six-DOF table of a quarter-turn symmetric group that gives the x-z entries and
        torsion only: complete it (``uy_uy = ux_ux``, ``rx_rx = ry_ry``, ``rx_uy =
        -ry_ux``, ``uy_rx = -ux_ry``).

    Returns
    -------
    Fit

    Raises
    ------
    Refused
        The table fails its checks, or the model has problems (:func:`model_problems`).
    """
    import warnings as _w

    from soil_fmu.fitting import FitOptions, fit_table

    t = read_table(source, es=es, diameter=diameter, cs=cs, symmetry=symmetry)
    if not (0 < tolerance < 1 and 0 < response_tolerance < 1) or max_order < 1:
        raise SSIError(f"`tolerance` {tolerance!r} and `response_tolerance` "
                       f"{response_tolerance!r} must be in (0, 1) and `max_order` "
                       f"{max_order!r} at least 1")
    if not operating_speed > 0:
        raise SSIError(f"`operating_speed` {operating_speed!r} must be positive")
    if not max_error > 0:
        raise SSIError(f"`max_error` {max_error!r} must be positive")
    if keep_damping_from is not None:
        top = float(np.max(t.si().frequency)) / (2 * np.pi)
        if not (method == "vf" and 0 < keep_damping_from < top):
            raise SSIError(f"`keep_damping_from` {keep_damping_from!r} Hz must be positive "
                           f"and below the table's top row ({top:.4g} Hz), with method vf")
    orders = _orders(order, order_vertical, order_horizontal, method, t.dataset)
    fixed = [v for v in orders.values() if v != "auto"]
    check_fit(len(t.table), max(fixed + ([max_order] if "auto" in orders.values() else [])
                                or [1]), 2, allow=allow_large)
    warnings = list(t.warnings)
    if t.checks.errors:
        msg = (f"the table fails its checks ({'; '.join(t.checks.errors)}): no passive "
               "model can follow it there. Correct the table (units, sign convention "
               "exp(i Omega t): Im K > 0 is dissipation), or `force` to fit it anyway")
        if not force:
            raise Refused("model not written: " + msg, t.checks.errors)
        warnings.append(msg)
    opts = FitOptions(method=method, order=orders, scaling_length=scaling_length,
                      tolerance=tolerance, max_order=max_order,
                      response_tolerance=response_tolerance, progress=progress,
                      weighting=weighting, limits=not free_limits,
                      keep_damping_from=keep_damping_from,
                      operating_speed=operating_speed,
                      platform=platform or Platform(L=scaling_length),
                      symmetrize=symmetrize, deflate=deflate,
                      enforce_passivity=enforce_passivity, allow_unstable=allow_unstable,
                      refit_after_deflation=refit)
    with np.errstate(all="ignore"), _w.catch_warnings():
        _w.simplefilter("ignore", RuntimeWarning)  # non-finite results are refused below
        result = fit_table(t.table, opts, hysteretic_damping=hysteretic_damping,
                           **t.conversion)
    result.model.metadata["checks"] = {"errors": t.checks.errors,
                                       "warnings": t.checks.warnings}
    problems = model_problems(result, max_error, allow_unstable)
    if problems and (not force or problems[0].startswith("non-finite")):
        raise Refused(f"model not written: {'; '.join(problems)}. Try `method=vf`, another "
                      "`order`, or check the table; `force` writes it anyway", problems)
    return Fit(result, t, warnings + problems)


# ---------------------------------------------------------------------------- cases
def load_model(model, *, allow_unstable: bool = False) -> SoilModel:
    """A soil model: a :class:`SoilModel`, a :class:`Fit`, or the path of a model JSON."""
    if isinstance(model, Fit):
        return model.model
    if isinstance(model, SoilModel):
        if not allow_unstable and not model.is_stable():
            raise Refused("the soil model is unstable (max Re pole "
                          f"{model.max_real_pole():.4g} 1/s)")
        return model
    return SoilModel.from_json(model, allow_unstable=allow_unstable)


def _case(model, platform, profile, allow_unstable=False):
    """The model, the platform on its DOFs and the profile of a run.

    A planar model takes a planar :class:`Platform` (default the paper's); a six-DOF
    model a :class:`~ssi_kernel.rigid_platform.RigidPlatform`
    (default :meth:`~ssi_kernel.rigid_platform.RigidPlatform.paper`), returned scaled by
    the model's L; either platform's L is the model's."""
    from ssi_kernel.rigid_platform import RigidPlatform

    m = load_model(model, allow_unstable=allow_unstable)
    six = m.dofs[0] in DOF6_ORDER
    if six:
        if isinstance(platform, Platform) and platform != Platform(L=platform.L):
            raise SSIError("the soil model has six DOFs and the platform given is planar "
                           "(the flags --m-r ... --h-f); describe the six-DOF platform in a "
                           "platform file (--platform FILE.json, docs/contracts.md)")
        rigid = platform if isinstance(platform, RigidPlatform) else RigidPlatform.paper()
        return m, rigid.scaled(m.scaling_length), profile or run_up()
    if isinstance(platform, RigidPlatform):
        raise SSIError("a platform file describes a six-DOF platform and the soil model is "
                       f"planar ({', '.join(m.dofs)}): give the planar platform's flags "
                       "(--m-r ... --h-f), or fit a six-DOF table for the platform file")
    pl = platform or Platform()
    if pl.L != m.scaling_length:  # the platform's scaled rocking is the model's
        pl = dataclasses.replace(pl, L=m.scaling_length)
    return m, pl, profile or run_up()


def passivity_warnings(model, source: str = "the soil model") -> list[str]:
    """A warning for a soil model that is not passive (it can create energy)."""
    from soil_fmu.passivity import passivity_problem

    problem = passivity_problem(model)
    if not problem:
        return []
    return [f"the soil model {source} is NOT passive ({problem}): it can create energy, "
            "and the results may be wrong; refit it with `method=vf`"]


#: what a DOF the soil model lacks is called, and the table entry it would come from
_MISSING = {"w": ("vertical motion (w)", "zz"), "u": ("horizontal motion (u)", "hh"),
            "phiL": ("rocking (phi)", "rr"), "ux": ("sway along x (ux)", "ux_ux"),
            "uy": ("sway along y (uy)", "uy_uy"), "uz": ("vertical motion (uz)", "uz_uz"),
            "rxL": ("rocking about x (rx)", "rx_rx"), "ryL": ("rocking about y (ry)", "ry_ry"),
            "rzL": ("torsion (rz)", "rz_rz")}


def locked_dof_warnings(model, source: str = "the soil model") -> list[str]:
    """One line naming the platform's DOFs that the soil model lacks (a table without
    ``rr``, say): the platform is held in them (they are locked), so the rotor's force
    or moment on them is not applied."""
    m = load_model(model, allow_unstable=True)
    family = dof_family(m.dofs) or ()
    missing = [d for d in family if d not in m.dofs]
    if not missing:
        return []
    what = ", ".join(f"{_MISSING[d][0]} locked: the table had no {_MISSING[d][1]}"
                     for d in missing)
    return [f"{what} ({source} has the DOFs {', '.join(m.dofs)}): the platform is held "
            "in the missing ones and the rotor's load on them is not applied; give the "
            "table those entries to free them"]


def band_warnings(model, speed: float, what: str = "the rotor",
                  source: str = "the soil model") -> list[str]:
    """A one-line warning when ``speed`` [rad/s] lies above the band the model was fitted
    on (:func:`soil_fmu.band.band_warning`), else none."""
    from soil_fmu.band import band_warning

    line = band_warning(load_model(model, allow_unstable=True), float(speed), what, source)
    return [line] if line else []


def modal_band_warnings(model, tables, source: str = "the soil model") -> list[str]:
    """A warning naming the platform's modes (a platform DOF among the significant
    components of the eigenvector) whose frequency lies above the model's band: their
    frequency and damping come from the model's extrapolation (:mod:`soil_fmu.band`)."""
    from soil_fmu.band import EXTRAPOLATION_RULE, model_band

    band = model_band(load_model(model, allow_unstable=True))
    if band is None:
        return []
    out = []
    for t in tables:
        n_platform = 2 * len(t.dofs)
        high = [r for r in t.rows if r.beta > band[1] * (1 + 1e-9)
                and any(i <= n_platform for i in r.significant)]
        if high:
            out.append(f"{t.name}: mode(s) " + ", ".join(
                f"{r.index} ({r.beta:.4g} rad/s)" for r in high)
                + f" above the band of {source} ({band[0]:.4g}-{band[1]:.4g} rad/s, the "
                f"table's rows): {EXTRAPOLATION_RULE}")
    return out


# ---------------------------------------------------------------------------- FMUs
@dataclass
class FMUs:
    """The FMUs and the SSP of :func:`build_fmus`.

    Attributes
    ----------
    soil, rotor, ssp : Path
        ``SoilImpedance.fmu``, ``RotorPlatform.fmu``, ``system.ssp`` (a six-DOF model:
        the soil FMU only, ``rotor`` and ``ssp`` None).
    backend : str
        ``native`` or ``python``.
    declared : cosim.accuracy.DeclaredStep or None
        The step written into both FMUs and the SSP (peaks within 1 %) and the stable step.
    critical_step : float or None
        The plain importers' stability limit [s].
    problems : dict
        ``fmpy.validate_fmu``'s problems per FMU path (empty lists: valid).
    notes : list of str
        E.g. the fallback to Python FMUs without a C compiler.
    """

    soil: Path
    rotor: Path | None
    ssp: Path | None
    backend: str
    declared: object
    critical_step: float | None
    problems: dict
    notes: list


def build_fmus(model, out_dir, *, platform: Platform | None = None,
               profile: SpeedProfile | None = None, backend: str = "auto",
               name: str | None = None) -> FMUs:
    """Build the soil FMU, the rotor-platform FMU and the SSP, as ``cosim build-fmus``.

    Parameters
    ----------
    model : SoilModel, Fit or path
        The soil model.
    out_dir : path
        Folder of ``SoilImpedance.fmu``, ``RotorPlatform.fmu``, ``system.ssp``.
    platform : Platform or RigidPlatform, optional
        The platform (its data become the platform FMU's start values; default: the
        paper's); a six-DOF model takes a
        :class:`~ssi_kernel.rigid_platform.RigidPlatform`.
    profile : SpeedProfile, optional
        The speed profile (run-up, coast-down or constant; default: the paper's run-up).
    backend : {"auto", "native", "python"}
    name : str, optional
        modelIdentifier of the native soil FMU (the platform gets ``NAME_Platform``).

    Returns
    -------
    FMUs
    """
    from .accuracy import accurate_step
    from .fmubuild import build_pair, validate
    from .stability import critical_step

    if name is not None and not (name.isidentifier() and name.isascii()):
        raise SSIError(f"`name` {name!r} must be a C identifier (letters, digits, _)")
    m = load_model(model)
    six = m.dofs[0] in DOF6_ORDER
    m, pl, prof = _case(m, platform, profile)
    backend, note = _backend(backend, name)
    notes = [note] if note else []
    with phase("the plain importers' stable step"):
        h_c = critical_step(m, pl, "jacobi-importer")
    spinning = getattr(pl, "gyroscopic_inertia", 0.0) > 0
    with phase("accuracy analysis (the declared step)"):
        declared = None if spinning else accurate_step(m, pl, prof)
    h = (declared.h or None) if declared is not None else None
    with phase(f"{backend} FMUs and the SSP"):
        soil, rotor, ssp = build_pair(m, pl, prof, out_dir, backend, h, name,
                                      stable_step=h_c if h_c and np.isfinite(h_c) else None)
    if six:
        notes.append(f"six-DOF model ({', '.join(m.dofs)}): both FMUs' ports are "
                     + ", ".join(PORT_OF_DOF[d] for d in m.dofs) + " [m, rad] with their "
                     "forces and moments [N, N m]")
    if spinning:
        notes.append("the rotor spins with J_p > 0: no declared step was computed (the "
                     "accuracy analysis sweeps the speed, and the gyroscopic terms change "
                     "with it); choose the step with `cosim simulate --mode cosim` against "
                     "the monolithic run")
    with phase("fmpy validation"):
        problems = {p: validate(p) for p in (soil, rotor)}
    return FMUs(soil, rotor, ssp, backend, declared, h_c, problems, notes)


def _backend(backend: str, name: str | None):
    from .fmubuild import resolve_backend

    backend, note = resolve_backend(backend)
    if name is not None and backend == "python":
        raise SSIError("`name` sets the modelIdentifier of the native FMUs; a Python FMU's "
                       "is the name of its module (soilimpedance_<hash of its code>; the "
                       "model travels in its resources, so any number of them coexist): "
                       "leave out the name, or build native FMUs")
    return backend, note


# ---------------------------------------------------------------------------- runs
@dataclass
class Simulation:
    """A run-up's results.

    Attributes
    ----------
    run : cosim.monolithic.RunResult
        Histories (``t`` [s], ``q`` [m] per DOF, ...), ``peaks`` [m] and ``peak_times``
        [s] per DOF (over every step).
    definition : dict
        What was run: mode, algorithm, step, output step, profile, platform, model source.
    warnings : list of str
    cosim : cosim.master.CosimResult or None
        Co-simulation only: wall time, interface energy residual [J], rotor work [J].
    output : Path or None
        The results CSV, if one was written.
    """

    run: object
    definition: dict
    warnings: list
    cosim: object = None
    output: Path | None = None

    @property
    def peaks(self) -> dict:
        return self.run.peaks


def check_fmu_model(soil_fmu_path, model, source: str = "the given model") -> None:
    """Refuse a soil FMU whose model (its ``resources/model.json``) is not ``model``."""
    from .sweep import model_digest

    soil_fmu_path = Path(soil_fmu_path)
    if not soil_fmu_path.exists():
        raise SSIError(f"`fmus`: {soil_fmu_path} not found (build it with cosim build-fmus)")
    try:
        with zipfile.ZipFile(soil_fmu_path) as z:
            inside = SoilModel.from_dict(json.loads(z.read("resources/model.json")))
    except (KeyError, ValueError, zipfile.BadZipFile, OSError) as exc:
        raise SSIError(f"`fmus`: {soil_fmu_path} carries no readable model "
                       f"(resources/model.json: {exc})") from None
    if model_digest(inside) != model_digest(model):
        raise SSIError(f"`fmus`: {soil_fmu_path} holds another soil model than `soil` "
                       f"{source} (source of the FMU's: {inside.metadata.get('source', '?')});"
                       " rebuild the FMUs with cosim build-fmus, or leave out `fmus`")


def estimate_run(step: float, t_end: float, mode: str = "monolithic", backend: str = "auto",
                 output_step: float | None = None, model: SoilModel | None = None,
                 platform=None, profile: SpeedProfile | None = None) -> dict:
    """The estimated cost of a run (cosim.budget): ``steps``, ``seconds`` (wall time on
    these machines) and ``bytes`` of rows; invalid steps are refused.  With ``model``
    the step's cost is that model's size, with ``platform`` and ``profile`` (a spinning
    rotor in a run-up) the gyroscopic recursion's; else the paper's planar model's."""
    output_step = default_output_step(step) if output_step is None else output_step
    nsteps = step_count(step, t_end)
    output_every(output_step, step)
    kind = "monolithic" if mode == "monolithic" else ("python" if backend == "python"
                                                      else "native")
    per_step, setup = _run_costs(kind, model, platform, profile)
    est = check_run("this run", nsteps, kind, rows=t_end / output_step, allow=True,
                    per_step=per_step, setup=setup)
    return {"steps": nsteps, **est}


def _run_costs(kind: str, model, platform, profile) -> tuple[float, float]:
    """:func:`cosim.budget.step_seconds` and :func:`cosim.budget.setup_seconds` of this
    model (None: the paper's), spinning when the platform's rotor spins through a
    changing speed."""
    if model is None:
        return step_seconds(kind), 0.0
    spinning = profile is not None and varying_gyroscopic(profile, platform)
    return (step_seconds(kind, model.n_dofs, model.n_states, spinning),
            setup_seconds(kind, model.n_dofs, model.n_states, spinning))


def default_output_step(step: float) -> float:
    """The step, but no less than 1 ms (a 250 s run at 0.1 ms would be 2.5 M rows)."""
    return step * max(1, round(1e-3 / step)) if step > 0 else step


def simulate(model, *, platform: Platform | None = None, profile: SpeedProfile | None = None,
             mode: str = "monolithic", step: float = 1e-3, output_step: float | None = None,
             algorithm: str = DEFAULT_ALGORITHM, fmus=None, backend: str = "auto",
             output=None, deflate_coupled: bool = False, allow_unstable_soil: bool = False,
             allow_large: bool = False, progress: bool = False,
             source: str | None = None, trace_fmi=None) -> Simulation:
    """Run-up of the rigid rotor platform on the soil model, as ``cosim simulate``.

    ``mode="monolithic"`` integrates the coupled linear system exactly (modal or Schur
    recursion with the rotor force's Hermite representation, :mod:`cosim.discrete`);
    ``mode="cosim"`` couples the soil FMU and the platform FMU with ``algorithm`` (the
    default ``ecp``: energy-conserving projection, stable at any step, 1e-6 at 1 ms).

    Parameters
    ----------
    model : SoilModel, Fit or path
    platform : Platform, optional
        Default: the paper's (its ``L`` is the model's).
    profile : SpeedProfile, optional
        Default: the paper's run-up (1 rad/s^2 to 180 rad/s, 250 s).
    mode : {"monolithic", "cosim"}
    step : float
        Step [s]; it must divide the run.
    output_step : float, optional
        Rows every ``output_step`` [s], a multiple of the step (default
        :func:`default_output_step`); peaks are over every step.
    algorithm : str
        Co-simulation algorithm (``cosim.master.ALGORITHMS``).
    fmus : path, optional
        Co-simulation: a folder with ``SoilImpedance.fmu`` and ``RotorPlatform.fmu`` of this
        model (checked); default: built into a temporary folder.
    backend : {"auto", "native", "python"}
        The FMUs built when ``fmus`` is not given.
    output : path, optional
        Write the results CSV there (through ``RESULT.partial.csv``; kept on an error).
    deflate_coupled : bool
        Monolithic: shift unstable coupled eigenvalues instead of refusing.
    allow_unstable_soil, allow_large : bool
        Accept an unstable soil model; a run estimated above an hour or 5 GB of rows.
    progress : bool
        Progress bar on stderr.
    source : str, optional
        How the warnings name the model (default: its path, or "the soil model").
    trace_fmi : path, optional
        Co-simulation: write every FMI call of both FMUs there, one line each (function,
        arguments, status; :class:`cosim.fmi.Trace`) — for a host that misbehaves, to
        compare with.  The loop then goes through fmpy's wrappers (slower).

    Returns
    -------
    Simulation
    """
    from .monolithic import simulate_monolithic
    from .results import ResultWriter

    if mode not in ("monolithic", "cosim"):
        raise SSIError(f"`mode` {mode!r} must be 'monolithic' or 'cosim'")
    if algorithm not in ALGORITHMS:
        raise SSIError(f"`algorithm` {algorithm!r} is not one of {', '.join(ALGORITHMS)}")
    if trace_fmi is not None and mode != "cosim":
        raise SSIError("`trace_fmi` traces the FMUs' calls: it needs mode='cosim'")
    m, pl, prof = _case(model, platform, profile, allow_unstable_soil)
    if output_step is None:
        output_step = default_output_step(step)
    nsteps = step_count(step, prof.t_end)
    output_every(output_step, step)
    kind = "monolithic" if mode == "monolithic" else ("python" if backend == "python"
                                                      else "native")
    per_step, setup = _run_costs(kind, m, pl, prof)
    check_run("this run", nsteps, kind, rows=prof.t_end / output_step, output=output,
              allow=allow_large, per_step=per_step, setup=setup)
    source = source or (str(model) if isinstance(model, (str, Path)) else "the soil model")
    warnings = (passivity_warnings(m, source) + locked_dof_warnings(m, source)
                + band_warnings(m, prof.max_speed(), "the rotor", source))
    definition = {"mode": mode, "step": step, "output_step": output_step,
                  "profile": prof.describe(), "platform": dataclasses.asdict(pl),
                  "model": source, "dofs": list(m.dofs)}
    writer = (ResultWriter(output, m.dofs, warnings, scaling_length=m.scaling_length)
              if output is not None else None)
    cres = None
    if mode == "monolithic":
        with _writing(writer):
            run = simulate_monolithic(m, pl, prof, step, output_step=output_step,
                                      deflate_coupled=deflate_coupled, writer=writer,
                                      progress=progress)
    else:
        from .fmubuild import build_rotor_fmu, build_soil_fmu, resolve_backend
        from .master import platform_parameters, simulate_cosim

        definition["algorithm"] = algorithm
        with tempfile.TemporaryDirectory(prefix="cosim_fmus_") as tmp:
            d = Path(fmus) if fmus else Path(tmp)
            soil_path, rotor_path = d / "SoilImpedance.fmu", d / "RotorPlatform.fmu"
            if fmus:
                check_fmu_model(soil_path, m, source)
            else:
                be, note = resolve_backend(backend)
                if note:
                    warnings.append(note)
                build_soil_fmu(m, soil_path, backend=be)
                build_rotor_fmu(m.dofs, rotor_path, platform_parameters(pl, prof),
                                backend=be)
            from .fmi import Trace

            with _writing(writer), (Trace(trace_fmi) if trace_fmi is not None
                                    else contextlib.nullcontext()) as trace:
                cres = simulate_cosim(soil_path, rotor_path, pl, prof, step,
                                      algorithm=algorithm, output_step=output_step,
                                      writer=writer, progress=progress, trace=trace)
        run = cres.run
        warnings += list(cres.warnings)
    return Simulation(run, definition, warnings, cres,
                      Path(output) if output is not None else None)


class _writing:
    """Run inside ``writer`` (if any); an error or Ctrl-C carries the path of the rows
    kept (``exc.kept``)."""

    def __init__(self, writer):
        self.writer = writer

    def __enter__(self):
        if self.writer is not None:
            self.writer.__enter__()
        return self.writer

    def __exit__(self, et, exc, tb):
        from .interrupt import Interrupted

        if self.writer is None:
            return False
        self.writer.__exit__(et, exc, tb)
        if et is KeyboardInterrupt:  # Ctrl-C in a monolithic run (pure numpy: safe)
            new = Interrupted("interrupted", time=float("nan"))
            new.kept = self.writer.kept
            raise new from None
        if exc is not None and isinstance(exc, SSIError) and self.writer.kept is not None:
            exc.kept = self.writer.kept
        return False


def reference(model, *, platform: Platform | None = None, profile: SpeedProfile | None = None,
              output_step: float = 1e-3, tol: float = 1e-10):
    """The converged monolithic reference on the grid ``output_step`` [s]
    (:func:`cosim.reference.converged_reference`: the exact recursion at a step where the
    rotor force's representation is converged to ``tol``, with a Richardson estimate of
    its own error).  Returns a ``cosim.reference.Reference`` (``run``, ``step``,
    ``error``)."""
    from .reference import converged_reference

    m, pl, prof = _case(model, platform, profile)
    return converged_reference(m, pl, prof, output_step, tol=tol)


def modal(model, *, platform: Platform | None = None, deflate_coupled: bool = False,
          speed: float | None = None):
    """Modal tables of the platform on the soil (the paper's Tables 1-4): per decoupled
    group the eigenvalues ``alpha + i beta`` [1/s], ``|lambda|``, damping
    ``nu = -alpha / |lambda|`` and the significant eigenvector components.  Returns a list
    of ``cosim.modal.ModalTable``.

    A six-DOF model takes a :class:`~ssi_kernel.rigid_platform.RigidPlatform` (default
    the paper's); with a spinning rotor (``J_p > 0``) the modes depend on the rotor speed
    ``speed`` [rad/s] (default :data:`OPERATING_SPEED`, the paper's top speed)."""
    from .modal import modal_tables

    m, pl, _ = _case(model, platform, None)
    if speed is None and getattr(pl, "gyroscopic_inertia", 0.0) > 0:
        speed = OPERATING_SPEED
    return modal_tables(m, pl, deflate_coupled, omega=speed)


#: the rotor speed [rad/s] of modal tables with gyroscopic terms when none is given: the
#: paper's run-up's top speed
OPERATING_SPEED = 180.0


def campbell(model, *, platform=None, speeds=None):
    """The coupled modes against the rotor speed (:func:`cosim.campbell.campbell`) for a
    six-DOF model on a :class:`~ssi_kernel.rigid_platform.RigidPlatform` (default the
    paper's); ``speeds`` [rad/s] default 0 .. 200 in 101 points."""
    from .campbell import campbell as run

    m, pl, _ = _case(model, platform, None)
    speeds = np.linspace(0.0, 200.0, 101) if speeds is None else np.asarray(speeds, float)
    return run(m, pl, speeds)


def stability(model, *, platform: Platform | None = None, algorithms=ALGORITHMS,
              steps=None):
    """Spectral radius of each co-simulation algorithm's one-step map against the step
    (``cosim stability``): a ``cosim.stability.StabilityMap`` (``rho[i, j]`` of algorithm
    i at ``steps[j]`` [s]; below 1: stable).  Default steps: 13 from 0.1 to 20 ms."""
    from .stability import stability_map

    steps = np.geomspace(1e-4, 2e-2, 13) if steps is None else np.asarray(steps, float)
    if steps.ndim != 1 or not len(steps) or not np.all(steps > 0):
        raise SSIError("`steps` must be positive step sizes [s]")
    bad = [a for a in algorithms if a not in ALGORITHMS]
    if bad:
        raise SSIError(f"unknown algorithm(s) {', '.join(bad)}; choose from "
                       f"{', '.join(ALGORITHMS)}")
    m, pl, _ = _case(model, platform, None)
    return stability_map(m, pl, list(algorithms), steps)


def sweep(soil, varied: dict, out_dir, *, base: dict | None = None,
          platform=None, scheduler: str | None = None, workers: int | None = None,
          limits: dict | None = None, fresh: bool = False, allow_large: bool = False,
          progress: bool = False):
    """A parameter study on Dask, as ``cosim sweep``: the Cartesian product of ``varied``
    (name -> values; names: the planar platform's ``m_r ... h_f`` or a six-DOF model's
    platform-file keys, :data:`ssi_kernel.rigid_platform.PLATFORM_FILE_KEYS`, the
    profile's ``beta0, t_e, t_end, omega0, t_hold``, and ``soil_stiffness``, a factor on
    the soil's shear modulus), one run-up per case, rows in ``out_dir/sweep.csv`` as they
    finish.

    Parameters
    ----------
    soil : SoilModel, Fit, path or dataset name
        A built-in dataset name is fitted at the paper's orders by vector fitting (a
        six-DOF one by its default fit).
    varied : dict
    out_dir : path
    base : dict, optional
        The base case: planar platform and profile parameters, ``profile`` (run-up,
        coast-down, constant), ``step``, ``mode``, ``algorithm`` (defaults: the paper's
        run-up, monolithic, 1 ms).
    platform : ssi_kernel.rigid_platform.RigidPlatform, optional
        A six-DOF model's base platform (default the paper's in six DOFs); the varied
        platform-file keys change its numbers case by case.
    scheduler : str, optional
        A running Dask scheduler's address; default: a local cluster of ``workers``.
    limits : dict, optional
        ``{"displacement": m, "velocity": m/s}``: cases above are marked.
    fresh : bool
        Start over (an earlier, different study in ``out_dir`` is refused otherwise).

    Returns
    -------
    cosim.sweep.SweepResult
    """
    import math
    import os

    from ssi_kernel.constants import PAPER_PLATFORM, PLATFORM_INPUTS
    from ssi_kernel.rigid_platform import PLATFORM_FILE_KEYS

    from .sweep import PLATFORM_PARAMS, SweepError, check_variables, expand, run_sweep

    b = {k: PAPER_PLATFORM[k][0] for k in PLATFORM_INPUTS}
    b.update({"profile": "run-up", "beta0": 1.0, "t_e": None, "t_end": None,
              "omega0": 180.0, "t_hold": 20.0, "step": 1e-3, "mode": "monolithic",
              "algorithm": DEFAULT_ALGORITHM})
    unknown = sorted(set(base or {}) - set(b))
    if unknown:
        raise SweepError(f"unknown base parameter(s) {', '.join(unknown)}")
    b.update(base or {})
    if b["profile"] == "table":
        raise SweepError("a sweep varies the parameters of a run-up, coast-down or constant "
                         "profile; a speed table is not supported")
    for name, lim in (limits or {}).items():
        if lim is not None and not lim > 0:
            raise SweepError(f"`limit_{name}` {lim!r} must be positive")
    if workers is not None and workers < 1:
        raise SweepError(f"`workers` {workers} must be at least 1")
    if not varied:
        raise SweepError("nothing varied: give at least one parameter and its values")
    from ssi_kernel.speed import profile_from_options

    prof = profile_from_options(b["profile"], beta0=b["beta0"], t_e=b["t_e"],
                                t_end=b["t_end"], omega0=b["omega0"], t_hold=b["t_hold"])
    n_all = math.prod(len(v) for v in varied.values())
    check_run(f"this study of {n_all:.3g} cases", step_count(b["step"], prof.t_end),
              "monolithic" if b["mode"] == "monolithic" else "native", cases=n_all,
              workers=workers or os.cpu_count() or 1, allow=allow_large)
    if isinstance(soil, (SoilModel, Fit)) or Path(str(soil)).exists() or \
            str(soil).endswith(".json"):
        model = load_model(soil)
        source = str(soil) if isinstance(soil, (str, Path)) else \
            model.metadata.get("source", "the given model")
        check_variables(varied, model.dofs[0] in DOF6_ORDER)
    else:
        from soil_fmu.fitting import FitOptions, fit_table

        ds = datasets.get(str(soil))
        check_variables(varied, ds.six_dof)  # before the fit
        if ds.six_dof:  # its default fit
            model = fit_table(ds.load(), **ds.conversion).model
            source = f"builtin:{ds.name} (default fit)"
        else:
            model = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                              **ds.conversion).model
            source = f"builtin:{ds.name} (vector fit at the paper's orders)"
    six = model.dofs[0] in DOF6_ORDER
    run_options = ("profile", "beta0", "t_e", "t_end", "omega0", "t_hold", "step", "mode",
                   "algorithm")
    if six:
        from ssi_kernel.rigid_platform import RigidPlatform, with_values

        changed = [k for k in PLATFORM_PARAMS if b[k] != PAPER_PLATFORM[k][0]]
        if changed:
            raise SweepError(f"the soil model has six DOFs and the base case changes the "
                             f"planar platform's {', '.join(changed)}; describe the six-DOF "
                             "platform in a platform file (--platform FILE.json)")
        rigid = platform if platform is not None else RigidPlatform.paper()
        data = rigid.to_dict()
        for case in expand({k: v for k, v in varied.items() if k in PLATFORM_FILE_KEYS}):
            RigidPlatform.from_dict(with_values(data, case),  # every case's platform
                                    f"the platform with {case}")
        base_case = {"platform_file": data, **{k: b[k] for k in run_options}}
    else:
        if platform is not None:
            raise SweepError("a platform file describes a six-DOF platform and the soil "
                             f"model is planar ({', '.join(model.dofs)}): give the planar "
                             "platform's flags (--m-r ... --h-f)")
        base_case = {k: b[k] for k in PLATFORM_PARAMS + run_options}
    result = run_sweep(model, base_case, varied, out_dir, scheduler=scheduler,
                       workers=workers, limits=limits or {}, progress=progress, fresh=fresh,
                       source=source)
    result.warnings = _sweep_band_warnings(model, b, varied, source)
    return result


def _sweep_band_warnings(model, base: dict, varied: dict, source: str) -> list[str]:
    """One warning if some cases run the rotor above the soil model's band (a case's
    ``soil_stiffness`` alpha moves the band by sqrt(alpha))."""
    import math

    from soil_fmu.band import EXTRAPOLATION_RULE, model_band
    from ssi_kernel.speed import profile_from_options

    from .sweep import expand

    band = model_band(model)
    if band is None:
        return []
    over = []
    for case in expand(varied):
        p = {**base, **case}
        top = profile_from_options(p["profile"], beta0=p["beta0"], t_e=p["t_e"],
                                   t_end=p["t_end"], omega0=p["omega0"],
                                   t_hold=p["t_hold"]).max_speed()
        hi = band[1] * math.sqrt(float(case.get("soil_stiffness", 1.0)))
        if top > hi * (1 + 1e-9):
            over.append((top, hi))
    if not over:
        return []
    worst = max(over, key=lambda o: o[0] / o[1])
    return [f"{len(over)} of {len(expand(varied))} cases run the rotor above the band of "
            f"{source} (worst: {worst[0]:.4g} rad/s against a band up to {worst[1]:.4g} "
            f"rad/s): {EXTRAPOLATION_RULE}"]


def study(out_dir="results", *, step: float = 1e-3, output_step: float = 5e-3,
          cosim: bool = True, backend: str = "auto", report: bool = True,
          six_dof: bool = True, platform=None, platform_source: str = "", log=print):
    """The paper's study on the built-in data, as ``cosim run``: both tables fitted (the
    paper's ``Q^-1 P`` and vector fitting), modal tables, monolithic run-ups, spectra,
    steady state from the tables, the FMUs' co-simulation against the converged
    reference, with ``six_dof`` the six-DOF study beside it (:mod:`cosim.study6`: the
    rotor off the centre and turned, the modes, the Campbell diagram, the run-up, the
    six-DOF FMUs' co-simulation), and (``report``) the HTML report.  ``platform`` (a
    :class:`~ssi_kernel.rigid_platform.RigidPlatform`; ``platform_source`` names its file)
    replaces the six-DOF study's platform.  Returns ``(StudyResult, report path or
    None)``; the six-DOF study is ``StudyResult.six_dof``."""
    import json

    from soil_fmu.files import write_text_atomic

    from .fmubuild import resolve_backend
    from .report import write_report
    from .study import run_study
    from .study6 import run_study6, six_dof_section, summary6

    if platform is not None and not six_dof:
        raise SSIError("a platform file is the six-DOF study's platform, and the six-DOF "
                       "study is left out (--no-six-dof): leave out one of them")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    be, note = resolve_backend(backend)
    if note:
        log(note)
    res = run_study(out, step=step, output_step=output_step, cosim="vf" if cosim else None,
                    backend=be, log=log)
    extra = []
    res.six_dof = None
    if six_dof:
        log("six DOFs: the rotor off the centre, its axis turned"
            + (f" ({platform_source})" if platform_source else ""))
        res.six_dof = run_study6(out, step=step, output_step=output_step, cosim=cosim,
                                 backend=be, platform=platform, source=platform_source,
                                 log=log)
        if report:
            with phase("six-DOF report section (figures, tables)"):
                extra.append(six_dof_section(res.six_dof, out))
        write_text_atomic(out / "summary_6dof.json",
                          json.dumps(summary6(res.six_dof), indent=1, default=str))
    if not report:
        return res, None
    with phase("report (figures, spectra, tables, HTML)"):
        page = write_report(res, out, extra_sections=extra)
    return res, page
