"""Command-line interface: ``cosim <command> --help`` explains each command."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from soil_fmu import datasets
from soil_fmu.checks import check_table
from soil_fmu.deflation import DeflationError
from soil_fmu.model import ModelError
from soil_fmu.pade import FitError
from soil_fmu.tables import TableError, read_table

#: errors that are the user's input, reported in one line without a traceback
USER_ERRORS: list[type[BaseException]] = [TableError, ModelError, FitError, DeflationError,
                                          FileNotFoundError]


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
    p.add_argument("--method", choices=["pade", "vf"], default="pade",
                   help="pade: the paper's Q^-1 P least squares with deflation of unstable "
                   "modes; vf: vector fitting, stable by construction, passivity enforced")
    p.add_argument("--order", type=int, default=None,
                   help="order M (denominator degree; M states per DOF). Default: the paper's "
                   "order for built-in paper cases (8 vertical half-space, else 7), else 7")
    p.add_argument("--order-vertical", type=int, default=None, help="order of the zz block")
    p.add_argument("--order-horizontal", type=int, default=None,
                   help="order of the horizontal-rocking block")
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
    p.add_argument("--allow-unstable", action="store_true",
                   help="write the model even if it is unstable (you will get an unstable "
                   "simulation)")
    p.add_argument("--plot", metavar="FIG.png", default=None,
                   help="figure like the paper's Figs. 3-6 (data lines, model dots)")
    p.set_defaults(func=cmd_fit)


def fit_from_args(args):
    from soil_fmu.fitting import FitOptions, fit_table

    table, ds = resolve_table(args.data)
    conv = {"es": args.es, "diameter": args.diameter, "cs": args.cs}
    if ds is not None:
        conv = {k: (v if v is not None else ds.conversion[k]) for k, v in conv.items()}
    order = args.order
    if order is None:
        order = dict(ds.paper_order) if ds is not None and ds.paper_order else 7
    if not isinstance(order, dict):
        order = {"w": order, "u": order, "phiL": order}
    if args.order_vertical is not None:
        order["w"] = args.order_vertical
    if args.order_horizontal is not None:
        order["u"] = order["phiL"] = args.order_horizontal
    order.setdefault("phiL", order.get("u", 7))
    checks = check_table(table)
    opts = FitOptions(method=args.method, order=order, scaling_length=args.scaling_length,
                      symmetrize=not args.no_symmetrize, deflate=not args.no_deflate,
                      enforce_passivity=not args.no_passivity_enforcement,
                      allow_unstable=args.allow_unstable, refit_after_deflation=args.refit)
    result = fit_table(table, opts, hysteretic_damping=args.hysteretic_damping, **conv)
    result.model.metadata["checks"] = {"errors": checks.errors, "warnings": checks.warnings}
    return result, checks


def cmd_fit(args) -> int:
    from soil_fmu.fitreport import format_report, plot_fit

    result, checks = fit_from_args(args)
    for line in checks.lines():
        print(line)
    print(format_report(result))
    result.model.to_json(args.output)
    print(f"\nwrote {args.output} ({result.model.n_states} states, dofs {result.model.dofs})")
    if args.plot:
        plot_fit(result, args.plot)
        print(f"wrote {args.plot}")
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
    for hook in EXTRA_COMMANDS:
        hook(sub)
    return parser


#: further sub-command registrations (filled by other modules of this package)
EXTRA_COMMANDS: list = []


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except tuple(USER_ERRORS) as exc:
        print(f"cosim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cosim {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug of ours: short message, traceback on request
        if os.environ.get("COSIM_DEBUG"):
            raise
        print(f"cosim {args.command}: internal error: {type(exc).__name__}: {exc}\n"
              "  (this is a bug; rerun with COSIM_DEBUG=1 for the traceback and report it)",
              file=sys.stderr)
        return 70


if __name__ == "__main__":
    sys.exit(main())
