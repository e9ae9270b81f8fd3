"""Rigid rotor platform: inertia (eq. 23-24) and unbalance forces (eq. 19-20).

Generalized DOFs (selectively scaled, eq. 10): ``w`` vertical, ``u`` horizontal [m] and
``phiL = phi L`` rocking about y times the scaling length L [m]; forces ``f_w, f_u`` [N]
and ``f_phiL = M_y / L`` [N].

Inertia, referred to the foundation base (eq. 23-24)::

    J = [[m_t, S_t / L], [S_t / L, J_t / L^2]]   on (u, phiL),    m_t   on w,
    m_t = m_r + m_f,   S_t = m_r h_r + m_f h_f / 2,   J_t = J_r + J_f.

Unbalance of mass ``m_r`` at eccentricity ``e_r``, rotor axis at height ``h_r`` above the
base (eq. 19-20), with speed ``omega_r``, acceleration ``beta_r`` and angle ``psi``::

    f_u    = m_r e_r (beta_r sin psi + omega_r^2 cos psi),
    f_w    = m_r e_r (beta_r cos psi - omega_r^2 sin psi),
    f_phiL = f_u h_r / L.

Their time derivatives (``beta_r`` piecewise constant) are used for a cubic Hermite
representation of the forcing between time steps::

    d f_u / dt = m_r e_r (3 beta_r omega_r cos psi - omega_r^3 sin psi),
    d f_w / dt = m_r e_r (-3 beta_r omega_r sin psi - omega_r^3 cos psi).

The equation of motion of the platform on the soil is ``J q'' + f_soil = f_rotor``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .constants import DOF_ORDER, MAX_SUBSTEP, PAPER_PLATFORM
from .errors import SSIError
from .speed import SpeedProfile

#: parameters of the platform FMU: name, default, unit, description
PLATFORM_PARAMETERS = tuple((name, v, unit, doc)
                            for name, (v, unit, doc) in PAPER_PLATFORM.items()) + (
    ("beta0", 1.0, "rad/s2", "angular acceleration of run-up or coast-down"),
    ("t_E", 180.0, "s", "end of the run-up (eq. 21)"),
    ("omega0", 180.0, "rad/s", "speed of coast-down start or of constant operation"),
    ("t_hold", 20.0, "s", "coast-down: time at omega0 before braking"),
    ("max_substep", MAX_SUBSTEP, "s", "largest substep of the rotor-force integration"),
)


def unbalance_forces(me, r, omega, beta, psi):
    """Unbalance forces (eq. 19-20) and their time derivatives.

    Parameters
    ----------
    me : float
        Unbalance ``m_r e_r`` [kg m].
    r : float
        Lever ratio ``h_r / L`` [-] of the rocking force ``f_phiL = f_u h_r / L``.
    omega, beta, psi : float or ndarray
        Rotor speed [rad/s], angular acceleration [rad/s^2] and angle [rad] (same shape).

    Returns
    -------
    fw, fu, fphi, dfw, dfu, dfphi : float or ndarray
        ``f_w = me (beta cos psi - omega^2 sin psi)``,
        ``f_u = me (beta sin psi + omega^2 cos psi)``, ``f_phiL = r f_u`` [N] and their
        rates [N/s] for piecewise constant ``beta``:
        ``f_w' = me (-3 beta omega sin psi - omega^3 cos psi)``,
        ``f_u' = me (3 beta omega cos psi - omega^3 sin psi)``.
    """
    if isinstance(psi, float):  # the stepper's scalar fast path
        s, c = math.sin(psi), math.cos(psi)
    else:
        s, c = np.sin(psi), np.cos(psi)
    w2 = omega * omega
    fu = me * (beta * s + w2 * c)
    fw = me * (beta * c - w2 * s)
    dfu = me * (3 * beta * omega * c - w2 * omega * s)
    dfw = me * (-3 * beta * omega * s - w2 * omega * c)
    return fw, fu, r * fu, dfw, dfu, r * dfu


class PlatformError(SSIError, ValueError):
    """Bad platform parameters."""


@dataclass(frozen=True)
class Platform:
    """Rotor and foundation data; defaults are the paper's (section 4).

    Attributes
    ----------
    m_r, J_r : float
        Rotor mass [kg] and mass moment of inertia about the foundation base [kg m^2].
    e_r, h_r : float
        Rotor eccentricity [m] and height of its axis above the base [m].
    m_f, J_f, h_f : float
        Foundation mass [kg], its mass moment of inertia about its base [kg m^2], slab
        thickness [m].
    L : float
        Scaling length [m] of the rocking DOF ``phiL = phi L`` (eq. 10).
    """

    m_r: float = PAPER_PLATFORM["m_r"][0]  # rotor mass [kg]
    J_r: float = PAPER_PLATFORM["J_r"][0]  # rotor mass moment of inertia about the base [kg m^2]
    e_r: float = PAPER_PLATFORM["e_r"][0]  # rotor eccentricity [m]
    h_r: float = PAPER_PLATFORM["h_r"][0]  # height of the rotor axis above the base [m]
    m_f: float = PAPER_PLATFORM["m_f"][0]  # foundation mass [kg]
    J_f: float = PAPER_PLATFORM["J_f"][0]  # foundation mass moment of inertia, base [kg m^2]
    h_f: float = PAPER_PLATFORM["h_f"][0]  # slab thickness [m]
    L: float = PAPER_PLATFORM["L"][0]  # scaling length [m]

    def __post_init__(self):
        for name, v in asdict(self).items():
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise PlatformError(f"platform parameter {name} = {v!r} must be a finite number")
        for name in ("m_r", "m_f", "J_r", "J_f", "L"):
            if getattr(self, name) <= 0:
                raise PlatformError(f"platform parameter {name} = {getattr(self, name)!r} "
                                    "must be positive")
        for name in ("e_r", "h_f", "h_r"):
            if getattr(self, name) < 0:
                raise PlatformError(f"platform parameter {name} = {getattr(self, name)!r} "
                                    "must not be negative")

    @property
    def m_t(self) -> float:
        return self.m_r + self.m_f

    @property
    def S_t(self) -> float:
        return self.m_r * self.h_r + self.m_f * self.h_f / 2

    @property
    def J_t(self) -> float:
        return self.J_r + self.J_f

    @property
    def unbalanced(self) -> bool:
        """Whether the rotor has an unbalance (``m_r e_r > 0``; as the six-DOF
        :class:`~ssi_kernel.rigid_platform.ScaledPlatform`)."""
        return self.m_r * self.e_r > 0

    def mass_matrix(self, dofs=DOF_ORDER) -> np.ndarray:
        """Inertia matrix ``J`` (eq. 23-24) on ``dofs`` (a subset of w, u, phiL), shape
        (n, n) [kg]; refused if not positive definite."""
        dofs = list(dofs)
        full = np.zeros((3, 3))
        L = self.L
        full[0, 0] = self.m_t
        full[1, 1] = self.m_t
        full[1, 2] = full[2, 1] = self.S_t / L
        full[2, 2] = self.J_t / L ** 2
        idx = [DOF_ORDER.index(d) for d in dofs]
        J = full[np.ix_(idx, idx)]
        if np.linalg.eigvalsh(J)[0] <= 0:
            raise PlatformError(
                f"the platform inertia on {dofs} is not positive definite (J_t = {self.J_t:g} "
                f"kg m^2 is too small for S_t = {self.S_t:g} kg m); check J_r and J_f, which are "
                "referred to the foundation base")
        return J

    def forces_and_rates(self, t, profile: SpeedProfile, dofs=DOF_ORDER, left: bool = False):
        """Unbalance forces [N] and their time derivatives [N/s] on ``dofs`` at ``t``.

        Both of shape (len(t), len(dofs)).  ``left=True`` takes the left limit of the
        acceleration at breakpoints of the speed profile (where ``beta_r`` jumps).
        """
        t = np.asarray(t, dtype=float)
        w, b, psi = profile.at_segment(*profile.segment(t, left))
        fw, fu, fp, dfw, dfu, dfp = unbalance_forces(self.m_r * self.e_r, self.h_r / self.L,
                                                     w, b, psi)
        cols = {"w": (fw, dfw), "u": (fu, dfu), "phiL": (fp, dfp)}
        F = np.stack([cols[d][0] for d in dofs], axis=-1)
        dF = np.stack([cols[d][1] for d in dofs], axis=-1)
        return F, dF

    def forces(self, t, profile: SpeedProfile, dofs=DOF_ORDER) -> np.ndarray:
        """Unbalance forces on ``dofs`` at times ``t``, shape (len(t), len(dofs)), N."""
        return self.forces_and_rates(t, profile, dofs)[0]

    def force_rates(self, t, profile: SpeedProfile, dofs=DOF_ORDER) -> np.ndarray:
        """Time derivatives of :meth:`forces`, N/s."""
        return self.forces_and_rates(t, profile, dofs)[1]

    def harmonic_force(self, omega, dofs=DOF_ORDER) -> np.ndarray:
        """Complex amplitude of the steady unbalance force at constant speed ``omega``.

        ``f = Re(F^ e^{i psi})``: ``F^_u = m_r e_r Omega^2``, ``F^_w = i m_r e_r Omega^2``
        (since ``-sin psi = Re(i e^{i psi})``), ``F^_phiL = F^_u h_r / L``.
        """
        omega = np.asarray(omega, dtype=float)
        a = self.m_r * self.e_r * omega ** 2
        cols = {"w": 1j * a, "u": a + 0j, "phiL": a * self.h_r / self.L + 0j}
        return np.stack([cols[d] for d in dofs], axis=-1)
