"""Wolf's cone models of a rigid disc (radius r0) on the surface of a soil.

J.P. Wolf, *Foundation Vibration Analysis Using Simple Physical Models*, Prentice Hall
1994; Meek & Wolf, J. Geotech. Eng. 118 (1992) 667-685 and 686-703.

Homogeneous half-space (shear modulus G, Poisson's ratio nu, density rho):

=========== ================= ========================== ============== ================
motion      static K          cone aspect z0/r0          wave speed c   dashpot C
=========== ================= ========================== ============== ================
horizontal  8 G r0 / (2 - nu) pi/8 (2 - nu)              cs             rho cs A0
vertical    4 G r0 / (1 - nu) pi/4 (1 - nu) (c/cs)^2     cp or 2 cs     rho c A0
rocking     8 G r0^3/(3(1-nu)) 9 pi/32 (1 - nu) (c/cs)^2 cp or 2 cs     rho c I0
torsion     16 G r0^3 / 3     9 pi / 32                  cs             rho cs J0
=========== ================= ========================== ============== ================

with ``A0 = pi r0^2``, ``I0 = pi r0^4 / 4``, ``J0 = pi r0^4 / 2``.  For
``1/3 < nu <= 1/2`` the dilatational cones use ``c = 2 cs`` and a trapped mass
``dM = 2.4 (nu - 1/3) rho A0 r0`` (vertical) or mass moment ``dM = 1.2 (nu - 1/3) rho
I0 r0`` (rocking) moving with the disc (Wolf's incompressible-range correction).

Dynamic stiffness, exactly rational in ``s = i Omega`` (``T = z0 / c``):

* translational cone: ``S(s) = K + s C  (- s^2 dM)``            (order M = 0);
* rotational cone:    ``S(s) = K (1 + s T + s^2 T^2 / 3) / (1 + s T)  (- s^2 dM)``
  ``= 2K/3 + s K T/3 + (K/3) / (1 + s T)``                      (order M = 1).

The trapped mass is an inertia (``s^2`` term), not part of the ``D0 + s D1 +``
strictly-proper soil model: add it to the platform mass (``trapped_mass`` returns it).

Layer of depth H on rigid rock (reflected waves in the unfolded cone, Wolf 1994 ch. 5):
the displacement of the disc is the half-space flexibility times

    1 + 2 sum_(j>=1) (-1)^j e(2 j H, Omega),

where ``-1`` is the reflection coefficient of the fixed rock, the factor 2 the doubling
at the free surface, and ``e(z, Omega)`` the ratio of the cone's outgoing wave at depth
``z`` to its value at the disc: ``z0 / (z0 + z) exp(-i Omega z / c)`` for translational
cones and ``(z0/(z0+z))^3 (1 + i Omega (z0+z)/c) / (1 + i Omega z0/c) exp(-i Omega z/c)``
for rotational cones (the exact outgoing solutions of the cones' wave equations).  The
series is summed to ``terms`` echoes with averaging of the last partial sums; it gives
the layer's resonances and a radiation damping that almost vanishes below the cut-off
frequency ``Omega = pi c / (2 H)``.

Hysteretic material damping ``zeta``: the stiffness is multiplied by ``1 + 2 i zeta``
(correspondence principle applied to G as in Wolf's book).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ssi_kernel.errors import SSIError

from .tables import ImpedanceTable

MOTIONS = ("horizontal", "vertical", "rocking", "torsion")
#: component name of each motion in the CSV contract (torsion has none)
COMPONENT_OF = {"horizontal": "hh", "vertical": "zz", "rocking": "rr"}


class ConeError(SSIError, ValueError):
    """Bad cone parameters."""


@dataclass(frozen=True)
class Cone:
    """Cone of one motion: static stiffness K, dashpot C, apex height z0, speed c, dM."""

    motion: str
    K: float
    C: float
    z0: float
    c: float
    trapped_mass: float
    rotational: bool

    @property
    def T(self) -> float:
        return self.z0 / self.c

    def stiffness(self, omega, zeta: float = 0.0) -> np.ndarray:
        """Half-space dynamic stiffness at circular frequencies ``omega`` [rad/s]."""
        s = 1j * np.asarray(omega, dtype=float)
        if self.rotational:
            S = self.K * (1 + s * self.T + (s * self.T) ** 2 / 3) / (1 + s * self.T)
        else:
            S = self.K + s * self.C
        return (S + (s ** 2) * self.trapped_mass) * (1 + 2j * zeta)

    def echo(self, z, omega) -> np.ndarray:
        """Outgoing cone wave at depth z relative to its value at the disc."""
        k = np.asarray(omega, dtype=float) / self.c
        zp = self.z0 + z
        if self.rotational:
            return (self.z0 / zp) ** 3 * (1 + 1j * k * zp) / (1 + 1j * k * self.z0) * np.exp(
                -1j * k * z)
        return (self.z0 / zp) * np.exp(-1j * k * z)

    def layer_stiffness(self, omega, depth: float, zeta: float = 0.0,
                        terms: int = 4000) -> np.ndarray:
        """Dynamic stiffness of the disc on a layer of ``depth`` H on rigid rock."""
        omega = np.asarray(omega, dtype=float)
        # material damping: complex wave speed c* = c sqrt(1 + 2 i zeta) attenuates echoes
        cstar = self.c * np.sqrt(1 + 2j * zeta)
        j = np.arange(1, terms + 1)
        z = 2.0 * j * depth
        k = omega[:, None] / cstar
        zp = self.z0 + z[None, :]
        if self.rotational:
            e = (self.z0 / zp) ** 3 * (1 + 1j * k * zp) / (1 + 1j * k * self.z0)
        else:
            e = self.z0 / zp
        terms_ = ((-1.0) ** j)[None, :] * e * np.exp(-1j * k * z[None, :])
        partial = np.cumsum(terms_, axis=1)
        # the alternating series converges slowly at low frequency: average the last two
        # partial sums (first Euler/Cesaro step), accurate to O(1/terms^2)
        series = 0.5 * (partial[:, -1] + partial[:, -2])
        flex = (1.0 + 2.0 * series) / self.stiffness(omega, zeta)
        return 1.0 / flex


def _validate(G, nu, rho, r0):
    for name, v in (("G", G), ("rho", rho), ("r0", r0)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConeError(f"{name} = {v!r} must be a positive number")
    if not (isinstance(nu, (int, float)) and 0.0 < nu < 0.5):
        raise ConeError(f"Poisson's ratio nu = {nu!r} must lie in (0, 0.5)")


def cone(motion: str, G: float, nu: float, rho: float, r0: float) -> Cone:
    """Wolf's cone of ``motion`` for a rigid disc on a homogeneous half-space.

    Parameters
    ----------
    motion : str
        ``horizontal``, ``vertical``, ``rocking`` or ``torsion``.
    G : float
        Shear modulus [Pa].
    nu : float
        Poisson's ratio [-] (above 1/3 the vertical and rocking cones use c = 2 cs and a
        trapped mass).
    rho : float
        Density [kg/m^3].
    r0 : float
        Disc radius [m].

    Returns
    -------
    Cone
        Static stiffness ``K`` [N/m or N m/rad], dashpot ``C``, apex height ``z0`` [m],
        wave speed ``c`` [m/s], trapped mass, and (rotational cones) the lag time ``T``.
    """
    _validate(G, nu, rho, r0)
    cs = math.sqrt(G / rho)
    cp = cs * math.sqrt(2 * (1 - nu) / (1 - 2 * nu))
    A0, I0, J0 = math.pi * r0 ** 2, math.pi * r0 ** 4 / 4, math.pi * r0 ** 4 / 2
    incompressible = nu > 1.0 / 3.0
    cdil = 2 * cs if incompressible else cp
    if motion == "horizontal":
        z0 = math.pi / 8 * (2 - nu) * r0
        return Cone(motion, 8 * G * r0 / (2 - nu), rho * cs * A0, z0, cs, 0.0, False)
    if motion == "vertical":
        z0 = math.pi / 4 * (1 - nu) * (cdil / cs) ** 2 * r0
        dM = 2.4 * (nu - 1 / 3) * rho * A0 * r0 if incompressible else 0.0
        return Cone(motion, 4 * G * r0 / (1 - nu), rho * cdil * A0, z0, cdil, dM, False)
    if motion == "rocking":
        z0 = 9 * math.pi / 32 * (1 - nu) * (cdil / cs) ** 2 * r0
        dM = 1.2 * (nu - 1 / 3) * rho * I0 * r0 if incompressible else 0.0
        return Cone(motion, 8 * G * r0 ** 3 / (3 * (1 - nu)), rho * cdil * I0, z0, cdil, dM, True)
    if motion == "torsion":
        z0 = 9 * math.pi / 32 * r0
        return Cone(motion, 16 * G * r0 ** 3 / 3, rho * cs * J0, z0, cs, 0.0, True)
    raise ConeError(f"unknown motion {motion!r}; choose from {', '.join(MOTIONS)}")


def _grid(G, nu, rho, r0, omega, depth, zeta):
    """The checked parameters' frequencies (default 100 points, ``0 < a0 <= 2``) and cs."""
    _validate(G, nu, rho, r0)
    if depth is not None and not (math.isfinite(depth) and depth > 0):
        raise ConeError(f"layer depth H = {depth!r} m must be positive")
    if not (0.0 <= zeta < 0.5):
        raise ConeError(f"material damping zeta = {zeta!r} must be in [0, 0.5)")
    cs = math.sqrt(G / rho)
    if omega is None:
        omega = np.linspace(0.02, 2.0, 100) * cs / r0
    return np.asarray(omega, dtype=float), cs


def cone_table(G: float, nu: float, rho: float, r0: float, omega=None, *, depth=None,
               zeta: float = 0.0, dimensionless: bool = False, include_trapped_mass=True,
               motions=("vertical", "horizontal", "rocking")) -> ImpedanceTable:
    """Impedance table (zz, hh, rr; hr = 0) of a disc on a half-space or on a layer.

    ``omega`` defaults to 100 points with ``0 < a0 = Omega r0 / cs <= 2``.  With
    ``dimensionless=True`` the table is ``K / (G r0^n)`` against ``a0 = Omega r0 / cs``
    (note: normalized by G and r0, the cone literature's convention; the CSV header says
    so).  A layer needs ``depth`` H > 0 [m].
    """
    omega, cs = _grid(G, nu, rho, r0, omega, depth, zeta)
    comps = {}
    for m in motions:
        c = cone(m, G, nu, rho, r0)
        if not include_trapped_mass:
            c = Cone(c.motion, c.K, c.C, c.z0, c.c, 0.0, c.rotational)
        S = c.stiffness(omega, zeta) if depth is None else c.layer_stiffness(omega, depth, zeta)
        comps[COMPONENT_OF[m]] = S
    if "hh" in comps and "rr" in comps:
        comps["hr"] = np.zeros(len(omega), complex)
        comps["rh"] = np.zeros(len(omega), complex)
    where = "half-space" if depth is None else f"layer H = {depth:g} m on rigid rock"
    comments = [f" Wolf cone model, rigid disc r0 = {r0:g} m on a {where}",
                f" G = {G:g} Pa, nu = {nu:g}, rho = {rho:g} kg/m3, cs = {cs:g} m/s, "
                f"material damping zeta = {zeta:g}"]
    if nu > 1 / 3 and include_trapped_mass:
        comments.append(" nu > 1/3: trapped mass included (an s^2 inertia term)")
    if dimensionless:
        n = {"zz": 1, "hh": 1, "rr": 3, "hr": 2, "rh": 2}
        comps = {k: v / (G * r0 ** n[k]) for k, v in comps.items()}
        comments.append(" dimensionless: K / (G r0^n), a0 = Omega r0 / cs "
                        "(use Es = G, d = r0 to convert)")
        return ImpedanceTable(omega * r0 / cs, "a0", comps, comments, source="cone")
    return ImpedanceTable(omega, "omega", comps, comments, source="cone")


#: the cone of each six-DOF diagonal entry (a surface disc couples no two DOFs)
CONE_OF_DOF = {"ux": "horizontal", "uy": "horizontal", "uz": "vertical",
               "rx": "rocking", "ry": "rocking", "rz": "torsion"}


def cone_matrix_table(G: float, nu: float, rho: float, r0: float, omega=None, *,
                      depth=None, zeta: float = 0.0, dimensionless: bool = False,
                      include_trapped_mass=True, dofs=("ux", "uy", "uz", "rx", "ry", "rz"),
                      coupling_entries: bool = True):
    """Six-DOF impedance table of a rigid disc on a half-space or on a layer (Wolf's cones).

    ``ux_ux = uy_uy`` horizontal, ``uz_uz`` vertical, ``rx_rx = ry_ry`` rocking and
    ``rz_rz`` torsion, each from :func:`cone`; a disc on the surface couples no two DOFs.
    Torsion, ``K = 16 G r0^3 / 3`` (exact, Reissner & Sagoci), ``z0 = 9 pi r0 / 32``,
    ``c = cs``: ``S(i Omega) = K [1 + 2 x^2 / 3 + i x^3 / 3] / (1 + x^2)``, ``x = Omega z0 /
    cs``, whose dashpot at high frequency is ``rho cs J0``, ``J0 = pi r0^4 / 2``.

    Parameters
    ----------
    G, nu, rho, r0 : float
        Shear modulus [Pa], Poisson's ratio [-], density [kg/m^3], disc radius [m].
    omega : array_like, optional
        Circular frequencies [rad/s]; default 100 points with ``0 < a0 = Omega r0 / cs <=
        2``.
    depth : float, optional
        Layer depth H [m] on rigid rock (default: half-space).
    zeta : float
        Hysteretic material damping [-].
    dimensionless : bool
        ``K / (G r0^n)`` against ``a0 = Omega r0 / cs`` (convert with Es = G, d = r0).
    include_trapped_mass : bool
        Wolf's trapped mass for ``nu > 1/3`` (an ``s^2`` term).
    dofs : sequence of str
        The DOFs to tabulate (any of ux, uy, uz, rx, ry, rz).
    coupling_entries : bool
        Also write the (zero) coupling entries ``ry_ux, ux_ry, rx_uy, uy_rx`` of the
        swaying-rocking pairs present, so that the table has the block structure of a
        pile group.

    Returns
    -------
    soil_fmu.matrix_table.MatrixTable
    """
    from .matrix_table import DOFS, _assemble, exponent

    bad = [d for d in dofs if d not in CONE_OF_DOF]
    if bad or not dofs:
        raise ConeError(f"unknown DOF(s) {bad or dofs}; choose from {', '.join(DOFS)}")
    omega, cs = _grid(G, nu, rho, r0, omega, depth, zeta)
    entries = {}
    for d in dofs:
        c = cone(CONE_OF_DOF[d], G, nu, rho, r0)
        if not include_trapped_mass:
            c = Cone(c.motion, c.K, c.C, c.z0, c.c, 0.0, c.rotational)
        entries[(d, d)] = (c.stiffness(omega, zeta) if depth is None
                           else c.layer_stiffness(omega, depth, zeta))
    if coupling_entries:
        for t, r in (("ux", "ry"), ("uy", "rx")):
            if t in dofs and r in dofs:
                entries[(t, r)] = np.zeros(len(omega), complex)
                entries[(r, t)] = np.zeros(len(omega), complex)
    where = "half-space" if depth is None else f"layer H = {depth:g} m on rigid rock"
    comments = [f" Wolf cone model, rigid disc r0 = {r0:g} m on a {where}, six-DOF entries",
                f" G = {G:g} Pa, nu = {nu:g}, rho = {rho:g} kg/m3, cs = {cs:g} m/s, "
                f"material damping zeta = {zeta:g}"]
    if nu > 1 / 3 and include_trapped_mass:
        comments.append(" nu > 1/3: trapped mass included (an s^2 inertia term)")
    freq, fname = omega, "omega"
    if dimensionless:
        entries = {(r, c): v / (G * r0 ** exponent(r, c)) for (r, c), v in entries.items()}
        comments.append(" dimensionless: K / (G r0^n), a0 = Omega r0 / cs "
                        "(use Es = G, d = r0 to convert)")
        freq, fname = omega * r0 / cs, "a0"
    return _assemble(freq, fname, entries, comments, "cone", where="cone")
