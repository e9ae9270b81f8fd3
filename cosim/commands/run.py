"""``cosim simulate``, ``cosim modal``, ``cosim stability``: runs of the platform on a soil
model (the work is :func:`cosim.api.simulate`, :func:`cosim.api.modal`,
:func:`cosim.api.stability`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ssi_kernel.constants import DOF6_ORDER

from .. import api
from ..master import ALGORITHMS, DEFAULT_ALGORITHM
from ..results import physical
from .common import (
    add_allow_large,
    add_backend_arg,
    add_platform_args,
    add_platform_file_arg,
    backend_from_args,
    platform_from_args,
    profile_from_args,
    warn,
)


def add(sub):
    _add_simulate(sub)
    _add_modal(sub)
    _add_stability(sub)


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
    add_backend_arg(p)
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
    add_allow_large(p)
    p.add_argument("--trace-fmi", metavar="FILE", default=None,
                   help="--mode cosim: write every FMI call of both FMUs to FILE, one line "
                   "each (the function, its arguments, the status), to compare a host of "
                   "your own with; the run goes through fmpy's wrappers, slower")
    p.add_argument("-o", "--output", metavar="RESULT.csv", required=True)
    add_platform_args(p)
    add_platform_file_arg(p)
    p.set_defaults(func=cmd_simulate)


def _add_modal(sub):
    p = sub.add_parser(
        "modal", help="modal table of the coupled system (like the paper's Tables 1-4)",
        description="Eigenvalues alpha + i beta, |lambda|, damping nu = -alpha/|lambda| and the "
        "significant left-eigenvector components (>= 10 % of the largest, 1-based, decreasing; "
        "states [w, v_z, z...] vertical, [v_x, omega_y L, u, phiL, z...] horizontal-rocking) of "
        "the platform on MODEL.json.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("model", metavar="MODEL.json")
    p.add_argument("--csv", metavar="FILE.csv", default=None, help="write the rows as CSV")
    p.add_argument("--markdown", metavar="FILE.md", default=None, help="write Markdown tables")
    p.add_argument("--deflate-coupled", action="store_true",
                   help="shift unstable coupled eigenvalues (marked with *)")
    p.add_argument("--speed", type=float, default=None, metavar="OMEGA",
                   help="six DOFs with a spinning rotor (polar_inertia > 0): the rotor speed "
                   "[rad/s] of the tables (default 180, the paper's top speed)")
    p.add_argument("--campbell", metavar="FIG.png", default=None,
                   help="six DOFs: the Campbell diagram (modes against the rotor speed, "
                   "0 .. --campbell-max, the synchronous line and the critical speeds) as "
                   "FIG.png, its numbers as FIG.csv")
    p.add_argument("--campbell-max", type=float, default=200.0, metavar="OMEGA",
                   help="top speed of the Campbell diagram [rad/s]")
    add_platform_args(p)
    add_platform_file_arg(p)
    p.set_defaults(func=cmd_modal)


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
    add_platform_args(p)
    add_platform_file_arg(p)
    p.set_defaults(func=cmd_stability)


def cmd_simulate(args) -> int:
    model = api.load_model(args.soil, allow_unstable=args.allow_unstable_soil)
    platform = platform_from_args(args, model.scaling_length)
    profile = profile_from_args(args)
    output_step = args.output_step
    if output_step is None:
        output_step = api.default_output_step(args.step)
    backend = "auto" if args.fmus or args.mode != "cosim" else backend_from_args(args)
    est = api.estimate_run(args.step, profile.t_end, args.mode, backend, output_step,
                           model=model, platform=platform, profile=profile)
    if est["seconds"] > 10:
        print(f"estimate: {est['steps']:.3g} steps, about {est['seconds']:.0f} s, "
              f"{est['bytes'] / 1e6:.3g} MB of rows", file=sys.stderr)
    early = (api.passivity_warnings(model, args.soil)
             + api.locked_dof_warnings(model, args.soil)
             + api.band_warnings(model, profile.max_speed(), "the rotor", args.soil))
    warn(early)  # before a long run
    sim = api.simulate(model, platform=platform, profile=profile, mode=args.mode,
                       step=args.step, output_step=output_step, algorithm=args.algorithm,
                       fmus=args.fmus, backend=backend, output=args.output,
                       deflate_coupled=args.deflate_coupled,
                       allow_unstable_soil=args.allow_unstable_soil,
                       allow_large=args.allow_large, progress=sys.stderr.isatty(),
                       source=args.soil, trace_fmi=args.trace_fmi)
    res = sim.run
    if sim.cosim is not None:
        c = sim.cosim
        print(f"co-simulation '{c.algorithm}', {c.seconds:.2f} s wall time "
              f"({c.seconds / (profile.t_end / args.step) * 1e6:.1f} us per step); interface "
              f"energy residual {c.energy_residual:.4g} J (rotor work {c.rotor_work:.4g} J)")
    warn(w for w in sim.warnings if w not in early)
    if args.trace_fmi:
        print(f"wrote {args.trace_fmi} (the FMI calls of both FMUs)")
    print(f"{profile.describe()}; step {args.step:g} s; wrote {args.output} ({len(res.t)} rows)")
    for d in res.dofs:
        name, value, unit = physical(d, res.peaks[d], model.scaling_length)
        print(f"  peak |{name}| = {value:.4e} {unit} at t = {res.peak_times[d]:.3f} s "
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
                name, value, unit = physical(d, abs(res.q[k, i]), model.scaling_length)
                print(f"    |{name}| = {value:.4e} {unit} at t = {res.t[k]:.3f} s "
                      f"(omega_r = {float(profile.speed(res.t[k])):.2f} rad/s)")
    if res.meta.get("deflated_coupled"):
        print(f"  deflated {len(res.meta['deflated_coupled'])} coupled eigenvalue(s)")
    return 0


def cmd_modal(args) -> int:
    from ..modal import write_tables_csv

    model = api.load_model(args.model)
    platform = platform_from_args(args, model.scaling_length)
    six = model.dofs[0] in DOF6_ORDER
    if args.campbell and not six:
        raise api.SSIError("--campbell: the Campbell diagram is for a six-DOF model (its "
                           "rotor's gyroscopic terms); a planar model's modes do not move "
                           "with the speed")
    if args.campbell_max <= 0:
        raise api.SSIError(f"--campbell-max {args.campbell_max:g} must be a positive speed "
                           "[rad/s]")
    tables = api.modal(model, platform=platform, deflate_coupled=args.deflate_coupled,
                       speed=args.speed)
    text = "\n\n".join(t.markdown() for t in tables)
    if tables and tables[0].speed is not None:
        text = (f"rotor speed {tables[0].speed:g} rad/s (the gyroscopic terms of the "
                "spinning rotor; --speed sets it)\n\n" + text)
    print(text)
    warn(api.locked_dof_warnings(model, args.model))
    warn(api.modal_band_warnings(model, tables, args.model))
    if tables and tables[0].speed is not None:
        warn(api.band_warnings(model, tables[0].speed, "the modes' rotor speed", args.model))
    if args.campbell:
        cb = api.campbell(model, platform=platform,
                          speeds=np.linspace(0.0, args.campbell_max, 201))
        fig = Path(args.campbell)
        warn(api.band_warnings(model, args.campbell_max, "the Campbell diagram",
                               args.model))
        cb.plot(fig, f"Campbell diagram of {Path(args.model).name}")
        cb.to_csv(fig.with_suffix(".csv"))
        crit = ", ".join(f"{w:.2f}" for w, _ in cb.critical) or "none"
        print(f"\ncritical speeds (a mode on the synchronous line) up to "
              f"{args.campbell_max:g} rad/s: {crit}")
        print(f"wrote {fig} and {fig.with_suffix('.csv')}")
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


def cmd_stability(args) -> int:
    from ..grid import SimulationError
    from ..stability import plot_stability

    if not (0 < args.h_min <= args.h_max) or args.points < 1:
        raise SimulationError("need 0 < --h-min <= --h-max and --points >= 1")
    model = api.load_model(args.model)
    steps = np.geomspace(args.h_min, args.h_max, args.points)
    sm = api.stability(model, platform=platform_from_args(args, model.scaling_length),
                       algorithms=args.algorithms, steps=steps)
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
