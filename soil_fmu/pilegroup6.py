"""Six-DOF pile-group impedances: the generator of :mod:`soil_fmu.pilegroup` in 3D.

Same dimensionless units (lengths in d, moduli in Es, velocities in Vs; entries
``K / (Es d^n)``, :func:`soil_fmu.matrix_table.exponent`) and the same single-pile and
interaction models, with every pile head carrying six DOFs ``(ux, uy, uz, rx, ry, rz)``:

* **bending in x-z** (``ux``, ``ry``): the Winkler beam of ``pilegroup`` as in the planar
  generator; **bending in y-z** (``uy``, ``rx``): the same beam turned by 90 degrees about
  z, under which ``(uy, -rx)`` moves as ``(ux, ry)`` does (a circular pile);
* **axial** (``uz``): the Winkler bar of ``pilegroup``;
* **torsion** (``rz``): a bar ``G_p J_p theta'' - (S_t - Omega^2 rho_p J_p) theta = 0``
  (``J_p = pi d^4 / 32``, ``G_p = E_p / (2 (1 + nu_p))``, ``nu_p`` = :data:`NU_PILE`) in
  Novak's plane-strain torsional reaction of the soil per unit length, exact for a rigid
  disc rotating in an elastic plane::

      S_t = 2 pi G r0^2 [2 (1 + 2 i zeta) - x H0(x) / H1(x)],   x = Omega r0 / Vs,

  with Hankel functions of the second kind (outgoing waves for ``exp(i Omega t)``),
  whose static value is ``4 pi G r0^2`` and whose high-frequency dashpot is ``rho Vs 2 pi
  r0^3``; below a stratum's shear cut-off the radiation part (the imaginary part of the
  Hankel term) is switched off with the smooth step of the lateral dashpot.  Tip: on a
  half-space the floating pile's tip is Wolf's torsional disc (``16 G r0^3 / 3`` with
  the dashpot ``rho Vs pi r0^4 / 2``); end-bearing piles are fixed in torsion at the rock.

Interaction (Dobry & Gazetas 1988, as the planar generator): the x-bending of pile j is
felt by pile i through ``psi(s, V_La) cos^2 theta_x + psi(s, Vs) sin^2 theta_x``, the
y-bending through the same with ``theta_y``, the angle between the load direction and the
line of the two piles; the axial motion through ``psi(s, Vs)``; the cross component of a
horizontal load (the y motion from an x load, ``(psi_La - psi_s) cos sin``) is neglected,
as in the planar generator, and so is the torsional interaction of two piles (the
torsional field decays as ``(r0 / s)^2``).  The group's torsion comes from the piles'
lateral stiffnesses at their lever arms, with their interaction, and their torsion.

The rigid cap moves pile i at ``(x_i, y_i)`` by the rigid-body motion of the cap about B::

    ux_i = ux - y_i rz,  uy_i = uy + x_i rz,  uz_i = uz + y_i rx - x_i ry,
    rx_i = rx,  ry_i = ry,  rz_i = rz,

and the cap stiffness is ``T^T F^-1 T`` (F the group's flexibility on all piles' heads).
A raked pile (in the x-z plane, outer rows) turns its local frame about y: ``(ux, uz)`` and
``(rx, rz)`` with the same rotation.  For vertical piles the planar entries (uz, ux, ry)
equal the planar generator's to round-off: the two share the x-z and axial models.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np
from scipy.special import hankel2

from .matrix_table import DOFS, MatrixTable, _assemble
from .pilegroup import (
    PileGroup,
    PileGroupError,
    _Axial,
    _Lateral,
    _pile_constants,
    _psi,
    _smooth_step,
    propagation,
)

#: Poisson's ratio of the piles' material (concrete), for their shear modulus
NU_PILE = 0.25


def torsional_reaction(g: PileGroup, a0: float) -> complex:
    """Soil reaction per unit length to a unit twist of the pile, units Es d^2.

    ``S_t = 2 pi G r0^2 [2 (1 + 2 i zeta) - x H0(x)/H1(x)]`` with ``x = a0 r0`` (``d = 1``,
    ``Vs = 1``, ``r0 = 1/2``), the radiation part switched off below a stratum's cut-off.
    """
    G = 1.0 / (2 * (1 + g.nu))
    r0 = 0.5
    x = max(a0, 1e-9) * r0
    h = -x * hankel2(0, x) / hankel2(1, x)
    rad = h.imag
    if g.stratum_H_over_d is not None:
        rad *= float(_smooth_step(a0 / (math.pi / (2.0 * g.stratum_H_over_d))))
    return 2 * math.pi * G * r0 ** 2 * (2 * (1 + 2j * g.zeta) + h.real + 1j * rad)


class _Torsion:
    """Bar in torsion on the plane-strain reaction: GJ th'' - (S_t - Omega^2 rho J) th = 0.

    Head torque T = -GJ th'(0) (z down); tip on Wolf's torsional disc (floating pile) or
    fixed at the rock (end-bearing).
    """

    def __init__(self, g: PileGroup, a0: float):
        Ep, _, _, m, _, _ = _pile_constants(g, a0)
        Jp = math.pi / 32
        self.GJ = Ep / (2 * (1 + NU_PILE)) * Jp
        rho_p = m / (math.pi / 4)
        mu = np.sqrt((torsional_reaction(g, a0) - a0 ** 2 * rho_p * Jp) / self.GJ + 0j)
        self.mu, self.L = mu, g.L_over_d
        self.fixed = g.stratum_H_over_d is not None
        G, r0 = 1.0 / (2 * (1 + g.nu)), 0.5
        self.K_tip = 16 * G * r0 ** 3 / 3 * (1 + 2j * g.zeta) + 1j * a0 * G * math.pi * r0 ** 4 / 2

    def head_stiffness(self) -> complex:
        """Torque per unit head twist, ``GJ mu (GJ mu t + K) / (GJ mu + K t)`` with ``t =
        tanh(mu L)`` (floating) or ``GJ mu / t`` (fixed tip)."""
        t = np.tanh(self.mu * self.L)
        a = self.GJ * self.mu
        if self.fixed:
            return complex(a / t)
        return complex(a * (a * t + self.K_tip) / (a + self.K_tip * t))


def _rotation_about_y(t: float) -> np.ndarray:
    """Global (ux, uy, uz, rx, ry, rz) -> a pile's local frame, raked by t about y."""
    c, s = math.cos(t), math.sin(t)
    R = np.eye(6)
    for a, b in ((0, 2), (3, 5)):
        R[a, a], R[a, b], R[b, a], R[b, b] = c, s, -s, c
    return R


def group_stiffness6(g: PileGroup, a0: float) -> np.ndarray:
    """Six-DOF cap stiffness of the group at one frequency.

    Parameters
    ----------
    g : PileGroup
    a0 : float
        Dimensionless frequency ``Omega d / Vs``.

    Returns
    -------
    ndarray, shape (6, 6), complex
        On ``(ux, uy, uz, rx, ry, rz)`` about the cap centre, in Es d^n.
    """
    lat, ax, tor = _Lateral(g, a0), _Axial(g, a0), _Torsion(g, a0)
    C_H, C_M, C_P = lat.loaded(1.0, 0.0), lat.loaded(0.0, 1.0), ax.loaded(1.0)
    fxz = np.column_stack([lat.head(C_H), lat.head(C_M)])  # (ux, ry) per (H_x, M_y)
    S = np.diag([1.0, -1.0])  # (uy, rx) = S (ux, ry) of the turned pile
    f_loc = np.zeros((6, 6), complex)
    f_loc[np.ix_([0, 4], [0, 4])] = fxz
    f_loc[np.ix_([1, 3], [1, 3])] = S @ fxz @ S
    f_loc[2, 2] = ax.head(C_P)
    f_loc[5, 5] = 1.0 / tor.head_stiffness()
    pos = g.positions()
    N = len(pos)
    Vla = 3.4 / (math.pi * (1 - g.nu))
    prop_s, prop_c = propagation(g, a0)
    R = [_rotation_about_y(t) for t in g.rakes()]
    F = np.zeros((6 * N, 6 * N), complex)
    lateral_cache: dict = {}

    def lateral(s, cos2):
        key = (round(s, 9), round(cos2, 9))
        if key not in lateral_cache:
            psi = (_psi(s, Vla, a0, g.zeta, prop_s) * cos2
                   + _psi(s, 1.0, a0, g.zeta, prop_s) * (1 - cos2))
            lateral_cache[key] = np.column_stack([lat.receiver(C_H, psi),
                                                  lat.receiver(C_M, psi)])
        return lateral_cache[key]

    for i in range(N):
        for j in range(N):
            if i == j:
                fij = f_loc
            else:
                dx, dy = pos[j] - pos[i]
                s = math.hypot(dx, dy)
                fij = np.zeros((6, 6), complex)
                fij[np.ix_([0, 4], [0, 4])] = lateral(s, (dx / s) ** 2)
                fij[np.ix_([1, 3], [1, 3])] = S @ lateral(s, (dy / s) ** 2) @ S
                fij[2, 2] = ax.receiver(C_P, _psi(s, 1.0, a0, g.zeta, prop_c))
            F[6 * i:6 * i + 6, 6 * j:6 * j + 6] = R[i].T @ fij @ R[j]
    T = np.zeros((6 * N, 6))
    for i, (x, y) in enumerate(pos):
        T[6 * i:6 * i + 6] = np.eye(6)
        T[6 * i + 0, 5] = -y
        T[6 * i + 1, 5] = x
        T[6 * i + 2, 3] = y
        T[6 * i + 2, 4] = -x
    return T.T @ np.linalg.solve(F, T)


def pile_group_matrix_table(g: PileGroup | None = None, a0=None) -> MatrixTable:
    """Six-DOF table (``K / (Es d^n)`` against a0) of a pile group, every entry of every
    block the data couple.

    ``a0`` defaults to the paper's grid, 100 points in 0 < a0 <= 1.  Entries between DOFs
    that no chain of non-zero entries connects (below 1e-12 of the diagonal: zero by the
    group's symmetry) are left out of the table.
    """
    g = g or PileGroup()
    a0 = np.linspace(0.01, 1.0, 100) if a0 is None else np.asarray(a0, dtype=float)
    if np.any(a0 <= 0) or not np.all(np.isfinite(a0)):
        raise PileGroupError("frequencies a0 must be positive and finite")
    K = np.array([group_stiffness6(g, float(a)) for a in a0])
    diag = np.abs(np.einsum("kii->ki", K))
    small = np.all(np.abs(K) <= 1e-12 * np.sqrt(diag[:, :, None] * diag[:, None, :]), axis=0)
    reach = ~small | np.eye(6, dtype=bool)
    for _ in range(6):  # the blocks: DOFs connected through non-zero entries
        reach = reach | ((reach.astype(int) @ reach.astype(int)) > 0)
    entries = {(DOFS[i], DOFS[j]): K[:, i, j] for i in range(6) for j in range(6)
               if reach[i, j]}
    soil = ("half-space, floating piles" if g.stratum_H_over_d is None else
            f"stratum H/d = {g.stratum_H_over_d:g} on rigid rock, end-bearing piles")
    comments = [f" pile-group generator, six DOFs (BDWF + interaction factors + plane-strain "
                f"torsion): {g.rows}x{g.cols} group, {soil}",
                " " + ", ".join(f"{k} = {v}" for k, v in asdict(g).items())
                + f", pile Poisson's ratio {NU_PILE}",
                " dimensionless K / (Es d^n), n = 1 + [row is a rotation] + [col is a "
                "rotation]; a0 = Omega d / Vs; see soil_fmu/pilegroup6.py"]
    return _assemble(a0, "a0", entries, comments, "pile-group generator (six DOFs)",
                     where="pile-group generator")
