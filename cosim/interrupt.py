"""Ctrl-C during a co-simulation, handled between steps instead of inside an FMU.

A KeyboardInterrupt raised while an FMU's code runs (a pythonfmu FMU executes Python
inside its C calls) leaves the FMU in an undefined state, and freeing it then crashes the
process.  :class:`DeferredInterrupt` replaces the SIGINT handler for the duration of a
run by one that only records the request; the master's loop checks it between chunks of
steps and stops cleanly (:class:`Interrupted`), after which the FMUs are terminated and
freed in order.
"""

from __future__ import annotations

import signal
import threading

from ssi_kernel.errors import SSIError


class Interrupted(SSIError):
    """The run was stopped by Ctrl-C at ``time`` [s]; the rows written so far stay."""

    def __init__(self, msg: str, time: float):
        super().__init__(msg)
        self.time = time


class DeferredInterrupt:
    """Context manager: SIGINT sets :attr:`requested` instead of raising (main thread
    only; elsewhere it does nothing and the default behaviour stays)."""

    def __init__(self):
        self.requested = False
        self._old = None

    def _handler(self, signum, frame):
        self.requested = True

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
        return False
