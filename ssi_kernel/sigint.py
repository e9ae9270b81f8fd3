"""Whether Ctrl-C was pressed in this process, for code that must not finish a write
after it (an interrupt swallowed by a library would otherwise let a command write its
output as if nothing had happened)."""

from __future__ import annotations

import signal
import threading

_requested = False


def _handler(signum, frame):
    global _requested
    _requested = True
    raise KeyboardInterrupt


def install() -> None:
    """SIGINT records the request and raises KeyboardInterrupt (Python's default
    behaviour, plus the record); main thread only."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _handler)


def requested() -> bool:
    """True once SIGINT arrived under :func:`install`'s handler."""
    return _requested


def check() -> None:
    """Raise KeyboardInterrupt if Ctrl-C was pressed (before an output is put in place)."""
    if _requested:
        raise KeyboardInterrupt
