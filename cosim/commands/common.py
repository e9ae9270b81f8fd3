"""What every command shares: the flags of the platform, the profile and the backend,
the check of the outputs, and the messages (library names in backquotes become flags)."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

from ssi_kernel.constants import PAPER_PLATFORM, PLATFORM_INPUTS
from ssi_kernel.errors import SSIError

#: library parameters as the messages name them (`name`), and the flags that set them
FLAGS = {"order": "--order", "method=vf": "--method vf", "allow_unstable": "--allow-unstable",
         "deflate_coupled": "--deflate-coupled", "scaling_length": "--scaling-length",
         "es": "--es", "diameter": "--diameter", "cs": "--cs", "algorithm=ecp": "--algorithm ecp",
         "step": "--step", "cosim stability": "cosim stability", "force": "--force",
         "max_error": "--max-error", "tolerance": "--tolerance",
         "response_tolerance": "--response-tolerance", "max_order": "--max-order",
         "operating_speed": "--operating-speed", "name": "--name", "fmus": "--fmus",
         "mode": "--mode", "algorithm": "--algorithm", "workers": "--workers",
         "steps": "--h-min/--h-max/--points", "allow_large": "--allow-large",
         "limit_velocity": "--limit-velocity", "soil": "--soil",
         "limit_displacement": "--limit-displacement"}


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
    for attr in ("output", "plot", "csv", "markdown", "campbell", "trace_fmi"):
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
        if attr in ("plot", "campbell") and p.suffix.lower().lstrip(".") not in PLOT_FORMATS:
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


def add_platform_args(p, profile: bool = True):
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


def add_allow_large(p):
    p.add_argument("--allow-large", action="store_true",
                   help="run even if the estimated work is above an hour or the rows above "
                   "5 GB (or the free disk space); without it such a run is refused with "
                   "the estimate (see cosim/budget.py)")


def add_backend_arg(p):
    p.add_argument("--backend", choices=["auto", "native", "python"], default="auto",
                   help="FMU implementation: native (C, ME and CS, no Python needed by the "
                   "importing tool; needs a C compiler to build), python (pythonfmu; the "
                   "importer must embed Python with numpy) or auto (native when a C "
                   "compiler is found, else python with a note)")


def backend_from_args(args) -> str:
    """The FMU backend of ``--backend``; prints the note when auto falls back to python."""
    from ..fmubuild import resolve_backend

    backend, note = resolve_backend(getattr(args, "backend", "auto"))
    if note:
        print(note, file=sys.stderr)
    return backend


def add_platform_file_arg(p):
    p.add_argument("--platform", metavar="FILE.json", default=None,
                   help="a six-DOF rigid platform (foundation and rotor, SI units, from the "
                   "base point B; keys in docs/contracts.md, 'Platform file'); not with the "
                   "planar platform's flags")


def changed_platform_flags(args) -> list[str]:
    """The planar platform's flags that differ from the paper's values."""
    return ["--" + n.lower().replace("_", "-") for n in PLATFORM_INPUTS
            if getattr(args, n.lower(), PAPER_PLATFORM[n][0]) != PAPER_PLATFORM[n][0]]


def platform_from_args(args, L: float):
    """The planar :class:`~ssi_kernel.platform.Platform` of the flags, or with
    ``--platform FILE`` the :class:`~ssi_kernel.rigid_platform.RigidPlatform` of the
    file (refused beside changed planar flags)."""
    from ssi_kernel.platform import Platform

    path = getattr(args, "platform", None)
    if path:
        from ssi_kernel.rigid_platform import PlatformFileError, RigidPlatform

        changed = changed_platform_flags(args)
        if changed:
            raise PlatformFileError(f"--platform {path} and {', '.join(changed)} together: "
                                    "the file describes the whole platform; give one or "
                                    "the other")
        return RigidPlatform.from_file(path)
    return Platform(m_r=args.m_r, J_r=args.j_r, e_r=args.e_r, h_r=args.h_r, m_f=args.m_f,
                    J_f=args.j_f, h_f=args.h_f, L=L)


def profile_from_args(args):
    from ssi_kernel.speed import profile_from_options

    return profile_from_options(args.profile, beta0=args.beta0, t_e=args.t_e,
                                t_end=args.t_end, omega0=args.omega0, t_hold=args.t_hold,
                                speed_table=args.speed_table)


def add_model_arg(p, name: str = "model"):
    p.add_argument(name, metavar="MODEL.json")


def warn(lines) -> None:
    """Print warnings on stderr, each behind WARNING:."""
    for line in lines:
        print(f"WARNING: {user_message(line)}", file=sys.stderr)
