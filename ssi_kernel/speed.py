"""Rotor speed profiles: piecewise-linear speed with the rotation angle integrated exactly.

A profile is given by breakpoints ``(t_k, omega_k)`` [s, rad/s]; between breakpoints the
angular acceleration ``beta = d omega / dt`` [rad/s^2] is constant, so

    omega(t) = omega_k + beta_k (t - t_k),
    psi(t)   = psi_k + omega_k (t - t_k) + beta_k (t - t_k)^2 / 2      [rad],

exactly (``psi(0) = 0``).  After the last breakpoint the speed stays constant.

* :func:`run_up` is eq. (21) of the paper: ``beta_r0`` until ``t_E``, then constant speed
  ``omega_rE = beta_r0 t_E`` until ``t_F`` (paper: 1 rad/s^2, 180 s, 250 s).
* :func:`coast_down`: constant speed ``omega0`` until ``t_hold``, then deceleration
  ``beta0`` to standstill (shut-down through resonance).
* :func:`from_table`: a user table ``omega_r(t)``, linearly interpolated.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .constants import PAPER_BETA0, PAPER_T_E, PAPER_T_F
from .errors import SSIError

#: times closer than this [s] to a breakpoint are taken as the breakpoint (communication
#: points summed in floating point land within about 1e-11 s of it over 250 s)
TIME_TOL = 1e-9


class ProfileError(SSIError, ValueError):
    """Bad speed-profile parameters."""


@dataclass(frozen=True)
class SpeedProfile:
    """Piecewise-linear rotor speed (module docstring).

    Attributes
    ----------
    t : ndarray, shape (k,)
        Breakpoints [s], ``t[0] = 0``, increasing.
    omega : ndarray, shape (k,)
        Speed at the breakpoints [rad/s]; constant after the last one.
    t_end : float
        End of the run [s].
    name : str
        A description for reports.
    """

    t: np.ndarray  # breakpoints [s], t[0] = 0, increasing
    omega: np.ndarray  # speed at the breakpoints [rad/s]
    t_end: float  # end of the run [s]
    name: str = "profile"

    def __post_init__(self):
        t = np.asarray(self.t, dtype=float)
        w = np.asarray(self.omega, dtype=float)
        if t.ndim != 1 or t.shape != w.shape or len(t) < 1:
            raise ProfileError("speed profile needs matching 1-D arrays of times and speeds")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(w))):
            raise ProfileError("speed profile contains NaN or infinite values")
        if t[0] != 0.0:
            raise ProfileError(f"speed profile must start at t = 0 (got {t[0]:g} s)")
        if np.any(np.diff(t) <= 0):
            raise ProfileError("speed-profile times must be strictly increasing")
        if not (math.isfinite(self.t_end) and self.t_end > 0):
            raise ProfileError(f"end time {self.t_end!r} s must be positive")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "omega", w)
        beta = np.diff(w) / np.diff(t)
        object.__setattr__(self, "_beta", np.append(beta, 0.0))
        dt = np.diff(t)
        psi = np.concatenate([[0.0], np.cumsum(w[:-1] * dt + 0.5 * beta * dt ** 2)])
        object.__setattr__(self, "_psi", psi)
        object.__setattr__(self, "_tlist", t.tolist())

    def scalar_state(self, t: float, left: bool = False):
        """``(omega, beta, psi)`` at one time ``t`` in plain floats (fast path).

        ``beta`` jumps at the breakpoints: ``left=True`` gives the left limit there (the
        segment that ends at ``t``), else the right limit (the one that starts)."""
        if left:
            k = max(0, bisect.bisect_left(self._tlist, t - TIME_TOL) - 1)
        else:
            k = max(0, bisect.bisect_right(self._tlist, t + TIME_TOL) - 1)
        tau = t - self._tlist[k]
        b = float(self._beta[k])
        w0 = float(self.omega[k])
        return w0 + b * tau, b, float(self._psi[k]) + w0 * tau + 0.5 * b * tau * tau

    def segment(self, t, left: bool = False):
        """Segment index and time since its start; ``left`` picks the segment ending at a
        breakpoint (left limit), else the one starting there (right-continuous)."""
        t = np.asarray(t, dtype=float)
        if left:
            k = np.searchsorted(self.t, t - TIME_TOL, side="left") - 1
        else:
            k = np.searchsorted(self.t, t + TIME_TOL, side="right") - 1
        k = np.clip(k, 0, len(self.t) - 1)
        return k, t - self.t[k]

    def at_segment(self, k, tau):
        """``(omega, beta, psi)`` from :meth:`segment`'s output."""
        b = self._beta[k]
        w0 = self.omega[k]
        return w0 + b * tau, b, self._psi[k] + w0 * tau + 0.5 * b * tau * tau

    def beta(self, t, left: bool = False) -> np.ndarray:
        """Angular acceleration [rad/s^2] (right-continuous at breakpoints by default)."""
        k, _ = self.segment(t, left)
        return self._beta[k]

    def speed(self, t) -> np.ndarray:
        """Angular speed omega_r [rad/s]."""
        return self.at_segment(*self.segment(t))[0]

    def angle(self, t) -> np.ndarray:
        """Rotation angle psi [rad], psi(0) = 0."""
        return self.at_segment(*self.segment(t))[2]

    def is_breakpoint(self, t: float) -> bool:
        """True if ``t`` is (within ``TIME_TOL``) an interior breakpoint, where ``beta``
        jumps."""
        i = bisect.bisect_left(self._tlist, t - TIME_TOL)
        return 0 < i < len(self._tlist) and self._tlist[i] <= t + TIME_TOL

    @property
    def breakpoints(self) -> np.ndarray:
        return self.t[(self.t > 0) & (self.t < self.t_end)]

    def max_speed(self) -> float:
        return float(np.max(np.abs(self.speed(np.append(self.t, self.t_end)))))

    def describe(self) -> str:
        return self.name


def run_up(beta0: float = PAPER_BETA0, t_e: float = PAPER_T_E,
           t_f: float = PAPER_T_F) -> SpeedProfile:
    """Eq. (21): ``beta_r0`` until ``t_E``, then ``omega_rE = beta_r0 t_E`` until ``t_F``."""
    for name, v in (("beta0", beta0), ("t_E", t_e), ("t_F", t_f)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ProfileError(f"{name} = {v!r} must be a positive number")
    if t_e > t_f:
        raise ProfileError(f"t_E = {t_e:g} s must not exceed t_F = {t_f:g} s (end of the run)")
    return SpeedProfile(np.array([0.0, t_e]), np.array([0.0, beta0 * t_e]), t_f,
                        f"run-up {beta0:g} rad/s^2 for {t_e:g} s to {beta0 * t_e:g} rad/s"
                        + (f", constant until {t_f:g} s" if t_f > t_e else ""))


def coast_down(omega0: float = 180.0, beta0: float = 1.0, t_hold: float = 20.0,
               t_f: float | None = None) -> SpeedProfile:
    """Constant ``omega0`` until ``t_hold``, then deceleration ``beta0`` to standstill."""
    for name, v in (("omega0", omega0), ("beta0", beta0)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ProfileError(f"{name} = {v!r} must be a positive number")
    if not (math.isfinite(t_hold) and t_hold >= 0):
        raise ProfileError(f"t_hold = {t_hold!r} s must be >= 0")
    t_stop = t_hold + omega0 / beta0
    t_f = t_stop + 20.0 if t_f is None else t_f
    if t_f <= 0:
        raise ProfileError(f"t_F = {t_f!r} s must be positive")
    if t_hold > 0:
        t, w = [0.0, t_hold, t_stop], [omega0, omega0, 0.0]
    else:
        t, w = [0.0, t_stop], [omega0, 0.0]
    return SpeedProfile(np.array(t), np.array(w), t_f,
                        f"coast-down from {omega0:g} rad/s at {beta0:g} rad/s^2 after "
                        f"{t_hold:g} s, until {t_f:g} s")


def constant(omega0: float, t_f: float) -> SpeedProfile:
    """Constant speed from t = 0 (steady operation; starts with the full unbalance force)."""
    return SpeedProfile(np.array([0.0]), np.array([float(omega0)]), t_f,
                        f"constant {omega0:g} rad/s until {t_f:g} s")


PROFILE_KINDS = ("run-up", "coast-down", "constant", "table")


def profile_from_options(kind: str = "run-up", *, beta0: float = PAPER_BETA0,
                         t_e: float | None = None, t_end: float | None = None,
                         omega0: float = 180.0, t_hold: float = 20.0,
                         speed_table=None) -> SpeedProfile:
    """The speed profile of the command-line options (one definition of their defaults).

    Parameters
    ----------
    kind : str
        ``run-up`` (eq. 21; ``t_end`` default 250 s), ``coast-down`` (default: 20 s after
        standstill), ``constant`` (default 10 s) or ``table`` (``speed_table`` CSV).
    beta0, t_e, t_end, omega0, t_hold : float
        [rad/s^2], [s], [s], [rad/s], [s].  A run-up without ``t_e`` accelerates until the
        paper's 180 s, or to the end of a shorter run (``t_end`` < 180 s: the first part
        of the run-up).

    Returns
    -------
    SpeedProfile
    """
    if kind == "run-up":
        t_f = PAPER_T_F if t_end is None else t_end
        if t_e is None:
            t_e = min(PAPER_T_E, t_f) if math.isfinite(t_f) and t_f > 0 else PAPER_T_E
        return run_up(beta0, t_e, t_f)
    if kind == "coast-down":
        return coast_down(omega0, beta0, t_hold, t_end)
    if kind == "constant":
        return constant(omega0, 10.0 if t_end is None else t_end)
    if kind == "table":
        if not speed_table:
            raise ProfileError("the table profile needs a speed table (t, omega CSV)")
        return from_table(speed_table, t_end)
    raise ProfileError(f"unknown speed profile {kind!r}; choose one of {', '.join(PROFILE_KINDS)}")


def from_table(path: str | Path, t_f: float | None = None) -> SpeedProfile:
    """Profile from a CSV with columns ``t`` [s] and ``omega`` [rad/s] (``#`` comments)."""
    path = str(path)
    try:
        lines = [ln.strip() for ln in Path(path).read_text().splitlines()]
    except FileNotFoundError:
        raise ProfileError(f"{path}: speed table not found") from None
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    if not lines:
        raise ProfileError(f"{path}: empty speed table (expected header 't,omega')")
    header = [h.strip() for h in lines[0].split(",")]
    if header[:2] != ["t", "omega"]:
        raise ProfileError(f"{path}, line 1: header must be 't,omega' (got {lines[0]!r})")
    t, w = [], []
    for i, ln in enumerate(lines[1:], start=2):
        cells = ln.split(",")
        try:
            t.append(float(cells[0]))
            w.append(float(cells[1]))
        except (ValueError, IndexError):
            raise ProfileError(f"{path}, row {i}: expected two numbers, got {ln!r}") from None
    try:
        return SpeedProfile(np.array(t), np.array(w), t_f if t_f is not None else t[-1],
                            f"table {Path(path).name}")
    except ProfileError as exc:
        raise ProfileError(f"{path}: {exc}") from None
