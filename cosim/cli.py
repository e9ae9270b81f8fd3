"""Command-line interface: ``cosim <command> --help`` explains each command.

The commands live in :mod:`cosim.commands` (argparse and printing); the work they do is the
public API :mod:`cosim.api`.  This module builds the parser and maps errors to exit codes:
0 done, 2 a user error (one line, no traceback), 70 a bug of ours, 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import re
import sys

import numpy as np

from ssi_kernel.errors import SSIError

from .commands import GROUPS
from .commands.common import check_outputs, user_message
from .interrupt import Interrupted
from .phases import reporting

__all__ = ["main", "build_parser", "user_message"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cosim",
        description="Time-domain soil-structure interaction of rotor platforms on pile groups "
        "(Cazzani & Ruge 2013): fit frequency-dependent impedances, simulate the rotor run-up "
        "monolithically or as an FMI co-simulation, build the soil and platform FMUs. The same "
        "from Python: cosim.api.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for group in GROUPS:
        group.add(sub)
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
        with reporting(sys.stderr):  # the phases' feedback (cosim.phases)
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
        where = f"{exc.filename}: " if exc.filename else "(the system named no file) "
        print(f"cosim {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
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
