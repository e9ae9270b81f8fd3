"""Feedback on a command's phases: what it is doing, for how long.

Library code marks its phases (``with phase("accuracy analysis"): ...``); a command line
turns the feedback on for its run (``with reporting(sys.stderr): ...``).  Without a
reporter a phase costs nothing and says nothing (the API stays quiet).  With one:

* on a terminal, the running phase and its elapsed seconds on one line, refreshed twice a
  second (phases inside phases as ``outer > inner``), then one line per phase with its
  time;
* elsewhere (a log file, CI), one line per phase with its time, as each ends.

Phases shorter than :data:`MIN_LINE` get no line.

:class:`Reporter` also keeps every phase's name and time, for the benches
(``bench/run_cost.py``) and the tests.
"""

from __future__ import annotations

import contextlib
import contextvars
import sys
import threading
import time

_current: contextvars.ContextVar[Reporter | None] = contextvars.ContextVar(
    "cosim_phase_reporter", default=None)

#: refresh interval of the live line on a terminal [s]
REFRESH = 0.5
#: phases shorter than this [s] get no line of their own (they are recorded)
MIN_LINE = 1.0


class Reporter:
    """Where the phases of one command go.

    Parameters
    ----------
    stream : file, optional
        Text stream for the lines (default ``sys.stderr``); None: record only.
    live : bool, optional
        Show the running phase on one refreshed line (default: ``stream`` is a
        terminal).

    Attributes
    ----------
    times : list of (str, float)
        Every phase that ended, as ``(name, seconds)``, inner phases first, names
        joined by ``" > "``.
    """

    def __init__(self, stream=None, live: bool | None = None):
        self.stream = stream
        self.live = (bool(stream is not None and getattr(stream, "isatty", lambda: False)())
                     if live is None else live)
        self.times: list[tuple[str, float]] = []
        self._stack: list[tuple[str, float]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None

    def _write(self, text: str) -> None:
        if self.stream is None:
            return
        with contextlib.suppress(OSError, ValueError):  # a closed or full stream: quiet
            self.stream.write(text)
            self.stream.flush()

    def _tick(self) -> None:
        while not self._stop.wait(REFRESH):
            with self._lock:
                if self._stack:
                    name = " > ".join(n for n, _ in self._stack)
                    self._write(f"\r\033[K  {name} ... "
                                f"{time.perf_counter() - self._stack[-1][1]:.0f} s")

    def start(self, name: str) -> None:
        with self._lock:
            self._stack.append((name, time.perf_counter()))
        if self.live and self._ticker is None:
            self._stop.clear()
            self._ticker = threading.Thread(target=self._tick, daemon=True)
            self._ticker.start()

    def end(self, failed: bool = False) -> None:
        with self._lock:
            name = " > ".join(n for n, _ in self._stack)
            _, t0 = self._stack.pop()
            seconds = time.perf_counter() - t0
            self.times.append((name, seconds))
            last = not self._stack
        if last and self._ticker is not None:
            self._stop.set()
            self._ticker.join()
            self._ticker = None
        clear = "\r\033[K" if self.live else ""
        if seconds >= MIN_LINE or failed:
            self._write(f"{clear}  {name}: {seconds:.1f} s{' (stopped)' if failed else ''}\n")
        elif clear:
            self._write(clear)


@contextlib.contextmanager
def reporting(stream=sys.stderr, live: bool | None = None):
    """Report the phases run inside the block to ``stream`` (:class:`Reporter`); yields
    the reporter."""
    rep = Reporter(stream, live)
    token = _current.set(rep)
    try:
        yield rep
    finally:
        _current.reset(token)


@contextlib.contextmanager
def phase(name: str):
    """A phase of the work named ``name`` (a few words: "accuracy analysis of the
    declared step"), reported when a :func:`reporting` block is active."""
    rep = _current.get()
    if rep is None:
        yield
        return
    rep.start(name)
    failed = True
    try:
        yield
        failed = False
    finally:
        rep.end(failed)
