"""Pile-group impedances from simple physical models (seconds instead of a BEM run).

Everything is dimensionless: lengths in pile diameters d, moduli in Es, velocities in Vs,
so that the result is ``K / (Es d^n)`` against ``a0 = Omega d / Vs`` (the CSV contract).

Single pile: a beam on a dynamic Winkler foundation (BDWF)
----------------------------------------------------------
Euler-Bernoulli pile (``Ep Ip``, ``Ep Ap``, mass ``rho_p Ap`` per length) in springs and
dashpots per unit length (Gazetas & Dobry 1984; Makris & Gazetas 1992, 1993):

* lateral:  ``k_x = 1.2 Es``,
  ``c_x = 2 d rho_s Vs (1 + (V_La / Vs)^(5/4)) a0^(-1/4)`` (radiation) ``+ 2 zeta k_x / Omega``;
* axial:    ``k_z = 0.6 Es (1 + 0.5 sqrt(a0))``,
  ``c_z = 1.2 pi rho_s Vs d a0^(-1/4)`` (radiation) ``+ 2 zeta k_z / Omega``;

with Lysmer's analog velocity ``V_La = 3.4 Vs / (pi (1 - nu))``, hysteretic damping
``zeta`` of the soil (the springs become ``k (1 + 2 i zeta)``) and of the piles
(``Ep (1 + 2 i zeta_p)``).  A floating pile (half-space) has a
tip disc on the half-space, ``K_tip = Es d / (1 - nu^2)`` with the dashpot
``rho_s V_La pi d^2 / 4``, and a free tip laterally; an end-bearing pile (stratum of depth H
on rigid rock) is fixed axially and pinned laterally at the rock.  In the stratum the
radiation dashpots are switched off below the layer's cut-off frequencies
``a0_s = pi / (2 H/d)`` (shear, lateral) and ``a0_c = a0_s V_La / Vs`` (axial), as in
Gazetas (1983), with a smooth step of 5 % width.  The beam equations are solved exactly
(exponential solutions, 4x4 and 2x2 boundary-value problems per frequency).

Group: interaction factors (Dobry & Gazetas 1988; Makris & Gazetas 1992)
-----------------------------------------------------------------------
Pile heads interact through the waves they radiate; the interaction factor between piles
``s`` apart is the attenuation of a cylindrical wave::

    psi(s, V) = sqrt(d / (2 s)) exp(-(zeta + i) Omega s / V),

the soil displacement around a loaded pile, ``psi`` times its own displacement profile,
with ``V = Vs`` for vertical motion and ``psi(s, V_La) cos^2 theta + psi(s, Vs) sin^2
theta`` for horizontal motion at angle ``theta`` between the load and the line of the
piles.  The response of the unloaded receiver pile to that soil motion is solved exactly
in the same Winkler model (Makris & Gazetas 1992): its head displacement and rotation per
unit head load of the source pile are the interaction flexibilities, superposed with the
single-pile flexibilities (Poulos' superposition).  In a stratum the waves do not
propagate below the cut-offs: there the travelling phase of ``psi`` is switched off with
the same smooth step (only the static decay and material damping remain).

The rigid cap (no cap-soil contact) collects the pile heads: with pile ``i`` at ``x_i``,
head motion ``u_i = u``, ``w_i = w - x_i phi``, ``phi_i = phi`` and the cap stiffness is
``T^T (F_group)^-1 T``; the head rotations interact like the horizontal motion (the
receiver's rotation in the soil field of the source's lateral profile).

Raked piles (approximation): a pile inclined by ``theta_r`` in the x-z plane gets the
single-pile axial and lateral stiffnesses along and across its axis (rotated into x, z);
the interaction factors are those of vertical piles at the head positions.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ssi_kernel.errors import SSIError

from .tables import ImpedanceTable


class PileGroupError(SSIError, ValueError):
    """Bad pile-group parameters."""


@dataclass(frozen=True)
class PileGroup:
    """Dimensionless description of an n x m pile group (defaults: the paper's group)."""

    rows: int = 3  # piles along x (the loading direction)
    cols: int = 3  # piles along y
    s_over_d: float = 5.0  # spacing / diameter
    L_over_d: float = 15.0  # pile length / diameter
    Ep_over_Es: float = 1000.0
    nu: float = 0.4  # soil Poisson's ratio
    rho_s_over_rho_p: float = 0.7
    zeta: float = 0.05  # soil hysteretic damping ratio
    pile_damping: float = 0.01  # hysteretic damping ratio of the piles (Ep* = Ep (1 + 2i z))
    rake_deg: float = 0.0  # outer rows (x = +-s...) raked outward by this angle
    stratum_H_over_d: float | None = None  # None: half-space, floating piles

    def __post_init__(self):
        for name in ("rows", "cols"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise PileGroupError(f"{name} = {v!r} must be a positive integer")
        checks = (("s_over_d", self.s_over_d > 1.0, "s/d must exceed 1 (piles overlap)"),
                  ("L_over_d", self.L_over_d > 0, "L/d must be positive"),
                  ("Ep_over_Es", self.Ep_over_Es > 0, "Ep/Es must be positive"),
                  ("nu", 0.0 < self.nu < 0.5, "Poisson's ratio nu must lie in (0, 0.5)"),
                  ("rho_s_over_rho_p", self.rho_s_over_rho_p > 0, "rho_s/rho_p must be positive"),
                  ("zeta", 0.0 <= self.zeta < 0.5, "hysteretic damping must be in [0, 0.5)"),
                  ("pile_damping", 0.0 <= self.pile_damping < 0.5,
                   "pile damping must be in [0, 0.5)"),
                  ("rake_deg", 0.0 <= self.rake_deg < 45.0, "rake angle must be in [0, 45) deg"))
        for name, ok, msg in checks:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and ok):
                raise PileGroupError(f"{name} = {v!r}: {msg}")
        if self.stratum_H_over_d is not None:
            H = self.stratum_H_over_d
            if not (isinstance(H, (int, float)) and math.isfinite(H) and H > 0):
                raise PileGroupError(f"stratum_H_over_d = {H!r} must be positive")
            if H + 1e-12 < self.L_over_d * math.cos(math.radians(self.rake_deg)):
                raise PileGroupError(
                    f"end-bearing piles must reach the rock: H/d = {H:g} is less than the "
                    f"pile's depth {self.L_over_d * math.cos(math.radians(self.rake_deg)):g}")

    @property
    def n_piles(self) -> int:
        return self.rows * self.cols

    def positions(self) -> np.ndarray:
        """Pile-head positions (x, y) in diameters, centred on the cap."""
        s = self.s_over_d
        xs = (np.arange(self.rows) - (self.rows - 1) / 2) * s
        ys = (np.arange(self.cols) - (self.cols - 1) / 2) * s
        return np.array([(x, y) for x in xs for y in ys])

    def rakes(self) -> np.ndarray:
        """Rake angle of each pile [rad], outward for the outer rows (sign of x)."""
        x = self.positions()[:, 0]
        xmax = np.abs(x).max()
        out = np.zeros(len(x))
        if xmax > 0 and self.rake_deg:
            outer = np.isclose(np.abs(x), xmax)
            out[outer] = np.sign(x[outer]) * math.radians(self.rake_deg)
        return out


def _smooth_step(x):
    """0 below 1, 1 above, a smooth transition of 5 % width."""
    return 0.5 * (1.0 + np.tanh((x - 1.0) / 0.025))


def winkler(g: PileGroup, a0: float):
    """Complex distributed stiffnesses (lateral, axial) per unit length, units Es."""
    nu, zeta = g.nu, g.zeta
    G = 1.0 / (2 * (1 + nu))  # Es = 1
    rho_s = G  # Vs = 1
    Vla = 3.4 / (math.pi * (1 - nu))
    a = max(a0, 1e-9)
    kx = 1.2
    kz = 0.6 * (1.0 + 0.5 * math.sqrt(a))
    cx_rad = 2.0 * rho_s * (1.0 + Vla ** 1.25) * a ** -0.25
    cz_rad = 1.2 * math.pi * rho_s * a ** -0.25
    if g.stratum_H_over_d is not None:
        a_s = math.pi / (2.0 * g.stratum_H_over_d)
        cx_rad *= float(_smooth_step(a / a_s))
        cz_rad *= float(_smooth_step(a / (a_s * Vla)))
    Sx = kx * (1 + 2j * zeta) + 1j * a * cx_rad
    Sz = kz * (1 + 2j * zeta) + 1j * a * cz_rad
    return Sx, Sz


def _pile_constants(g: PileGroup, a0: float):
    Ep = g.Ep_over_Es * (1 + 2j * g.pile_damping)
    A, I = math.pi / 4, math.pi / 64
    rho_p = (1.0 / (2 * (1 + g.nu))) / g.rho_s_over_rho_p
    Sx, Sz = winkler(g, a0)
    m = rho_p * A
    return Ep, A, I, m, Sx, Sz


class _Lateral:
    """Beam on Winkler springs: EI u'''' + (Sx - Omega^2 m) u = Sx u_soil (z down).

    Homogeneous solutions exp(r_k (z - zref_k)) (growing ones referred to the tip, so that
    nothing overflows); head loads H = EI u'''(0), M = EI u''(0) (moment about +y), rotation
    phi = -u'(0); tip free (u'' = u''' = 0) or pinned at the rock (u = u'' = 0).
    """

    def __init__(self, g, a0):
        Ep, A, I, m, Sx, _ = _pile_constants(g, a0)
        self.EI, self.S, self.L = Ep * I, Sx, g.L_over_d
        self.pinned = g.stratum_H_over_d is not None
        q = (Sx - a0 ** 2 * m) / self.EI
        self.r = (-q + 0j) ** 0.25 * np.array([1, 1j, -1, -1j])
        self.zref = np.where(self.r.real > 0, self.L, 0.0)

    def hom(self, z, der):
        return self.r ** der * np.exp(self.r * (z - self.zref))

    def part(self, z, der):
        """Derivatives of z exp(r (z - zref)), the secular particular solutions."""
        e = np.exp(self.r * (z - self.zref))
        r = self.r
        return {0: z * e, 1: (1 + r * z) * e, 2: (2 * r + r * r * z) * e,
                3: (3 * r * r + r ** 3 * z) * e}[der]

    def tip_rows(self, f):
        L = self.L
        return [f(L, 0), f(L, 2)] if self.pinned else [f(L, 2), f(L, 3)]

    def loaded(self, H, M):
        """Coefficients of the pile under the head loads H, M."""
        rows = [self.EI * self.hom(0.0, 3), self.EI * self.hom(0.0, 2)] + self.tip_rows(self.hom)
        return np.linalg.solve(np.array(rows), np.array([H, M, 0, 0], complex))

    def head(self, C, P=None):
        """(u, phi) at the head for homogeneous coefficients C (and particular ones P)."""
        u, du = self.hom(0.0, 0) @ C, self.hom(0.0, 1) @ C
        if P is not None:
            u, du = u + self.part(0.0, 0) @ P, du + self.part(0.0, 1) @ P
        return np.array([u, -du])

    def receiver(self, C, psi):
        """Head (u, phi) of an unloaded pile in the soil field psi * u_source(z)."""
        P = self.S * psi * C / (4 * self.EI * self.r ** 3)
        rows = [self.hom(0.0, 3), self.hom(0.0, 2)] + self.tip_rows(self.hom)
        rhs = -np.array([self.part(0.0, 3) @ P, self.part(0.0, 2) @ P]
                        + [row @ P for row in self.tip_rows(self.part)])
        D = np.linalg.solve(np.array(rows), rhs)
        return self.head(D, P)


class _Axial:
    """Bar on Winkler springs: EA w'' - (Sz - Omega^2 m) w = -Sz w_soil (z down).

    Head force P = -EA w'(0); tip on the half-space disc (EA w'(L) + K_tip w(L) = 0,
    floating pile) or fixed at the rock (w(L) = 0).
    """

    def __init__(self, g, a0):
        Ep, A, I, m, _, Sz = _pile_constants(g, a0)
        self.EA, self.S, self.L = Ep * A, Sz, g.L_over_d
        self.fixed = g.stratum_H_over_d is not None
        mu = np.sqrt((Sz - a0 ** 2 * m) / self.EA + 0j)
        self.r = np.array([mu, -mu])
        self.zref = np.array([self.L, 0.0])
        nu = g.nu
        Vla = 3.4 / (math.pi * (1 - nu))
        self.K_tip = (1.0 / (1 - nu * nu) * (1 + 2j * g.zeta)
                      + 1j * a0 * (1.0 / (2 * (1 + nu))) * Vla * math.pi / 4)

    def hom(self, z, der):
        return self.r ** der * np.exp(self.r * (z - self.zref))

    def part(self, z, der):
        e = np.exp(self.r * (z - self.zref))
        return {0: z * e, 1: (1 + self.r * z) * e}[der]

    def tip_row(self, f):
        L = self.L
        return f(L, 0) if self.fixed else self.EA * f(L, 1) + self.K_tip * f(L, 0)

    def loaded(self, P):
        rows = [-self.EA * self.hom(0.0, 1), self.tip_row(self.hom)]
        return np.linalg.solve(np.array(rows), np.array([P, 0], complex))

    def head(self, C, Pp=None):
        w = self.hom(0.0, 0) @ C
        return w + (self.part(0.0, 0) @ Pp if Pp is not None else 0.0)

    def receiver(self, C, psi):
        """Head w of an unloaded pile in the soil field psi * w_source(z)."""
        Pp = -self.S * psi * C / (2 * self.EA * self.r)
        rows = [self.hom(0.0, 1), self.tip_row(self.hom)]
        rhs = -np.array([self.part(0.0, 1) @ Pp, self.tip_row(self.part) @ Pp])
        D = np.linalg.solve(np.array(rows), rhs)
        return self.head(D, Pp)


def single_pile(g: PileGroup, a0: float):
    """Head stiffness of one vertical pile: (k_lat (2x2 on [u, phi]), k_axial).

    Units: Es d (translation), Es d^2 (coupling), Es d^3 (rotation); H = k_uu u + k_up phi,
    M = k_pu u + k_pp phi with the moment and the rotation about +y.
    """
    lat, ax = _Lateral(g, a0), _Axial(g, a0)
    F = np.column_stack([lat.head(lat.loaded(1.0, 0.0)), lat.head(lat.loaded(0.0, 1.0))])
    return np.linalg.inv(F), 1.0 / ax.head(ax.loaded(1.0))


def _psi(s, V, a0, zeta, propagating=1.0):
    """Cylindrical-wave attenuation; ``propagating`` in [0, 1] scales the travelling-wave
    phase (0 below a stratum's cut-off, where the waves do not propagate)."""
    return np.sqrt(1.0 / (2 * s)) * np.exp(-(zeta + 1j * propagating) * a0 * s / V)


def propagation(g: PileGroup, a0: float) -> tuple[float, float]:
    """How far the shear and the compression waves propagate at ``a0``, in [0, 1]: 1 in a
    half-space; in a stratum 0 below its cut-offs (shear ``pi / (2 H/d)``, compression
    that times ``V_La / Vs``), with a smooth step."""
    if g.stratum_H_over_d is None:
        return 1.0, 1.0
    Vla = 3.4 / (math.pi * (1 - g.nu))
    a_s = math.pi / (2.0 * g.stratum_H_over_d)
    return float(_smooth_step(a0 / a_s)), float(_smooth_step(a0 / (a_s * Vla)))


def group_stiffness(g: PileGroup, a0: float) -> np.ndarray:
    """Cap stiffness of the group at one frequency.

    Parameters
    ----------
    g : PileGroup
    a0 : float
        Dimensionless frequency ``Omega d / cs``.

    Returns
    -------
    ndarray, shape (3, 3), complex
        On ``[u, w, phi]``, in Es d^n (n = 1 translations, 2 coupling, 3 rotation).
    """
    lat, ax = _Lateral(g, a0), _Axial(g, a0)
    C_H, C_M, C_P = lat.loaded(1.0, 0.0), lat.loaded(0.0, 1.0), ax.loaded(1.0)
    f_loc = np.zeros((3, 3), complex)  # local (lateral, axial, rotation) head flexibility
    f_loc[np.ix_([0, 2], [0, 2])] = np.column_stack([lat.head(C_H), lat.head(C_M)])
    f_loc[1, 1] = ax.head(C_P)
    pos = g.positions()
    N = len(pos)
    Vla = 3.4 / (math.pi * (1 - g.nu))
    prop_s, prop_c = propagation(g, a0)
    cache = {}
    F = np.zeros((3 * N, 3 * N), complex)
    # global (u, w up, phi) -> the pile's (lateral, axial, phi): a pile raked outward by t
    # at x > 0 runs from its head down to +x, its axis upward is (-sin t, cos t)
    R = [np.array([[math.cos(t), math.sin(t), 0], [-math.sin(t), math.cos(t), 0], [0, 0, 1]])
         for t in g.rakes()]
    for i in range(N):
        for j in range(N):
            if i == j:
                fij = f_loc
            else:
                dx, dy = pos[j] - pos[i]
                s = math.hypot(dx, dy)
                cos2 = (dx / s) ** 2
                key = (round(s, 9), round(cos2, 9))
                fij = cache.get(key)
                if fij is None:
                    psi_h = (_psi(s, Vla, a0, g.zeta, prop_s) * cos2
                             + _psi(s, 1.0, a0, g.zeta, prop_s) * (1 - cos2))
                    psi_v = _psi(s, 1.0, a0, g.zeta, prop_c)
                    fij = np.zeros((3, 3), complex)
                    fij[np.ix_([0, 2], [0, 2])] = np.column_stack(
                        [lat.receiver(C_H, psi_h), lat.receiver(C_M, psi_h)])
                    fij[1, 1] = ax.receiver(C_P, psi_v)
                    cache[key] = fij
            F[3 * i:3 * i + 3, 3 * j:3 * j + 3] = R[i].T @ fij @ R[j]
    T = np.zeros((3 * N, 3))
    for i in range(N):
        T[3 * i:3 * i + 3] = [[1, 0, 0], [0, 1, -pos[i, 0]], [0, 0, 1]]
    return T.T @ np.linalg.solve(F, T)


def pile_group_table(g: PileGroup | None = None, a0=None) -> ImpedanceTable:
    """Table of zz, hh, hr, rh, rr (``K / (Es d^n)`` against a0) of a pile group.

    ``a0`` defaults to the paper's grid, 100 points in 0 < a0 <= 1.  In the CSV contract
    ``hr`` is the moment per unit horizontal displacement (K[phi, u]) and ``rh`` the force
    per unit rotation (K[u, phi]).
    """
    g = g or PileGroup()
    a0 = np.linspace(0.01, 1.0, 100) if a0 is None else np.asarray(a0, dtype=float)
    if np.any(a0 <= 0) or not np.all(np.isfinite(a0)):
        raise PileGroupError("frequencies a0 must be positive and finite")
    K = np.array([group_stiffness(g, float(a)) for a in a0])
    comps = {"zz": K[:, 1, 1], "hh": K[:, 0, 0], "hr": K[:, 2, 0], "rh": K[:, 0, 2],
             "rr": K[:, 2, 2]}
    soil = ("half-space, floating piles" if g.stratum_H_over_d is None else
            f"stratum H/d = {g.stratum_H_over_d:g} on rigid rock, end-bearing piles")
    p = asdict(g)
    comments = [f" pile-group generator (BDWF + interaction factors): {g.rows}x{g.cols} group, "
                f"{soil}",
                " " + ", ".join(f"{k} = {v}" for k, v in p.items()),
                " dimensionless K / (Es d^n), n = 1 (zz, hh), 2 (hr, rh), 3 (rr); "
                "a0 = Omega d / Vs; see soil_fmu/pilegroup.py for the model and its limits"]
    return ImpedanceTable(a0, "a0", comps, comments, source="pile-group generator")
