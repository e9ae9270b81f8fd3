"""The ``cosim`` command's entry point, light enough that Ctrl-C while the program is
still importing its modules is a clean interrupt (exit 130) instead of a traceback."""

from __future__ import annotations

import sys


def main() -> int:
    """Import the command line and run it; see :func:`cosim.cli.main`."""
    try:
        from cosim.cli import main as cli_main
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    return cli_main()
