"""Time histories of a run and the results CSV contract (``docs/contracts.md``).

A first comment line (``#``) gives the units (and further ``#`` lines any warning about
the run, e.g. a non-passive soil model).  Columns: ``t, w, u, phiL, v_w, v_u, v_phiL``
(the DOFs simulated, SI: s, m, m/s), then
the soil force ``f_w, f_u, f_phiL`` [N] (force the platform applies to the soil), the
rotor force ``fr_w, fr_u, fr_phiL`` [N], ``omega_r`` [rad/s] and ``psi`` [rad]; one row
per output step.  :class:`ResultWriter` appends rows as they are produced to a partial
file, renamed into place when the run completes; a run that is stopped keeps what it had
in the partial file.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from soil_fmu.files import named
from ssi_kernel import sigint
from ssi_kernel.constants import DOF6_ORDER, DOF_ORDER, PORT_OF_DOF, SCALED_ROTATIONS, dof_family


def physical(dof: str, value: float, L: float) -> tuple[str, float, str]:
    """A model DOF's value as the user reads it: a planar DOF as it is [m]; a six-DOF
    DOF by its physical name, a rotation (``rxL``) as its angle ``rx`` = value / L [rad].
    Returns ``(name, value, unit)``."""
    if dof in DOF6_ORDER and dof in SCALED_ROTATIONS:
        return PORT_OF_DOF[dof], value / L, "rad"
    return PORT_OF_DOF[dof] if dof in DOF6_ORDER else dof, value, "m"


def _ordered(dofs) -> list[str]:
    family = dof_family(dofs) or DOF_ORDER
    return [d for d in family if d in dofs]


def result_columns(dofs) -> list[str]:
    """Column names of the results CSV for ``dofs`` (module docstring); six DOFs by their
    physical names (``rx`` for ``rxL``: rotations in rad, moments in N m)."""
    dofs = [PORT_OF_DOF[d] if d in DOF6_ORDER else d for d in _ordered(dofs)]
    return (["t"] + dofs + [f"v_{d}" for d in dofs] + [f"f_{d}" for d in dofs]
            + [f"fr_{d}" for d in dofs] + ["omega_r", "psi"])


def units_line(dofs) -> str:
    """The units of the result columns, for the CSV's first (comment) line."""
    dofs = _ordered(dofs)
    if dofs and dofs[0] in DOF6_ORDER:
        return ("t [s]; ux, uy, uz [m]; rx, ry, rz [rad] (about the x, y, z axes at the base "
                "point B); v_* [m/s, rad/s]; f_* soil force [N] and moment [N m] (what the "
                "platform applies to the soil); fr_* rotor force [N] and moment about B "
                "[N m]; omega_r [rad/s]; psi [rad]")
    rot = ("phiL = phi L is in m (the paper's scaled rocking), v_phiL in m/s, f_phiL = M/L "
           "in N, fr_phiL = fr_u h_r / L (equal to fr_u when h_r = L); the FMUs' ports are "
           "phi = phiL / L [rad] and the moment f_phi = L f_phiL [N m]")
    return (f"t [s]; {', '.join(dofs)} [m]; v_* [m/s]; f_* soil force [N]; fr_* rotor force "
            f"[N]; omega_r [rad/s]; psi [rad]" + (f"; {rot}" if "phiL" in dofs else ""))


#: the window [s] of the run-up envelopes, taken over every step by the solvers
ENVELOPE_WINDOW = 0.5


class WindowMax:
    """The envelope of a run: ``max |q|`` per DOF in consecutive windows of ``window``
    seconds, over the values at *every* step (not the output rows: at 5 ms rows a 157
    rad/s motion is sampled every pi/4 and their maximum misses up to 8 % of the
    amplitude, which reads as a notch in the envelope).  A step ending at ``t`` counts in
    window ``floor(t / window)``."""

    def __init__(self, t_end: float, n: int, window: float = ENVELOPE_WINDOW):
        self.window = float(window)
        self.nwin = max(1, math.ceil(t_end / self.window - 1e-9))
        self.env = np.zeros((self.nwin, n))

    def add(self, t: np.ndarray, absq: np.ndarray) -> None:
        """Step-end times ``t`` (m,), ascending, and ``|q|`` there (m, n)."""
        if not len(t):
            return
        idx = np.minimum((np.asarray(t) / self.window * (1 + 1e-12)).astype(np.int64),
                         self.nwin - 1)
        starts = np.concatenate([[0], np.flatnonzero(np.diff(idx)) + 1])
        seg = np.maximum.reduceat(absq, starts, axis=0)
        self.env[idx[starts]] = np.maximum(self.env[idx[starts]], seg)

    def result(self, speed) -> dict:
        """``{"window": s, "t": window centres, "omega_r": speed there, "env": (nwin, n)}``;
        ``speed`` maps times to the rotor speed."""
        tm = (np.arange(self.nwin) + 0.5) * self.window
        return {"window": self.window, "t": tm, "omega_r": np.asarray(speed(tm)),
                "env": self.env.copy()}


@dataclass
class RunResult:
    """Time histories on the output grid plus peaks taken on the full-resolution grid."""

    dofs: list[str]
    t: np.ndarray
    q: np.ndarray  # (nt, n) m
    v: np.ndarray  # (nt, n) m/s
    f_soil: np.ndarray  # (nt, n) N
    f_rotor: np.ndarray  # (nt, n) N
    omega_r: np.ndarray
    psi: np.ndarray
    peaks: dict  # dof -> max |q| over every step [m]
    peak_times: dict  # dof -> time of the peak [s]
    step: float
    meta: dict = field(default_factory=dict)
    peak_velocities: dict = field(default_factory=dict)  # dof -> max |v| over every step
    envelope: dict | None = None  # WindowMax.result(): max |q| per window over every step

    def column(self, name: str) -> np.ndarray:
        for prefix, arr in (("v_", self.v), ("fr_", self.f_rotor), ("f_", self.f_soil)):
            if name.startswith(prefix) and name[len(prefix):] in self.dofs:
                return arr[:, self.dofs.index(name[len(prefix):])]
        if name in self.dofs:
            return self.q[:, self.dofs.index(name)]
        if name == "t":
            return self.t
        if name == "omega_r":
            return self.omega_r
        if name == "psi":
            return self.psi
        raise KeyError(name)

    def to_csv(self, path, scaling_length: float | None = None) -> None:
        """The results CSV (``scaling_length`` [m]: a six-DOF run's, for its rotations in
        rad)."""
        with ResultWriter(path, self.dofs, scaling_length=scaling_length) as w:
            w.write(self.t, self.q, self.v, self.f_soil, self.f_rotor, self.omega_r, self.psi)


def partial_path(path) -> Path:
    """Where the rows of a run go while it runs: ``NAME.partial.csv`` beside ``NAME.csv``;
    renamed to ``NAME.csv`` when the run completes, kept under this name if it stops."""
    path = Path(path)
    return path.with_name(f"{path.stem}.partial{path.suffix or '.csv'}")


class ResultWriter:
    """Append rows to a results CSV as a run produces them (flushed per call).

    The rows go to :func:`partial_path` first: a run that completes renames it to
    ``path`` (replacing an older file only then); a run that stops with an error or
    Ctrl-C leaves its rows in the partial file (:attr:`kept`) and ``path`` untouched; a
    run that wrote no row leaves nothing.
    """

    def __init__(self, path, dofs, notes=(), scaling_length: float | None = None):
        self.path = Path(path)
        self.notes = list(notes)
        self.partial = partial_path(self.path)
        if list(dofs) != _ordered(dofs):
            raise ValueError(f"the DOFs {list(dofs)} are not in their family's order")
        self.dofs = list(dofs)
        # six DOFs: rotations and moments in physical units (rxL / L [rad], L f_rxL [N m])
        six = bool(self.dofs) and self.dofs[0] in DOF6_ORDER
        if six and scaling_length is None:
            raise ValueError("a six-DOF results CSV needs the model's scaling length")
        L = float(scaling_length) if six else 1.0
        rot = np.array([d in SCALED_ROTATIONS and six for d in self.dofs])
        self._factors = np.concatenate([[1.0], np.where(rot, 1 / L, 1.0),
                                        np.where(rot, 1 / L, 1.0), np.where(rot, L, 1.0),
                                        np.where(rot, L, 1.0), [1.0, 1.0]])
        self._fh = None
        self._depth = 0  # the writer may be entered by the caller and by the solver
        self.rows = 0
        self.kept = None

    def __enter__(self):
        self._depth += 1
        if self._depth > 1:
            return self
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.partial, "w", newline="")
        self._fh.write(f"# units: {units_line(self.dofs)}\n")
        for note in self.notes:
            self._fh.write(f"# {note}\n")
        self._csv = csv.writer(self._fh)
        self._csv.writerow(result_columns(self.dofs))
        self._fh.flush()
        return self

    def write(self, t, q, v, f_soil, f_rotor, omega_r, psi) -> None:
        block = np.column_stack([t, q, v, f_soil, f_rotor, omega_r, psi]) * self._factors
        row = ",".join(["%.10g"] * block.shape[1])  # one % per row: twice as fast
        try:
            self._fh.write("\n".join([row % r for r in map(tuple, block.tolist())]))
            if len(block):
                self._fh.write("\n")
            self._fh.flush()
        except OSError as exc:  # a full disk: the error names the file
            raise named(exc, self.partial) from exc
        self.rows += len(block)

    def __exit__(self, exc_type, *exc):
        self._depth -= 1
        if self._depth > 0:
            return False
        failed = None
        if self._fh:
            try:
                self._fh.close()
            except OSError as exc:  # the last rows did not reach the disk
                failed = named(exc, self.partial)
        if exc_type is None and failed is None and sigint.requested():
            exc_type = KeyboardInterrupt  # a swallowed Ctrl-C: not complete
        if exc_type is None and failed is None:
            os.replace(self.partial, self.path)
        elif self.rows:
            self.kept = self.partial
        else:
            self.partial.unlink(missing_ok=True)
        if failed is not None and exc_type is None:
            raise failed
        return False


def read_results(path) -> dict[str, np.ndarray]:
    """Read a results CSV (the contract of ``docs/contracts.md``).

    Returns
    -------
    dict
        Column name -> ndarray (SI units: s, m, m/s, N, rad/s, rad).
    """
    with open(path) as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    header = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2) if len(lines) > 1 else \
        np.zeros((0, len(header)))
    return {name: data[:, i] for i, name in enumerate(header)}
