"""The ``cosim`` command's entry point, light enough that Ctrl-C while the program is
still importing its modules is a clean interrupt (exit 130) instead of a traceback.

A process that has loaded a pythonfmu FMU binary can abort in the interpreter's own
finalization (glibc: "corrupted double-linked list", seen once in about 30 interrupted
co-simulations here), after every instance was terminated and freed and every file
closed.  Once the command has finished, such a process therefore leaves without the
interpreter's teardown (``os._exit`` with the command's status, streams flushed).
"""

from __future__ import annotations

import os
import sys


def main() -> int:
    """Import the command line and run it; see :func:`cosim.cli.main`."""
    try:
        from ssi_kernel import sigint

        sigint.install()  # Ctrl-C is recorded, so a swallowed one still stops the command
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    try:
        from cosim.cli import main as cli_main
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    except Exception:  # Ctrl-C inside an extension's initialization surfaces as ImportError
        if sigint.requested():
            print("cosim: interrupted", file=sys.stderr)
            return 130
        raise
    code = cli_main()
    fmi = sys.modules.get("cosim.fmi")
    if fmi is not None and fmi.FMU_LOADED:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code
