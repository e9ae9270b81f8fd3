"""``cosim build-fmus``: the soil and platform FMUs and the SSP (the work is
:func:`cosim.api.build_fmus`)."""

from __future__ import annotations

import argparse
import sys

from ssi_kernel.constants import PORT_OF_DOF

from .. import api
from .common import (
    add_backend_arg,
    add_platform_args,
    add_platform_file_arg,
    platform_from_args,
    profile_from_args,
    warn,
)


def add(sub):
    p = sub.add_parser(
        "build-fmus", help="build the soil and rotor-platform FMUs and the SSP",
        description="Write DIR/SoilImpedance.fmu (the soil model with its internal states, "
        "from MODEL.json), DIR/RotorPlatform.fmu (the rigid rotor platform; the platform "
        "options below become its parameters' start values) and DIR/system.ssp (SSP 1.0: both "
        "FMUs, their connections and parameters). The native FMUs (the default when a C "
        "compiler is found) are FMI 2.0 Model Exchange and Co-Simulation FMUs in C for any "
        "FMI 2.0 importer, which needs no Python (tested: fmpy, libcosim, OMSimulator, "
        "fmusim, a bare C host): ports w, u [m], phi [rad], forces f_w, f_u [N] and the "
        "moment f_phi [N m]; they carry their C sources and build description. The default "
        "experiment's step and the SSP's step annotations are the largest round step at "
        "which a plain importer (Jacobi, zero-order hold: fmpy simulate_ssp, libcosim, "
        "OMSimulator) keeps the run-up's peaks within 1 % of the exact ones; the largest "
        "stable step is printed as well. Pass the step and the stop time to fmpy and "
        "OMSimulator: neither reads them from the SSP.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--soil", metavar="MODEL.json", required=True)
    p.add_argument("-o", "--output", metavar="DIR", required=True)
    add_backend_arg(p)
    p.add_argument("--name", default=None, metavar="NAME",
                   help="modelIdentifier of the native soil FMU (a C identifier; the "
                   "platform gets NAME_Platform); default: SoilImpedance_<hash of the model>")
    add_platform_args(p)
    add_platform_file_arg(p)
    p.set_defaults(func=cmd_build_fmus)


def cmd_build_fmus(args) -> int:
    model = api.load_model(args.soil)
    warn(api.passivity_warnings(model, args.soil) + api.locked_dof_warnings(model, args.soil))
    built = api.build_fmus(model, args.output,
                           platform=platform_from_args(args, model.scaling_length),
                           profile=profile_from_args(args), backend=args.backend,
                           name=args.name)
    for note in built.notes:
        print(note, file=sys.stderr)
    for path, problems in built.problems.items():
        state = "valid" if not problems else "PROBLEMS: " + "; ".join(problems)
        print(f"wrote {path} ({built.backend}; fmpy.validate_fmu: {state})")
    print(f"wrote {built.ssp}")
    if built.declared is None:  # a spinning rotor: no accuracy analysis
        print(f"plain Jacobi importers are stable up to h = {built.critical_step * 1e3:.3g} "
              "ms on this model")
        return 0
    print(describe_declared_step(built.declared, built.critical_step,
                                 profile_from_args(args).t_end))
    if not built.declared.h:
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
