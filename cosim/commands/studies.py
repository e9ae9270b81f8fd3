"""``cosim run`` (the paper's study) and ``cosim sweep`` (a parameter study on Dask):
the work is :func:`cosim.api.study` and :func:`cosim.api.sweep`."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import api
from ..master import ALGORITHMS, DEFAULT_ALGORITHM
from .common import (
    add_allow_large,
    add_backend_arg,
    add_platform_args,
    add_platform_file_arg,
    platform_from_args,
    warn,
)


def add(sub):
    _add_run(sub)
    _add_sweep(sub)


def _add_run(sub):
    p = sub.add_parser(
        "run", help="the paper's study on the built-in data (the main job)",
        description="Half-space against stratum on bedrock (the built-in BEM-FEM tables): fit "
        "(the paper's Q^-1 P at its orders, and vector fitting), modal tables, monolithic run-up "
        "of vertical and horizontal-rocking motion, spectra, steady state from the tables, "
        "the FMUs' co-simulation against the converged reference; beside it the six-DOF "
        "study (the group's six-DOF tables, the rotor off the centre and its axis turned: "
        "modes, Campbell diagram, run-up, co-simulation); figures and one self-contained "
        "HTML report.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("-o", "--output", metavar="DIR", default="results", help="output folder")
    p.add_argument("--step", type=float, default=1e-3, help="monolithic time step [s]")
    p.add_argument("--output-step", type=float, default=5e-3,
                   help="interval of the time-history rows written [s]")
    p.add_argument("--no-cosim", action="store_true",
                   help="skip the FMUs and their co-simulation")
    p.add_argument("--no-six-dof", action="store_true",
                   help="skip the six-DOF study (the BEM-FEM group in six DOFs with the "
                   "rotor off the centre and turned: modes, Campbell diagram, run-up, the "
                   "six-DOF FMUs' co-simulation)")
    p.add_argument("--platform", metavar="FILE.json", default=None,
                   help="the six-DOF study's platform (keys in docs/contracts.md, 'Platform "
                   "file'; default: the paper's with the rotor at (1, 0.5, 5) m and its axis "
                   "turned 30 degrees); its polar inertia, if any, is the Campbell diagram's")
    add_backend_arg(p)
    p.set_defaults(func=cmd_run)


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
        "(K_alpha(w) = alpha K(w / sqrt(alpha))). A six-DOF soil model's platform is the "
        "--platform file's (default the paper's in six DOFs), varied by the file's dotted "
        "keys (rotor.position.x, rotor.eccentricity, rotor.polar_inertia, rotor.axis_angle "
        "[deg], foundation.mass, foundation.inertia.xx, ...: docs/contracts.md), its rows the "
        "peaks of ux, uy, uz [m] and rx, ry, rz [rad]. The other options set the base case.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--soil", metavar="MODEL.json|DATASET", required=True,
                   help="soil model, or a built-in dataset (fitted by vector fitting at the "
                   "paper's orders; a six-DOF one by its default fit)")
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
                   help="mark the cases whose peak velocity of w or u (six DOFs: ux, uy or "
                   "uz) exceeds V [m/s]")
    p.add_argument("--limit-displacement", type=float, default=None, metavar="D",
                   help="mark the cases whose peak displacement w or u (six DOFs: ux, uy or "
                   "uz) exceeds D [m]")
    add_allow_large(p)
    p.add_argument("--fresh", action="store_true",
                   help="start over: delete the rows, chart and study definition of an "
                   "earlier study in DIR (without it, DIR must hold nothing or the same "
                   "study: soil model, base case, varied parameters, limits)")
    p.add_argument("-o", "--output", metavar="DIR", required=True)
    add_platform_args(p)
    add_platform_file_arg(p)
    p.set_defaults(func=cmd_sweep)


def cmd_run(args) -> int:
    from ssi_kernel.rigid_platform import RigidPlatform

    t0 = time.perf_counter()
    out = Path(args.output)
    platform = RigidPlatform.from_file(args.platform) if args.platform else None
    print(f"cosim run: the paper's study, results in {out}/")
    _, page = api.study(out, step=args.step, output_step=args.output_step,
                        cosim=not args.no_cosim, backend=args.backend,
                        six_dof=not args.no_six_dof, platform=platform,
                        platform_source=args.platform or "", log=lambda line: print(line))
    print(f"wrote {page} ({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_sweep(args) -> int:
    import os

    from ..sweep import PLATFORM_PARAMS, SweepError, SweepInterrupted, parse_vary

    varied = {}
    for spec in args.vary:
        name, values = parse_vary(spec)
        if name in varied:
            raise SweepError(f"{name} is given twice in --vary")
        varied[name] = values
    base = {k: getattr(args, k.lower()) for k in PLATFORM_PARAMS}
    base.update({"profile": args.profile, "beta0": args.beta0, "t_e": args.t_e,
                 "t_end": args.t_end, "omega0": args.omega0, "t_hold": args.t_hold,
                 "step": args.step, "mode": args.mode, "algorithm": args.algorithm})
    limits = {"velocity": args.limit_velocity, "displacement": args.limit_displacement}
    n_cases = 1
    for v in varied.values():
        n_cases *= len(v)
    where = args.scheduler or f"a local cluster of {args.workers or os.cpu_count()} workers"
    shape = " x ".join(f"{k}: {len(v)}" for k, v in varied.items())
    platform = platform_from_args(args, 1.0) if args.platform else None  # checked first
    if Path(args.soil).exists() or args.soil.endswith(".json"):
        model = api.load_model(args.soil)
        warn(api.passivity_warnings(model, args.soil))
    print(f"cosim sweep: {n_cases} cases ({shape}) on {where}; rows in "
          f"{Path(args.output) / 'sweep.csv'}")
    try:
        res = api.sweep(args.soil, varied, args.output, base=base, platform=platform,
                        scheduler=args.scheduler,
                        workers=args.workers, limits=limits, fresh=args.fresh,
                        allow_large=args.allow_large, progress=sys.stderr.isatty())
    except SweepInterrupted as exc:
        print(f"cosim sweep: interrupted: {exc}", file=sys.stderr)
        return 130
    warn(res.warnings)
    print(f"ran {res.ran} cases ({res.failed} failed), skipped {res.skipped} already "
          f"finished; wrote {res.csv}" + (f" and {res.chart}" if res.chart else ""))
    over = sum(str(r.get("over_limit")) == "1" for r in res.rows)
    if over:
        print(f"{over} case(s) over the limit (column over_limit)")
    for r in res.rows:
        if r["status"] != "ok":
            print(f"  case {r['case']}: {r['status']}", file=sys.stderr)
    return 0
