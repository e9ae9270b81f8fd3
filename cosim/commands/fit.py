"""``cosim fit``, ``cosim datasets``, ``cosim dataset``, ``cosim impedance``: tables and
fits (the work is :func:`cosim.api.read_table` and :func:`cosim.api.fit`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from soil_fmu import datasets
from soil_fmu.matrix_table import MatrixTable
from soil_fmu.pade import FitError
from soil_fmu.tables import TableError

from .. import api
from .common import (
    add_platform_args,
    add_platform_file_arg,
    changed_platform_flags,
    platform_from_args,
    warn,
)


def add(sub):
    _add_fit(sub)
    _add_datasets(sub)
    _add_impedance(sub)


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
    p.add_argument("--symmetry", choices=["none", "xz-yz"], default="none",
                   help="xz-yz: a six-DOF table of a group symmetric under a quarter turn "
                   "about z (a square group) that gives the x-z entries and torsion only; "
                   "completed by uy_uy = ux_ux, rx_rx = ry_ry, rx_uy = -ry_ux, uy_rx = -ux_ry")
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
    p.add_argument("--loss-factor", "--hysteretic-damping", dest="loss_factor", type=float,
                   default=0.0, metavar="ETA",
                   help="extra hysteretic soil damping as a loss factor: Es* = Es (1 + i ETA) "
                   "(the paper's zeta; ETA = 2 zeta in terms of the damping ratio zeta of "
                   "'cosim impedance ... --zeta', whose tables are K (1 + 2 i zeta)); "
                   "--hysteretic-damping is its former name, same meaning")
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
    p.add_argument("--keep-damping-from", type=float, default=None, metavar="F",
                   help="vf: hold the table's loss factor Im K / Re K from F [Hz] to its top "
                   "row (within 10 %%) by relaxation terms spread over that band, passive "
                   "by construction; causality then makes Re K drift (equal to the table's "
                   "at F, above it higher, below it lower down to K(0)): the report gives "
                   "the drift. Default: keep K(0) from the table and give the damping up "
                   "below the frequency the report names (e.g. 0.01-0.1 for wind and "
                   "wave loads)")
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
    add_platform_args(p, profile=False)
    add_platform_file_arg(p)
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


def plot_response_check(result, path) -> Path:
    """The figure of the fit report's response check (the platform's steady-state
    unbalance response from the table and from the model): ``FIG_response.png`` beside
    the fit's figure ``path``."""
    from ..spectra import plot_response_check as plot

    conv = result.conversion or {}
    si = result.table if result.table.frequency_name == "omega" else \
        result.table.to_si(conv.get("es"), conv.get("diameter"), conv.get("cs"))
    path = Path(path)
    fig = path.with_name(path.stem + "_response" + path.suffix)
    from soil_fmu.fitreport import platform_name

    six = result.six_dof
    plot(si, result.model, result.options.response_platform(six), fig,
         f"steady-state unbalance response of {platform_name(result.options, six)}",
         check=result.response_check())
    return fig


def cmd_fit(args) -> int:
    from soil_fmu.fitreport import plot_family, plot_fit

    table = api.read_table(args.data, es=args.es, diameter=args.diameter, cs=args.cs,
                           symmetry=args.symmetry)
    warn(table.warnings)
    for line in table.checks.lines():
        print(line)
    six = isinstance(table.table, MatrixTable) and not table.table.is_planar()
    if six and changed_platform_flags(args):
        raise FitError(f"{', '.join(changed_platform_flags(args))}: the planar platform's "
                       f"flags do not describe a platform for the six-DOF table {args.data}; "
                       "its response check takes --platform FILE.json")
    if args.platform and not six:
        raise FitError(f"--platform {args.platform}: a platform file is for a six-DOF "
                       f"table's response check; {args.data} is planar (w, u, phi), whose "
                       "check takes the planar platform's flags (--m-r ... --h-f)")
    fit = api.fit(table, method=args.method, order=getattr(args, "order", None),
                  order_vertical=getattr(args, "order_vertical", None),
                  order_horizontal=getattr(args, "order_horizontal", None),
                  tolerance=args.tolerance, response_tolerance=args.response_tolerance,
                  max_order=args.max_order, scaling_length=args.scaling_length,
                  hysteretic_damping=args.loss_factor,
                  symmetrize=not args.no_symmetrize, deflate=not args.no_deflate,
                  refit=args.refit, enforce_passivity=not args.no_passivity_enforcement,
                  weighting=args.weighting, free_limits=args.free_limits,
                  keep_damping_from=args.keep_damping_from,
                  operating_speed=args.operating_speed,
                  platform=platform_from_args(args, args.scaling_length),
                  max_error=args.max_error, force=args.force,
                  allow_unstable=args.allow_unstable, allow_large=args.allow_large,
                  progress=sys.stderr.isatty(), symmetry=args.symmetry)
    print(fit.report())
    warn(f"{w} (written because of --force)" for w in fit.warnings[len(table.warnings):])
    fit.save(args.output)
    model = fit.model
    print(f"\nwrote {args.output} ({model.n_states} states, dofs {model.dofs})")
    if args.plot:
        plot_fit(fit.result, args.plot)
        print(f"wrote {args.plot}")
        if set(model.dofs) == {"w", "u", "phiL"} or six:
            print(f"wrote {plot_response_check(fit.result, args.plot)}")
        else:
            print(f"not written: {Path(args.plot).stem}_response{Path(args.plot).suffix} "
                  f"(the response check's figure takes the planar model's three DOFs w, u, "
                  f"phiL; this one has {', '.join(model.dofs)}: the report gives its peaks)")
        fam = Path(args.plot).with_name(Path(args.plot).stem + "_family"
                                        + Path(args.plot).suffix)
        if plot_family(fit.result, fam):
            print(f"wrote {fam}")
    return 0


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
    from soil_fmu.plots import plot_matrix_table, plot_table

    ds = datasets.get(args.name)
    table = ds.load()
    table.to_csv(args.output)
    print(f"wrote {args.output} ({len(table)} frequencies, {_contents(table)})")
    if args.plot:
        plot = plot_matrix_table if ds.six_dof else plot_table
        plot(table, args.plot, title=f"{ds.name}: {ds.description}")
        print(f"wrote {args.plot}")
    return 0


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
    c.add_argument("--zeta", type=float, default=0.05,
                   help="hysteretic damping ratio zeta [-]: the cone's stiffness times "
                   "(1 + 2 i zeta), a loss factor 2 zeta ('cosim fit --loss-factor' takes "
                   "the loss factor)")
    c.add_argument("--no-trapped-mass", action="store_true",
                   help="nu > 1/3: leave out the trapped mass (it is an s^2 inertia; add it "
                   "to the platform instead)")
    c.add_argument("--dimensionless", action="store_true", help="write K/(G r0^n) vs a0")
    _add_table_options(c, "all six DOFs (ux, uy, uz, rx, ry, rz, torsion included) in the "
                       "six-DOF columns <row>_<col>_re/_im, instead of the planar zz, hh, rr",
                       2.0, "largest a0 = Omega r0/cs [-]")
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
    g.add_argument("--zeta", type=float, default=0.05,
                   help="soil hysteretic damping ratio zeta [-]: the soil springs times "
                   "(1 + 2 i zeta), a loss factor 2 zeta ('cosim fit --loss-factor' takes "
                   "the loss factor)")
    g.add_argument("--pile-damping", type=float, default=0.01,
                   help="pile damping ratio [-]: Ep (1 + 2 i zeta_p)")
    g.add_argument("--rake", type=float, default=0.0,
                   help="rake of the outer rows, outward [deg] (approximation: see docs)")
    g.add_argument("--stratum", type=float, default=None, metavar="H_OVER_D",
                   help="layer depth H/d on rigid rock, end-bearing piles (default: "
                   "half-space, floating piles)")
    _add_table_options(g, "all six DOFs (the y pair and torsion too, see "
                       "soil_fmu/pilegroup6.py) in the six-DOF columns <row>_<col>_re/_im",
                       1.0, "largest a0 [-]")
    g.set_defaults(func=cmd_impedance_pile_group)
    p.set_defaults(func=lambda args: (p.print_help(), 0)[1])


def _add_table_options(p, six_dof_help: str, a0_max: float, a0_help: str) -> None:
    """The options both table generators share: six DOFs, the grid, the output files."""
    p.add_argument("--six-dof", action="store_true", help=six_dof_help)
    p.add_argument("--a0-max", type=float, default=a0_max, help=a0_help)
    p.add_argument("--points", type=int, default=100, help="frequencies, 0 < a0 <= a0-max")
    p.add_argument("-o", "--output", metavar="FILE.csv", required=True)
    p.add_argument("--plot", metavar="FIG.png", default=None)


def _grid(a0_max, points):
    import numpy as np

    if not (a0_max > 0 and points >= 2):
        raise TableError(f"need --a0-max > 0 and --points >= 2 (got {a0_max}, {points})")
    return np.linspace(a0_max / points, a0_max, points)


def _contents(table) -> str:
    """What a table holds, for messages: its components, or its six-DOF blocks."""
    from soil_fmu.matrix_table import MatrixTable

    if isinstance(table, MatrixTable):
        return "blocks " + ", ".join("{" + ", ".join(b) + "}" for b in table.blocks())
    return "components " + ", ".join(table.components)


def _write_table(table, args, title):
    from soil_fmu.checks import check_matrix_table, check_table
    from soil_fmu.matrix_table import MatrixTable
    from soil_fmu.plots import plot_matrix_table, plot_table

    six = isinstance(table, MatrixTable)
    rep = check_matrix_table(table) if six else check_table(table)
    for line in rep.lines():
        print(line)
    table.to_csv(args.output)
    print(f"wrote {args.output} ({len(table)} frequencies, {_contents(table)})")
    if args.plot:
        (plot_matrix_table if six else plot_table)(table, args.plot, title=title)
        print(f"wrote {args.plot}")
    return 0


def cmd_impedance_cone(args) -> int:
    from soil_fmu.cones import cone_matrix_table, cone_table

    cs = (args.G / args.rho) ** 0.5 if args.G > 0 and args.rho > 0 else float("nan")
    omega = _grid(args.a0_max, args.points) * cs / args.r0
    make = cone_matrix_table if args.six_dof else cone_table
    table = make(args.G, args.nu, args.rho, args.r0, omega, depth=args.layer_depth,
                 zeta=args.zeta, dimensionless=args.dimensionless,
                 include_trapped_mass=not args.no_trapped_mass)
    return _write_table(table, args, "Wolf cone model")


def cmd_impedance_pile_group(args) -> int:
    from soil_fmu.pilegroup import PileGroup, pile_group_table
    from soil_fmu.pilegroup6 import pile_group_matrix_table

    g = PileGroup(rows=args.rows, cols=args.cols, s_over_d=args.s_over_d,
                  L_over_d=args.L_over_d, Ep_over_Es=args.Ep_over_Es, nu=args.nu,
                  rho_s_over_rho_p=args.rho_ratio, zeta=args.zeta,
                  pile_damping=args.pile_damping, rake_deg=args.rake,
                  stratum_H_over_d=args.stratum)
    make = pile_group_matrix_table if args.six_dof else pile_group_table
    table = make(g, _grid(args.a0_max, args.points))
    return _write_table(table, args, f"pile group {g.rows}x{g.cols}")
