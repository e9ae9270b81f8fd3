"""Command-line interface: ``cosim <command> --help`` explains each command."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import sys
import warnings
from pathlib import Path

import numpy as np

from soil_fmu import datasets
from soil_fmu.checks import check_table
from soil_fmu.tables import TableError, read_table
from ssi_kernel.constants import PAPER_PLATFORM, PLATFORM_INPUTS, PORT_OF_DOF
from ssi_kernel.errors import SSIError

from .budget import check_fit, check_run
from .grid import SimulationError
from .interrupt import Interrupted
from .master import ALGORITHMS, DEFAULT_ALGORITHM

#: library parameters as the messages name them (`name`), and the flags that set them
FLAGS = {"order": "--order", "method=vf": "--method vf", "allow_unstable": "--allow-unstable",
         "deflate_coupled": "--deflate-coupled", "scaling_length": "--scaling-length",
         "es": "--es", "diameter": "--diameter", "cs": "--cs", "algorithm=ecp": "--algorithm ecp",
         "step": "--step", "cosim stability": "cosim stability"}


def user_message(exc: BaseException) -> str:
    """The message of a user error with the library's parameter names (in backquotes)
    replaced by the command-line flags that set them."""
    return re.sub(r"`([^`]+)`", lambda m: FLAGS.get(m.group(1), m.group(1)), str(exc))


#: commands whose -o/--output is a folder; every other output is a file
OUTPUT_FOLDERS = {"build-fmus", "run", "sweep"}
PLOT_FORMATS = {"png", "pdf", "svg", "jpg", "jpeg", "eps", "ps", "tif", "tiff", "webp"}


class OutputError(SSIError, ValueError):
    """An output path that cannot be written (or would overwrite an input)."""


def check_outputs(args) -> None:
    """Every output of a command, before anything is computed or written: not one of its
    inputs, a folder where a folder is meant and a file elsewhere, a plot format matplotlib
    writes, and a writable place; missing folders are created (the same for every
    command)."""
    inputs = {Path(v).resolve() for a in ("data", "soil", "model", "speed_table")
              if (v := getattr(args, a, None)) and Path(v).exists()}
    for attr in ("output", "plot", "csv", "markdown"):
        value = getattr(args, attr, None)
        if not value:
            continue
        p = Path(value)
        folder = attr == "output" and args.command in OUTPUT_FOLDERS
        if p.resolve() in inputs:
            raise OutputError(f"{value}: the output would overwrite an input of the command; "
                              "choose another name")
        if folder and p.exists() and not p.is_dir():
            raise OutputError(f"{value} is a file; -o needs a folder (created if missing)")
        if not folder and p.is_dir():
            raise OutputError(f"{value} is a folder; give a file name")
        if attr == "plot" and p.suffix.lower().lstrip(".") not in PLOT_FORMATS:
            raise OutputError(f"{value}: unknown figure format '{p.suffix}'; use one of "
                              f"{', '.join('.' + f for f in sorted(PLOT_FORMATS))}")
        where = p if folder else p.parent
        try:
            where.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{value}: cannot create the folder {where} ({exc.strerror})"
                              ) from None
        if not os.access(where, os.W_OK):
            raise OutputError(f"{value}: the folder {where} is not writable")


def resolve_table(spec: str):
    """A CSV path, or the name of a built-in dataset (``builtin:NAME`` or ``NAME``)."""
    name = spec[len("builtin:"):] if spec.startswith("builtin:") else spec
    if Path(spec).exists() or spec.endswith(".csv"):
        return read_table(spec), None
    ds = datasets.get(name)
    return ds.load(), ds


# ---------------------------------------------------------------------------- fit
def _add_fit(sub):
    p = sub.add_parser(
        "fit", help="fit a rational soil model K = Q^-1 P (or VF) to an impedance table",
        description="Fit the complex dynamic stiffness table DATA (CSV contract, or a built-in "
        "dataset name, see 'cosim datasets') by a stable rational model and write it as "
        "MODEL.json (A, B, C, D0, D1 in selectively scaled SI units). Prints the fit report "
        "(max absolute and discrete L2 errors like the paper's section 2).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("data", metavar="DATA.csv", help="impedance table, or built-in dataset name")
    p.add_argument("-o", "--output", metavar="MODEL.json", required=True, help="model file")
    p.add_argument("--method", choices=["pade", "vf"], default="vf",
                   help="vf: vector fitting, stable by construction, passivity enforced; "
                   "pade: the paper's Q^-1 P least squares with deflation of unstable modes "
                   "(not passive in general: the model is refused unless --force)")
    p.add_argument("--order", type=_order_arg, default=argparse.SUPPRESS, metavar="M|auto",
                   help="order M (denominator degree; M states per DOF), or auto: per block "
                   "the smallest order whose fit is passive (pade: stable) and reaches "
                   "--tolerance (with --weighting response also the platform's response "
                   "peaks within --response-tolerance), up to --max-order and to half the "
                   "table's real values as parameters; if none reaches --tolerance, the "
                   "smallest such order within 1.1x of the smallest error reached. Default: "
                   "auto for vf; for pade the paper's order for built-in paper cases (8 "
                   "vertical half-space, else 7), else 7")
    p.add_argument("--order-vertical", type=_order_arg, default=argparse.SUPPRESS,
                   metavar="M|auto", help="order of the zz block (default: --order)")
    p.add_argument("--order-horizontal", type=_order_arg, default=argparse.SUPPRESS,
                   metavar="M|auto", help="order of the horizontal-rocking block (default: "
                   "--order)")
    p.add_argument("--tolerance", type=float, default=0.005, metavar="FRACTION",
                   help="--order auto: the fit's error to reach, worst entry of the block "
                   "(--weighting relative: the RMS over the frequencies of the local "
                   "relative error; response: the relative RMS error weighted by the "
                   "response sensitivity; uniform: the relative RMS error; 0.005 = 0.5 %%)")
    p.add_argument("--response-tolerance", type=float, default=0.01, metavar="FRACTION",
                   help="--order auto with --weighting response: the largest deviation of "
                   "the steady-state unbalance response peaks (model against table) an "
                   "order may have (0.01 = 1 %%)")
    p.add_argument("--max-order", type=int, default=20,
                   help="--order auto: the highest order tried")
    p.add_argument("--scaling-length", type=float, default=5.0, metavar="L",
                   help="selective scaling length L [m] (eq. 10)")
    p.add_argument("--es", type=float, default=None, help="soil Young's modulus Es [Pa] "
                   "(dimensionless tables; built-in datasets carry theirs)")
    p.add_argument("--diameter", type=float, default=None, help="pile diameter d [m]")
    p.add_argument("--cs", type=float, default=None, help="soil shear-wave velocity cs [m/s]")
    p.add_argument("--hysteretic-damping", type=float, default=0.0, metavar="ZETA",
                   help="extra hysteretic soil damping, Es* = Es (1 + i zeta)")
    p.add_argument("--no-symmetrize", action="store_true",
                   help="fit hr and rh as given instead of their mean")
    p.add_argument("--no-deflate", action="store_true",
                   help="pade: do not shift unstable modes (then the fit must be stable)")
    p.add_argument("--refit", action="store_true",
                   help="pade: after deflation refit C, D0, D1 by least squares (poles and "
                   "eigenvectors kept); repairs the damage deflation does to the fit")
    p.add_argument("--no-passivity-enforcement", action="store_true",
                   help="vf: only check passivity, do not enforce it")
    p.add_argument("--max-error", type=float, default=0.15, metavar="FRACTION",
                   help="refuse a model whose worst RMS local relative error over the "
                   "entries (|dK| / sqrt(|K_ii| |K_jj|), coupling terms included) exceeds "
                   "this (0.15 = 15 %%)")
    p.add_argument("--force", action="store_true",
                   help="write the model even if it is not passive or exceeds --max-error")
    p.add_argument("--allow-unstable", action="store_true",
                   help="write the model even if it is unstable (you will get an unstable "
                   "simulation)")
    p.add_argument("--weighting", choices=["relative", "response", "uniform"],
                   default="relative",
                   help="vf: relative weights every value by the local size of its entry "
                   "(sqrt(|K_ii| |K_jj|) at that frequency), so the model is true at every "
                   "frequency of the table whatever it is coupled to; response weights each "
                   "frequency by how much an error of K there changes the steady-state "
                   "unbalance response of the platform below (||D^-1|| |x|, D = K - Omega^2 "
                   "J, floored at 0.1 of its RMS): for that platform only; uniform weights "
                   "each entry by its RMS")
    p.add_argument("--free-limits", action="store_true",
                   help="vf: fit the static stiffness K(0) and the high-frequency damping D1 "
                   "freely instead of taking them exactly from the table (K(0) from its "
                   "lowest row, or extrapolated to 0; D1 = Im K / Omega at its highest "
                   "frequency; see the report)")
    p.add_argument("--operating-speed", type=float, default=180.0, metavar="OMEGA",
                   help="the rotor's top speed [rad/s]: the response check reports the peaks "
                   "up to it apart from those over the table's band")
    p.add_argument("--plot", metavar="FIG.png", default=None,
                   help="figure like the paper's Figs. 3-6 (data lines, model dots), and "
                   "FIG_response.png: the response check")
    p.add_argument("--allow-large", action="store_true",
                   help="fit even if the estimated time is above an hour (a very long "
                   "table or a high order); without it such a fit is refused with the "
                   "estimate")
    _add_platform_args(p, profile=False)
    p.set_defaults(func=cmd_fit)


def _order_arg(text: str):
    """``--order`` values: a non-negative integer or ``auto``."""
    if text == "auto":
        return "auto"
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is neither an integer nor 'auto'") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"order {value} must be >= 0")
    return value


def fit_from_args(args):
    from soil_fmu.fitting import FitOptions, fit_table

    table, ds = resolve_table(args.data)
    conv = {"es": args.es, "diameter": args.diameter, "cs": args.cs}
    given = [f"--{k}" for k, v in conv.items() if v is not None]
    if table.frequency_name == "omega" and given:
        print(f"WARNING: {', '.join(given)} ignored: {args.data} is in SI units (frequency "
              "column omega); they convert dimensionless (a0) tables only", file=sys.stderr)
    if ds is not None:
        conv = {k: (v if v is not None else ds.conversion[k]) for k, v in conv.items()}
    order = getattr(args, "order", None)
    if order is None and args.method == "vf":
        order = "auto"
    elif order is None:
        order = dict(ds.paper_order) if ds is not None and ds.paper_order else 7
    if not isinstance(order, dict):
        order = {"w": order, "u": order, "phiL": order}
    if getattr(args, "order_vertical", None) is not None:
        order["w"] = args.order_vertical
    if getattr(args, "order_horizontal", None) is not None:
        order["u"] = order["phiL"] = args.order_horizontal
    order.setdefault("phiL", order.get("u", 7))
    checks = check_table(table)
    orders = [v for v in order.values() if v != "auto"] + (
        [args.max_order] if "auto" in order.values() else [])
    check_fit(len(table), max(orders or [1]), 2, allow=args.allow_large)
    if not (0 < args.tolerance < 1 and 0 < args.response_tolerance < 1) or args.max_order < 1:
        raise SSIError(f"--tolerance {args.tolerance!r} and --response-tolerance "
                       f"{args.response_tolerance!r} must be in (0, 1) and --max-order "
                       f"{args.max_order!r} at least 1")
    if not args.operating_speed > 0:
        raise SSIError(f"--operating-speed {args.operating_speed!r} must be positive")
    opts = FitOptions(method=args.method, order=order, scaling_length=args.scaling_length,
                      tolerance=args.tolerance, max_order=args.max_order,
                      response_tolerance=args.response_tolerance,
                      progress=sys.stderr.isatty(),
                      weighting=args.weighting, limits=not args.free_limits,
                      operating_speed=args.operating_speed,
                      platform=platform_from_args(args, args.scaling_length),
                      symmetrize=not args.no_symmetrize, deflate=not args.no_deflate,
                      enforce_passivity=not args.no_passivity_enforcement,
                      allow_unstable=args.allow_unstable, refit_after_deflation=args.refit)
    result = fit_table(table, opts, hysteretic_damping=args.hysteretic_damping, **conv)
    result.model.metadata["checks"] = {"errors": checks.errors, "warnings": checks.warnings}
    return result, checks


def model_problems(result, max_error: float, allow_unstable: bool = False) -> list[str]:
    """What makes a fitted model unfit to be written: non-finite numbers, instability
    (unless allowed), non-passivity (the Hamiltonian gate with its margin), a worst RMS
    local relative error (``|dK| / sqrt(|K_ii| |K_jj|)`` over the frequencies) above
    ``max_error``."""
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
                   f"--max-error {max_error:.0%}")
    return out


def plot_response_check(result, path) -> Path:
    """The figure of the fit report's response check (the platform's steady-state
    unbalance response from the table and from the model): ``FIG_response.png`` beside
    the fit's figure ``path``."""
    from .spectra import plot_response_check as plot

    conv = result.conversion or {}
    si = result.table if result.table.frequency_name == "omega" else \
        result.table.to_si(conv.get("es"), conv.get("diameter"), conv.get("cs"))
    path = Path(path)
    fig = path.with_name(path.stem + "_response" + path.suffix)
    from soil_fmu.fitreport import platform_name

    plot(si, result.model, result.options.response_platform(), fig,
         f"steady-state unbalance response of {platform_name(result.options)}",
         check=result.response_check())
    return fig


def cmd_fit(args) -> int:
    from soil_fmu.fitreport import format_report, plot_fit

    if not (args.max_error > 0):
        raise SSIError(f"--max-error {args.max_error!r} must be positive")
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # non-finite results are refused below
        result, checks = fit_from_args(args)
    for line in checks.lines():
        print(line)
    if checks.errors and not args.force:
        raise SSIError(f"model not written: the table fails its checks ({'; '.join(checks.errors)}"
                       "): no passive model can follow it there. Correct the table (units, "
                       "sign convention exp(i Omega t): Im K > 0 is dissipation), or --force "
                       "to fit it anyway")
    print(format_report(result))
    problems = model_problems(result, args.max_error, args.allow_unstable)
    if problems and (args.force and not problems[0].startswith("non-finite")):
        for p in problems:
            print(f"WARNING: {p} (written because of --force)", file=sys.stderr)
    elif problems:
        raise SSIError(f"model not written: {'; '.join(problems)}. Try --method vf, another "
                       "--order, or check the table; --force writes it anyway")
    result.model.to_json(args.output)
    print(f"\nwrote {args.output} ({result.model.n_states} states, dofs {result.model.dofs})")
    if args.plot:
        plot_fit(result, args.plot)
        print(f"wrote {args.plot}")
        if set(result.model.dofs) == {"w", "u", "phiL"}:
            print(f"wrote {plot_response_check(result, args.plot)}")
    return 0


# ---------------------------------------------------------------------------- datasets
def _add_datasets(sub):
    p = sub.add_parser("datasets", help="list the built-in impedance datasets",
                       description="List every built-in dataset with a one-line description.")
    p.set_defaults(func=cmd_datasets)
    q = sub.add_parser("dataset", help="write a built-in dataset as CSV (and plot it)",
                       description="Write the built-in dataset NAME in the CSV contract.")
    q.add_argument("name", help="dataset name (see 'cosim datasets')")
    q.add_argument("-o", "--output", metavar="FILE.csv", required=True)
    q.add_argument("--plot", metavar="FIG.png", default=None, help="plot the components")
    q.set_defaults(func=cmd_dataset)


def cmd_datasets(args) -> int:
    width = max(len(n) for n in datasets.names())
    for ds in datasets.all_datasets():
        print(f"{ds.name:<{width}}  {ds.description}")
    return 0


def cmd_dataset(args) -> int:
    from soil_fmu.plots import plot_table

    ds = datasets.get(args.name)
    table = ds.load()
    table.to_csv(args.output)
    print(f"wrote {args.output} ({len(table)} frequencies, components "
          f"{', '.join(c for c in table.components)})")
    if args.plot:
        plot_table(table, args.plot, title=f"{ds.name}: {ds.description}")
        print(f"wrote {args.plot}")
    return 0


# ---------------------------------------------------------------------------- simulate
def _add_platform_args(p, profile: bool = True):
    g = p.add_argument_group("rotor platform (defaults: the paper's data, section 4)")
    for name in PLATFORM_INPUTS:
        value, unit, doc = PAPER_PLATFORM[name]
        g.add_argument("--" + name.lower().replace("_", "-"), type=float, default=value,
                       help=f"{doc} {name} [{unit}]")
    if not profile:
        return
    g = p.add_argument_group("speed profile (default: the paper's run-up, eq. 21)")
    g.add_argument("--profile", choices=["run-up", "coast-down", "constant", "table"],
                   default="run-up", help="run-up: beta0 until t_E then constant; coast-down: "
                   "omega0 until t_hold then -beta0 to rest; constant: omega0; table: "
                   "--speed-table")
    g.add_argument("--beta0", type=float, default=1.0, help="angular acceleration [rad/s^2]")
    g.add_argument("--t-e", type=float, default=None,
                   help="end of the run-up t_E [s] (default 180, or the end of a shorter run)")
    g.add_argument("--t-end", type=float, default=None,
                   help="end of the run t_F [s] (default 250 for run-up)")
    g.add_argument("--omega0", type=float, default=180.0,
                   help="initial speed for coast-down / constant [rad/s]")
    g.add_argument("--t-hold", type=float, default=20.0,
                   help="coast-down: time at omega0 before braking [s]")
    g.add_argument("--speed-table", metavar="FILE.csv", default=None,
                   help="CSV with columns t [s], omega [rad/s] for --profile table")


def _add_allow_large(p):
    p.add_argument("--allow-large", action="store_true",
                   help="run even if the estimated work is above an hour or the rows above "
                   "5 GB (or the free disk space); without it such a run is refused with "
                   "the estimate (see cosim/budget.py)")


def _add_backend_arg(p):
    p.add_argument("--backend", choices=["auto", "native", "python"], default="auto",
                   help="FMU implementation: native (C, ME and CS, no Python needed by the "
                   "importing tool; needs a C compiler to build), python (pythonfmu; the "
                   "importer must embed Python with numpy) or auto (native when a C "
                   "compiler is found, else python with a note)")


def backend_from_args(args) -> str:
    """The FMU backend of ``--backend``; prints the note when auto falls back to python."""
    from .fmubuild import resolve_backend

    backend, note = resolve_backend(getattr(args, "backend", "auto"))
    if note:
        print(note, file=sys.stderr)
    return backend


def platform_from_args(args, L: float):
    from ssi_kernel.platform import Platform

    return Platform(m_r=args.m_r, J_r=args.j_r, e_r=args.e_r, h_r=args.h_r, m_f=args.m_f,
                    J_f=args.j_f, h_f=args.h_f, L=L)


def profile_from_args(args):
    from ssi_kernel.speed import profile_from_options

    return profile_from_options(args.profile, beta0=args.beta0, t_e=args.t_e,
                                t_end=args.t_end, omega0=args.omega0, t_hold=args.t_hold,
                                speed_table=args.speed_table)


def load_case(args, model_path: str, *, with_profile: bool = True,
              allow_unstable: bool = False):
    """The prologue of every command that runs the platform: the soil model at
    ``model_path``, the platform (its L from the model) and, if asked, the speed profile
    from the platform and profile options."""
    from soil_fmu.model import SoilModel

    model = SoilModel.from_json(model_path, allow_unstable=allow_unstable)
    platform = platform_from_args(args, model.scaling_length)
    return model, platform, (profile_from_args(args) if with_profile else None)


def _add_simulate(sub):
    p = sub.add_parser(
        "simulate", help="run-up of the rotor platform on a soil model",
        description="Simulate the rigid rotor platform on the soil model MODEL.json under the "
        "unbalanced rotor's speed profile and write the results CSV (t, w, u, phiL, v_w, v_u, "
        "v_phiL, soil and rotor forces, omega_r, psi). --mode monolithic integrates the "
        "coupled linear system exactly (modal decomposition, Hermite forcing).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--soil", metavar="MODEL.json", required=True, help="soil model")
    p.add_argument("--mode", choices=["monolithic", "cosim"], default="monolithic",
                   help="monolithic: exact reference; cosim: the soil FMU and the platform FMU "
                   "coupled by the fmpy master with fixed steps")
    p.add_argument("--algorithm", choices=list(ALGORITHMS), default=DEFAULT_ALGORITHM,
                   help="co-simulation algorithm (--mode cosim); ecp is the energy-conserving "
                   "projection coupling, stable for any step; iterative needs no interface "
                   "model (rollback of FMU state, second order); the others are explicit "
                   "schemes for comparison (see cosim stability)")
    p.add_argument("--fmus", metavar="DIR", default=None,
                   help="--mode cosim: use SoilImpedance.fmu and RotorPlatform.fmu from DIR "
                   "(default: build them from MODEL.json into a temporary folder)")
    _add_backend_arg(p)
    p.add_argument("--step", type=float, default=1e-3, help="time step h [s]")
    p.add_argument("--output-step", type=float, default=None,
                   help="interval of the rows written [s], a multiple of the step (default: "
                   "the step, but no less than 1 ms: a 250 s run at 0.1 ms would be 2.5 "
                   "million rows)")
    p.add_argument("--deflate-coupled", action="store_true",
                   help="shift unstable eigenvalues of the coupled system (the paper's "
                   "deflation) instead of refusing to run")
    p.add_argument("--allow-unstable-soil", action="store_true",
                   help="accept a soil model with unstable poles (for experiments)")
    _add_allow_large(p)
    p.add_argument("-o", "--output", metavar="RESULT.csv", required=True)
    _add_platform_args(p)
    p.set_defaults(func=cmd_simulate)


@contextlib.contextmanager
def _keeping_rows(writer):
    """Run inside ``writer``; an error or Ctrl-C carries the path of the rows kept."""
    try:
        with writer:
            yield writer
    except SSIError as exc:
        if writer.kept is not None:
            exc.kept = writer.kept
        raise
    except KeyboardInterrupt:  # Ctrl-C in a monolithic run (pure numpy: safe anywhere)
        exc = Interrupted("interrupted", time=float("nan"))
        exc.kept = writer.kept
        raise exc from None


def warn_if_not_passive(model, source: str) -> list[str]:
    """A loud warning on stderr for a soil model that is not passive; returns it (for the
    result's header) or nothing."""
    from soil_fmu.passivity import passivity_problem

    problem = passivity_problem(model)
    if not problem:
        return []
    msg = (f"WARNING: the soil model {source} is NOT passive ({problem}): it can create "
           "energy, and the results may be wrong; refit it with --method vf")
    print(msg, file=sys.stderr)
    return [msg]


def check_fmu_model(soil_fmu_path: Path, model, source: str) -> None:
    """Refuse a soil FMU whose model (its ``resources/model.json``, which both backends
    carry) is not ``model``: ``--fmus`` would otherwise run another soil than ``--soil``
    says, without a word."""
    import json
    import zipfile

    from soil_fmu.model import SoilModel

    from .sweep import model_digest

    if not soil_fmu_path.exists():
        raise SSIError(f"--fmus: {soil_fmu_path} not found (build it with cosim build-fmus)")
    try:
        with zipfile.ZipFile(soil_fmu_path) as z:
            inside = SoilModel.from_dict(json.loads(z.read("resources/model.json")))
    except (KeyError, ValueError, zipfile.BadZipFile, OSError) as exc:
        raise SSIError(f"--fmus: {soil_fmu_path} carries no readable model "
                       f"(resources/model.json: {exc})") from None
    if model_digest(inside) != model_digest(model):
        raise SSIError(f"--fmus: {soil_fmu_path} holds another soil model than --soil "
                       f"{source} (source of the FMU's: {inside.metadata.get('source', '?')});"
                       " rebuild the FMUs with cosim build-fmus --soil, or leave out --fmus")


def cmd_simulate(args) -> int:
    import tempfile

    from .grid import output_every, step_count
    from .monolithic import simulate_monolithic
    from .results import ResultWriter

    model, platform, profile = load_case(args, args.soil,
                                         allow_unstable=args.allow_unstable_soil)
    output_step = args.output_step
    if output_step is None and args.step > 0:
        output_step = args.step * max(1, round(1e-3 / args.step))
    nsteps = step_count(args.step, profile.t_end)  # every option checked before any output
    output_every(output_step, args.step)
    kind = "monolithic" if args.mode == "monolithic" else (
        "python" if getattr(args, "backend", "auto") == "python" else "native")
    est = check_run("this run", nsteps, kind, rows=profile.t_end / output_step,
                    output=args.output, allow=args.allow_large)
    if est["seconds"] > 10:
        print(f"estimate: {nsteps:.3g} steps, about {est['seconds']:.0f} s, "
              f"{est['bytes'] / 1e6:.3g} MB of rows", file=sys.stderr)
    notes = warn_if_not_passive(model, args.soil)
    if args.mode == "monolithic":
        writer = ResultWriter(args.output, model.dofs, notes)
        with _keeping_rows(writer):
            res = simulate_monolithic(model, platform, profile, args.step,
                                      output_step=output_step,
                                      deflate_coupled=args.deflate_coupled, writer=writer,
                                      progress=sys.stderr.isatty())
    else:
        from .fmubuild import build_rotor_fmu, build_soil_fmu
        from .master import platform_parameters, simulate_cosim

        with tempfile.TemporaryDirectory(prefix="cosim_fmus_") as tmp:
            d = Path(args.fmus) if args.fmus else Path(tmp)
            soil_path, rotor_path = d / "SoilImpedance.fmu", d / "RotorPlatform.fmu"
            if args.fmus:
                check_fmu_model(soil_path, model, args.soil)
            else:
                backend = backend_from_args(args)
                build_soil_fmu(model, soil_path, backend=backend)
                build_rotor_fmu(model.dofs, rotor_path,
                                platform_parameters(platform, profile), backend=backend)
            writer = ResultWriter(args.output, model.dofs, notes)
            with _keeping_rows(writer):
                cres = simulate_cosim(soil_path, rotor_path, platform, profile, args.step,
                                      algorithm=args.algorithm, output_step=output_step,
                                      writer=writer, progress=sys.stderr.isatty())
        res = cres.run
        print(f"co-simulation '{cres.algorithm}', {cres.seconds:.2f} s wall time "
              f"({cres.seconds / (profile.t_end / args.step) * 1e6:.1f} us per step); interface "
              f"energy residual {cres.energy_residual:.4g} J (rotor work "
              f"{cres.rotor_work:.4g} J)")
        for w in cres.warnings:
            print(f"WARNING: {w}", file=sys.stderr)
    print(f"{profile.describe()}; step {args.step:g} s; wrote {args.output} ({len(res.t)} rows)")
    for d in res.dofs:
        print(f"  peak |{d}| = {res.peaks[d]:.4e} m at t = {res.peak_times[d]:.3f} s "
              f"(omega_r = {float(profile.speed(res.peak_times[d])):.2f} rad/s)")
    if args.profile in ("coast-down", "constant"):
        # the run starts from rest with the full unbalance force: the peak above is the
        # start-up transient; what matters is after it
        t0 = args.t_hold if args.profile == "coast-down" else 0.9 * profile.t_end
        what = ("during the coast-down (t >= t_hold)" if args.profile == "coast-down"
                else "in steady operation (last 10 % of the run)")
        sel = res.t >= t0
        print(f"  the run starts from rest at full speed, so the peaks above include the "
              f"start-up transient; {what}, on the output rows:")
        for i, d in enumerate(res.dofs):
            if sel.any():
                k = np.flatnonzero(sel)[np.argmax(np.abs(res.q[sel, i]))]
                print(f"    |{d}| = {abs(res.q[k, i]):.4e} m at t = {res.t[k]:.3f} s "
                      f"(omega_r = {float(profile.speed(res.t[k])):.2f} rad/s)")
    if res.meta.get("deflated_coupled"):
        print(f"  deflated {len(res.meta['deflated_coupled'])} coupled eigenvalue(s)")
    return 0


# ---------------------------------------------------------------------------- modal
def _add_modal(sub):
    p = sub.add_parser(
        "modal", help="modal table of the coupled system (like the paper's Tables 1-4)",
        description="Eigenvalues alpha + i beta, |lambda|, damping nu = -alpha/|lambda| and the "
        "significant left-eigenvector components (>= 10 %% of the largest, 1-based, decreasing; "
        "states [w, v_z, z...] vertical, [v_x, omega_y L, u, phiL, z...] horizontal-rocking) of "
        "the platform on MODEL.json.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("model", metavar="MODEL.json")
    p.add_argument("--csv", metavar="FILE.csv", default=None, help="write the rows as CSV")
    p.add_argument("--markdown", metavar="FILE.md", default=None, help="write Markdown tables")
    p.add_argument("--deflate-coupled", action="store_true",
                   help="shift unstable coupled eigenvalues (marked with *)")
    _add_platform_args(p)
    p.set_defaults(func=cmd_modal)


def cmd_modal(args) -> int:

    from .modal import modal_tables, write_tables_csv

    model, platform, _ = load_case(args, args.model, with_profile=False)
    tables = modal_tables(model, platform, args.deflate_coupled)
    text = "\n\n".join(t.markdown() for t in tables)
    print(text)
    if args.csv:
        write_tables_csv(tables, args.csv)
        print(f"\nwrote {args.csv}")
    if args.markdown:
        Path(args.markdown).write_text(text + "\n")
        print(f"wrote {args.markdown}")
    unstable = [r for t in tables for r in t.rows if r.alpha >= 0]
    if unstable:
        print(f"WARNING: {len(unstable)} coupled eigenvalue(s) with Re >= 0: the platform on "
              "this soil model is unstable", file=sys.stderr)
    return 0


# ---------------------------------------------------------------------------- FMUs
def _add_build_fmus(sub):
    p = sub.add_parser(
        "build-fmus", help="build the soil and rotor-platform FMUs and the SSP",
        description="Write DIR/SoilImpedance.fmu (the soil model with its internal states, "
        "from MODEL.json), DIR/RotorPlatform.fmu (the rigid rotor platform; the platform "
        "options below become its parameters' start values) and DIR/system.ssp (SSP 1.0: both "
        "FMUs, their connections and parameters). The native FMUs (the default when a C "
        "compiler is found) are FMI 2.0 Model Exchange and Co-Simulation FMUs in C for any "
        "FMI 2.0 importer, which needs no Python (tested: fmpy, libcosim, a bare C host): "
        "ports w, u [m], "
        "phi [rad], forces f_w, f_u [N] and the moment f_phi [N m]; they carry their C "
        "sources. The default experiment's step and the SSP's step annotation are the "
        "largest step at which a plain Jacobi importer with zero-order hold (fmpy "
        "simulate_ssp, libcosim) is stable for this model, with a margin.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--soil", metavar="MODEL.json", required=True)
    p.add_argument("-o", "--output", metavar="DIR", required=True)
    _add_backend_arg(p)
    p.add_argument("--name", default=None, metavar="NAME",
                   help="modelIdentifier of the native soil FMU (a C identifier; the "
                   "platform gets NAME_Platform); default: SoilImpedance_<hash of the model>")
    _add_platform_args(p)
    p.set_defaults(func=cmd_build_fmus)


def cmd_build_fmus(args) -> int:

    from .accuracy import accurate_step
    from .fmubuild import build_rotor_fmu, build_soil_fmu, soil_scales, validate
    from .master import platform_parameters
    from .ssp import write_ssp
    from .stability import critical_step

    model, platform, profile = load_case(args, args.soil)
    warn_if_not_passive(model, args.soil)
    if args.name is not None and not (args.name.isidentifier() and args.name.isascii()):
        raise SSIError(f"--name {args.name!r} must be a C identifier (letters, digits, _)")
    backend = backend_from_args(args)
    if args.name is not None and backend == "python":
        raise SSIError("--name sets the modelIdentifier of the native FMUs; a Python FMU's "
                       "is the name of its module (soilimpedance_<hash of its code>; the "
                       "model travels in its resources, so any number of them coexist): "
                       "leave out --name, or build native FMUs")
    par = platform_parameters(platform, profile)
    h_c = critical_step(model, platform, "jacobi-importer")
    declared = accurate_step(model, platform, profile)
    h_plain = declared.h or None
    out = Path(args.output)
    soil = build_soil_fmu(model, out / "SoilImpedance.fmu", backend=backend, name=args.name,
                          default_step=h_plain, scales=soil_scales(model, platform, profile))
    rotor = build_rotor_fmu(model.dofs, out / "RotorPlatform.fmu", par, backend=backend,
                            name=f"{args.name}_Platform" if args.name else None,
                            default_step=h_plain)
    ssp = write_ssp(out / "system.ssp", soil, rotor, model.dofs, par, profile.t_end,
                    step_size=h_plain)
    for path in (soil, rotor):
        problems = validate(path)
        state = "valid" if not problems else "PROBLEMS: " + "; ".join(problems)
        print(f"wrote {path} ({backend}; fmpy.validate_fmu: {state})")
    print(f"wrote {ssp}")
    print(describe_declared_step(declared, h_c, profile.t_end))
    if not h_plain:
        print("WARNING: plain Jacobi importers are unstable or more than 1 % off on this "
              "model at any step down to 1 us; use `cosim simulate --mode cosim` (accurate "
              "at 1 ms)", file=sys.stderr)
    return 0


def describe_declared_step(declared, h_c: float, t_end: float) -> str:
    """What ``cosim build-fmus`` prints about the step for plain importers: the stable
    and the accurate step, the peak errors at the declared one, the steps a run takes."""
    lines = [f"plain importers (Jacobi, zero-order hold: fmpy simulate_ssp, libcosim, "
             f"OMSimulator) are stable up to h = {h_c * 1e3:.3g} ms on this model"]
    def off(e):
        return ", ".join(f"{PORT_OF_DOF[d]} {100 * x:.2g} %" for d, x in zip(e.dofs, e.error))

    if declared.h_stable and declared.stable_errors is not None:
        lines.append(f"  stable step   {declared.h_stable * 1e3:g} ms: "
                     f"{t_end / declared.h_stable:,.0f} steps for the {t_end:g} s run; peaks "
                     f"off by {off(declared.stable_errors)}")
    if declared.h:
        lines.append(f"  declared step {declared.h * 1e3:g} ms (DefaultExperiment, SSP): "
                     f"{t_end / declared.h:,.0f} steps; peaks off by {off(declared.errors)} "
                     f"(within {100 * declared.tol:g} %)")
    lines.append("  `cosim simulate --mode cosim` (energy-conserving coupling) is accurate "
                 "at 1 ms")
    return "\n".join(lines)


def _add_stability(sub):
    p = sub.add_parser(
        "stability", help="spectral radius of each co-simulation algorithm against the step",
        description="Build the linear one-step map of every co-simulation algorithm for the "
        "platform on MODEL.json (no rotor forcing) and print its spectral radius over the "
        "communication steps (rho < 1: stable).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("model", metavar="MODEL.json")
    p.add_argument("--algorithms", nargs="+", choices=list(ALGORITHMS),
                   default=list(ALGORITHMS))
    p.add_argument("--h-min", type=float, default=1e-4, help="smallest step [s]")
    p.add_argument("--h-max", type=float, default=2e-2, help="largest step [s]")
    p.add_argument("--points", type=int, default=13, help="steps, log-spaced")
    p.add_argument("--csv", metavar="FILE.csv", default=None)
    p.add_argument("--plot", metavar="FIG.png", default=None)
    _add_platform_args(p)
    p.set_defaults(func=cmd_stability)


def cmd_stability(args) -> int:
    import numpy as np

    from .stability import plot_stability, stability_map

    if not (0 < args.h_min <= args.h_max) or args.points < 1:
        raise SimulationError("need 0 < --h-min <= --h-max and --points >= 1")
    model, platform, _ = load_case(args, args.model, with_profile=False)
    steps = np.geomspace(args.h_min, args.h_max, args.points)
    sm = stability_map(model, platform, args.algorithms, steps)
    print(f"{'h [ms]':>9} " + " ".join(f"{a:>20}" for a in sm.algorithms))
    for j, h in enumerate(steps):
        print(f"{h * 1e3:9.4g} " + " ".join(f"{sm.rho[i, j]:20.6g}"
                                            for i in range(len(sm.algorithms))))
    for a in sm.algorithms:
        lim = sm.limit(a)
        print(f"{a}: stable up to h = {lim * 1e3:.4g} ms on this grid" if lim else
              f"{a}: unstable already at h = {steps[0] * 1e3:.4g} ms")
    if args.csv:
        sm.to_csv(args.csv)
        print(f"wrote {args.csv}")
    if args.plot:
        plot_stability({Path(args.model).stem: sm}, args.plot)
        print(f"wrote {args.plot}")
    return 0


# ---------------------------------------------------------------------------- run
def _add_run(sub):
    p = sub.add_parser(
        "run", help="the paper's study on the built-in data (the main job)",
        description="Half-space against stratum on bedrock (the built-in BEM-FEM tables): fit "
        "(the paper's Q^-1 P at its orders, and vector fitting), modal tables, monolithic run-up "
        "of vertical and horizontal-rocking motion, spectra, steady state from the tables, "
        "figures and one self-contained HTML report.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("-o", "--output", metavar="DIR", default="results", help="output folder")
    p.add_argument("--step", type=float, default=1e-3, help="monolithic time step [s]")
    p.add_argument("--output-step", type=float, default=5e-3,
                   help="interval of the time-history rows written [s]")
    p.add_argument("--no-cosim", action="store_true",
                   help="skip the FMUs and their co-simulation")
    _add_backend_arg(p)
    p.set_defaults(func=cmd_run)


def cmd_run(args) -> int:
    import time

    from .report import write_report
    from .study import run_study

    t0 = time.perf_counter()
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    print(f"cosim run: the paper's study, results in {out}/")
    study = run_study(out, step=args.step, output_step=args.output_step,
                      cosim=None if args.no_cosim else "vf",
                      backend=backend_from_args(args))
    page = write_report(study, out)
    print(f"wrote {page} ({time.perf_counter() - t0:.1f} s)")
    return 0


# ---------------------------------------------------------------------------- sweep
def _add_sweep(sub):
    p = sub.add_parser(
        "sweep", help="parameter study on Dask: soil stiffness, rotor, platform, run-up",
        description="Run the Cartesian product of the --vary values, one run-up per case, on "
        "a Dask cluster (a local cluster of single-threaded worker processes by default, or "
        "the scheduler at --scheduler), and write DIR/sweep.csv (one row per case as it "
        "finishes: the varied values, the peaks of w, u, phiL [m] and phi [rad], the rotor "
        "speed at each peak, the peak velocities, a status), DIR/study.json (the study's "
        "definition) and DIR/sweep.png (design charts). Running the same study again with "
        "the same DIR skips the finished cases (new values extend it; another soil, base "
        "case or limits are refused: --fresh starts over). NAME is a "
        "platform or speed-profile parameter (m_r, J_r, e_r, h_r, m_f, J_f, h_f, beta0, t_e, "
        "t_end, omega0, t_hold) or soil_stiffness: a factor alpha on the soil's shear "
        "modulus (density and Poisson's ratio kept), applied exactly to the model "
        "(K_alpha(w) = alpha K(w / sqrt(alpha))). The other options set the base case.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--soil", metavar="MODEL.json|DATASET", required=True,
                   help="soil model, or a built-in dataset (fitted by vector fitting)")
    p.add_argument("--vary", metavar="NAME=V1,V2,...|NAME=START:STOP:N", action="append",
                   required=True, help="a varied parameter (repeat for more)")
    p.add_argument("--mode", choices=["monolithic", "cosim"], default="monolithic")
    p.add_argument("--algorithm", choices=list(ALGORITHMS), default=DEFAULT_ALGORITHM,
                   help="co-simulation algorithm (--mode cosim)")
    p.add_argument("--step", type=float, default=1e-3, help="time step h [s]")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (started with "
                   "'dask scheduler' and 'dask worker ADDRESS'); default: a local cluster")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--limit-velocity", type=float, default=None, metavar="V",
                   help="mark the cases whose peak velocity of w or u exceeds V [m/s]")
    p.add_argument("--limit-displacement", type=float, default=None, metavar="D",
                   help="mark the cases whose peak displacement w or u exceeds D [m]")
    _add_allow_large(p)
    p.add_argument("--fresh", action="store_true",
                   help="start over: delete the rows, chart and study definition of an "
                   "earlier study in DIR (without it, DIR must hold nothing or the same "
                   "study: soil model, base case, varied parameters, limits)")
    p.add_argument("-o", "--output", metavar="DIR", required=True)
    _add_platform_args(p)
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> int:
    from soil_fmu.model import SoilModel

    from .sweep import PLATFORM_PARAMS, SweepError, SweepInterrupted, parse_vary, run_sweep

    varied = {}
    for spec in args.vary:
        name, values = parse_vary(spec)
        if name in varied:
            raise SweepError(f"{name} is given twice in --vary")
        varied[name] = values
    if args.profile == "table":
        raise SweepError("a sweep varies the parameters of a run-up, coast-down or constant "
                         "profile; --profile table is not supported")
    for name, lim in (("--limit-velocity", args.limit_velocity),
                      ("--limit-displacement", args.limit_displacement)):
        if lim is not None and not lim > 0:
            raise SweepError(f"{name} {lim!r} must be positive")
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers {args.workers} must be at least 1")
    from .grid import step_count

    base_steps = step_count(args.step, profile_from_args(args).t_end)  # the base case
    n_all = math.prod(len(v) for v in varied.values())
    check_run(f"this study of {n_all:.3g} cases", base_steps,
              "monolithic" if args.mode == "monolithic" else "native", cases=n_all,
              workers=args.workers or os.cpu_count() or 1, allow=args.allow_large)
    if Path(args.soil).exists() or args.soil.endswith(".json"):
        model = SoilModel.from_json(args.soil)
        source = args.soil
    else:
        from soil_fmu.fitting import FitOptions, fit_table

        ds = datasets.get(args.soil)
        model = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                          **ds.conversion).model
        source = f"builtin:{ds.name} (vector fit at the paper's orders)"
    warn_if_not_passive(model, args.soil)
    base = {k: getattr(args, k.lower()) for k in PLATFORM_PARAMS}
    base.update({"profile": args.profile, "beta0": args.beta0, "t_e": args.t_e,
                 "t_end": args.t_end, "omega0": args.omega0, "t_hold": args.t_hold,
                 "step": args.step, "mode": args.mode, "algorithm": args.algorithm})
    n_cases = n_all
    where = args.scheduler or f"a local cluster of {args.workers or os.cpu_count()} workers"
    shape = " x ".join(f"{k}: {len(v)}" for k, v in varied.items())
    print(f"cosim sweep: {n_cases} cases ({shape}) on {where}; rows in "
          f"{Path(args.output) / 'sweep.csv'}")
    limits = {"velocity": args.limit_velocity, "displacement": args.limit_displacement}
    try:
        res = run_sweep(model, base, varied, args.output, scheduler=args.scheduler,
                        workers=args.workers, limits=limits, progress=sys.stderr.isatty(),
                        fresh=args.fresh, source=source)
    except SweepInterrupted as exc:
        print(f"cosim sweep: interrupted: {exc}", file=sys.stderr)
        return 130
    print(f"ran {res.ran} cases ({res.failed} failed), skipped {res.skipped} already "
          f"finished; wrote {res.csv}" + (f" and {res.chart}" if res.chart else ""))
    over = sum(str(r.get("over_limit")) == "1" for r in res.rows)
    if over:
        print(f"{over} case(s) over the limit (column over_limit)")
    for r in res.rows:
        if r["status"] != "ok":
            print(f"  case {r['case']}: {r['status']}", file=sys.stderr)
    return 0


# ---------------------------------------------------------------------------- impedance
def _add_impedance(sub):
    p = sub.add_parser("impedance", help="impedance tables from built-in physical models",
                       description="Generate impedance tables (CSV contract) with Wolf's cone "
                       "models or the pile-group generator.")
    kinds = p.add_subparsers(dest="kind", metavar="KIND")
    fmt = argparse.ArgumentDefaultsHelpFormatter
    c = kinds.add_parser("cone", formatter_class=fmt, help="rigid disc: Wolf's cone models",
                         description="Rigid circular disc on a homogeneous half-space or on a "
                         "layer over rigid rock (cones with wave reflections): zz, hh, rr "
                         "(hr = 0), SI (omega, N/m, N m) or dimensionless (K/(G r0^n) against "
                         "a0 = Omega r0/cs).")
    c.add_argument("--G", type=float, default=5.0e7, help="shear modulus G [Pa]")
    c.add_argument("--nu", type=float, default=0.33, help="Poisson's ratio [-]")
    c.add_argument("--rho", type=float, default=1900.0, help="density [kg/m3]")
    c.add_argument("--r0", type=float, default=5.0, help="disc radius [m]")
    c.add_argument("--layer-depth", type=float, default=None,
                   help="depth H [m] of a layer on rigid rock (default: half-space)")
    c.add_argument("--zeta", type=float, default=0.05, help="hysteretic damping ratio [-]")
    c.add_argument("--no-trapped-mass", action="store_true",
                   help="nu > 1/3: leave out the trapped mass (it is an s^2 inertia; add it "
                   "to the platform instead)")
    c.add_argument("--dimensionless", action="store_true", help="write K/(G r0^n) vs a0")
    c.add_argument("--a0-max", type=float, default=2.0, help="largest a0 = Omega r0/cs [-]")
    c.add_argument("--points", type=int, default=100, help="frequencies, 0 < a0 <= a0-max")
    c.add_argument("-o", "--output", metavar="FILE.csv", required=True)
    c.add_argument("--plot", metavar="FIG.png", default=None)
    c.set_defaults(func=cmd_impedance_cone)
    g = kinds.add_parser("pile-group", formatter_class=fmt,
                         help="pile group: BDWF single piles + interaction factors",
                         description="n x m pile group under a rigid cap without cap-soil "
                         "contact, in a half-space (floating piles) or a stratum on rigid rock "
                         "(end-bearing piles): single piles as beams on a dynamic Winkler "
                         "foundation, pile-to-pile interaction by wave interaction factors "
                         "(see soil_fmu/pilegroup.py). Output K/(Es d^n) against a0 = Omega d/Vs.")
    g.add_argument("--rows", type=int, default=3, help="piles along x (load direction)")
    g.add_argument("--cols", type=int, default=3, help="piles along y")
    g.add_argument("--s-over-d", type=float, default=5.0, help="spacing / diameter [-]")
    g.add_argument("--L-over-d", type=float, default=15.0, help="pile length / diameter [-]")
    g.add_argument("--Ep-over-Es", type=float, default=1000.0, help="pile / soil modulus [-]")
    g.add_argument("--nu", type=float, default=0.4, help="soil Poisson's ratio [-]")
    g.add_argument("--rho-ratio", type=float, default=0.7, help="rho_s / rho_p [-]")
    g.add_argument("--zeta", type=float, default=0.05, help="soil hysteretic damping [-]")
    g.add_argument("--pile-damping", type=float, default=0.01, help="pile damping [-]")
    g.add_argument("--rake", type=float, default=0.0,
                   help="rake of the outer rows, outward [deg] (approximation: see docs)")
    g.add_argument("--stratum", type=float, default=None, metavar="H_OVER_D",
                   help="layer depth H/d on rigid rock, end-bearing piles (default: "
                   "half-space, floating piles)")
    g.add_argument("--a0-max", type=float, default=1.0, help="largest a0 [-]")
    g.add_argument("--points", type=int, default=100, help="frequencies, 0 < a0 <= a0-max")
    g.add_argument("-o", "--output", metavar="FILE.csv", required=True)
    g.add_argument("--plot", metavar="FIG.png", default=None)
    g.set_defaults(func=cmd_impedance_pile_group)
    p.set_defaults(func=lambda args: (p.print_help(), 0)[1])


def _grid(a0_max, points):
    import numpy as np

    if not (a0_max > 0 and points >= 2):
        raise TableError(f"need --a0-max > 0 and --points >= 2 (got {a0_max}, {points})")
    return np.linspace(a0_max / points, a0_max, points)


def _write_table(table, args, title):
    from soil_fmu.checks import check_table
    from soil_fmu.plots import plot_table

    rep = check_table(table)
    for line in rep.lines():
        print(line)
    table.to_csv(args.output)
    print(f"wrote {args.output} ({len(table)} frequencies)")
    if args.plot:
        plot_table(table, args.plot, title=title)
        print(f"wrote {args.plot}")
    return 0


def cmd_impedance_cone(args) -> int:
    from soil_fmu.cones import cone_table

    cs = (args.G / args.rho) ** 0.5 if args.G > 0 and args.rho > 0 else float("nan")
    omega = _grid(args.a0_max, args.points) * cs / args.r0
    table = cone_table(args.G, args.nu, args.rho, args.r0, omega, depth=args.layer_depth,
                       zeta=args.zeta, dimensionless=args.dimensionless,
                       include_trapped_mass=not args.no_trapped_mass)
    return _write_table(table, args, "Wolf cone model")


def cmd_impedance_pile_group(args) -> int:
    from soil_fmu.pilegroup import PileGroup, pile_group_table

    g = PileGroup(rows=args.rows, cols=args.cols, s_over_d=args.s_over_d,
                  L_over_d=args.L_over_d, Ep_over_Es=args.Ep_over_Es, nu=args.nu,
                  rho_s_over_rho_p=args.rho_ratio, zeta=args.zeta,
                  pile_damping=args.pile_damping, rake_deg=args.rake,
                  stratum_H_over_d=args.stratum)
    table = pile_group_table(g, _grid(args.a0_max, args.points))
    return _write_table(table, args, f"pile group {g.rows}x{g.cols}")


# ---------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cosim",
        description="Time-domain soil-structure interaction of rotor platforms on pile groups "
        "(Cazzani & Ruge 2013): fit frequency-dependent impedances, simulate the rotor run-up "
        "monolithically or as an FMI co-simulation, build the soil and platform FMUs.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_fit(sub)
    _add_datasets(sub)
    _add_impedance(sub)
    _add_simulate(sub)
    _add_modal(sub)
    _add_build_fmus(sub)
    _add_stability(sub)
    _add_run(sub)
    _add_sweep(sub)
    return parser


_NUMBER = re.compile(r"-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def join_negative_numbers(argv: list[str]) -> list[str]:
    """``--opt -2.5e6`` -> ``--opt=-2.5e6``: argparse takes a negative number in exponent
    notation for an option; joined, it reaches the option and its check of the value."""
    out: list[str] = []
    for tok in argv:
        if (out and _NUMBER.fullmatch(tok) and out[-1].startswith("--")
                and "=" not in out[-1]):
            out[-1] = f"{out[-1]}={tok}"
        else:
            out.append(tok)
    return out


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(join_negative_numbers(sys.argv[1:] if argv is None else argv))
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        check_outputs(args)
        return int(args.func(args) or 0)
    except Interrupted as exc:  # Ctrl-C in a co-simulation, handled between steps
        kept = getattr(exc, "kept", None)
        print(f"cosim {args.command}: {exc}" + (
            f"; the rows up to then are in {kept}" if kept else ""), file=sys.stderr)
        return 130
    except (SSIError, FileNotFoundError) as exc:  # the user's input: one line, no traceback
        kept = getattr(exc, "kept", None)
        print(f"cosim {args.command}: error: {user_message(exc)}" + (
            f" (the rows so far are in {kept})" if kept else ""), file=sys.stderr)
        return 2
    except np.linalg.LinAlgError as exc:  # the input broke a linear-algebra routine
        print(f"cosim {args.command}: error: a linear-algebra routine failed on the input "
              f"({exc}): values near the floating-point range, or a degenerate model; "
              "check the units and magnitudes of the table or model", file=sys.stderr)
        return 2
    except OSError as exc:  # a file the system refused (disk full, permissions)
        print(f"cosim {args.command}: error: {exc.filename or ''}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cosim {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug of ours: short message, traceback on request
        from ssi_kernel import sigint

        if sigint.requested():  # Ctrl-C surfaced as another error (an interrupted import)
            print(f"cosim {args.command}: interrupted", file=sys.stderr)
            return 130
        if os.environ.get("COSIM_DEBUG"):
            raise
        print(f"cosim {args.command}: internal error: {type(exc).__name__}: {exc}\n"
              "  (this is a bug; rerun with COSIM_DEBUG=1 for the traceback and report it)",
              file=sys.stderr)
        return 70


if __name__ == "__main__":
    sys.exit(main())
