"""A nearly constant loss factor over a finite band, causal: relaxation terms.

A table computed with frequency-independent (hysteretic) material damping, a complex
modulus ``E (1 + i eta)``, keeps ``Im K / Re K`` near constant down to its lowest row,
which no causal model can do down to ``Omega = 0``.  Over a finite band
``[Omega_F, Omega_top]`` it can, at a price: relaxation mechanisms spread over the band
(the constant-Q models of seismology, Liu, Anderson & Kanamori 1976, Emmerich & Korn
1987; causal hysteretic damping, Makris 1997) make a causal modulus factor

    S(s) = c0 + eta sum_k b_k s / (s + w_k),     b_k >= 0,

whose loss ``Im S / Re S`` is ``eta`` over the band (:func:`modulus_factor`: the weights
from a non-negative least squares on a logarithmic grid, linear in them), with
``Re S(i Omega_F) = 1``.  The price is the drift of ``Re S`` that
Kramers-Kronig demands: about ``(2 eta / pi) ln(Omega / Omega_F)`` (0.147 per decade at
``eta = 0.1``), above 1 over the band and below 1 under ``Omega_F``, down to ``S(0) =
c0``.

Each DOF has its own loss ``eta_i`` (:func:`dof_losses`: ``Im K ~ H0 + Omega C``
through the two lowest rows, material damping and the radiation's slope, ``eta_i = H0_ii /
Re K_ii``).  The table's elastic part ``K_el,ij = K_ij / sqrt((1 + i eta_i)(1 + i eta_j))``
is causal: it is fitted as any table (:func:`soil_fmu.fitting.fit_table` with
``keep_damping_from``), and the model is ``diag(S) K_el diag(S)`` (:func:`two_sided`,
``2 m n`` more states) with ``S_i^2`` of loss ``eta_i`` (:func:`diagonal_factor`): every
entry keeps its loss factor over the band and the model its reciprocity; its ``Re K`` is
the table's at ``Omega_F`` and drifts away from it as above, its ``K(0)`` is the causal
model's, ``S_i(0) S_j(0)`` times the table's.

Frequencies in rad/s, ``K`` (nf, n, n) [N/m] scaled as the model.
"""

from __future__ import annotations

import math

import numpy as np

from .model import SoilModel

#: relaxation frequencies per decade (the ripple of g over the band: 0.07 %)
PER_DECADE = 2
#: the relaxation frequencies reach this factor beyond each end of the band
MARGIN = 3.0


def relaxation_spectrum(omega_lo: float, omega_hi: float,
                        per_decade: int = PER_DECADE) -> tuple[np.ndarray, np.ndarray]:
    """Relaxation frequencies ``w_k`` [rad/s] and weights ``a_k >= 0`` with
    ``g(Omega) = sum_k a_k Omega w_k / (Omega^2 + w_k^2) ~ 1`` on ``[omega_lo, omega_hi]``.

    Parameters
    ----------
    omega_lo, omega_hi : float
        The band [rad/s], ``0 < omega_lo < omega_hi``.
    per_decade : int
        Relaxation frequencies per decade, spread from ``omega_lo / MARGIN`` to
        ``omega_hi * MARGIN``.

    Returns
    -------
    w, a : ndarray, shape (m,)
    """
    from scipy.optimize import nnls

    lo, hi = omega_lo / MARGIN, omega_hi * MARGIN
    m = max(2, int(math.ceil(per_decade * math.log10(hi / lo))) + 1)
    w = np.geomspace(lo, hi, m)
    grid = np.geomspace(omega_lo, omega_hi, 20 * m)
    G = grid[:, None] * w[None] / (grid[:, None] ** 2 + w[None] ** 2)
    a, _ = nnls(G, np.ones(len(grid)))
    keep = a > 0
    return w[keep], a[keep]


def loss_shape(omega, w, a) -> np.ndarray:
    """``g(Omega) = sum_k a_k Omega w_k / (Omega^2 + w_k^2)`` at ``omega`` [rad/s]."""
    om = np.asarray(omega, float)[:, None]
    return np.sum(a[None] * om * w[None] / (om ** 2 + w[None] ** 2), axis=1)


def hysteretic_matrix(omega, K) -> np.ndarray:
    """``H0``: the frequency-independent part of the table's ``Im K`` at its lowest rows
    (:func:`soil_fmu.losses.hysteretic_part`: ``Im K ~ H0 + Omega C`` through the two
    lowest rows, positive semidefinite).  Shape (n, n)."""
    from .losses import hysteretic_part

    return hysteretic_part(omega, K)[0]


def modulus_factor(omega_f: float, omega_top: float, eta: float):
    """The causal constant-loss factor ``S(s)`` of a modulus, as relaxation terms:

        S(s) = c0 + eta sum_k b_k s / (s + w_k),   c0 = 1 - eta sum_k b_k F^2 / (F^2 + w_k^2),

    so that ``Re S(i F) = 1`` (``F = omega_f``), with ``w_k`` of :func:`relaxation_spectrum`
    and ``b_k >= 0`` from the non-negative least squares of ``Im S = eta Re S`` on a
    logarithmic grid of ``[omega_f, omega_top]`` (linear in ``b``):
    ``sum_k b_k (O w_k / (O^2 + w_k^2) - eta (O^2 / (O^2 + w_k^2)
    - F^2 / (F^2 + w_k^2))) = 1`` at every grid frequency ``O``: the loss ``Im S / Re S``
    is ``eta`` over the band.

    Returns
    -------
    w : ndarray, shape (m,)
        Relaxation frequencies [rad/s].
    residues : ndarray, shape (m,)
        ``-eta b_k w_k``: ``S(s) = d + sum_k residues_k / (s + w_k)``.
    d : float
        ``S(infinity)``.
    """
    from scipy.optimize import nnls

    w, _ = relaxation_spectrum(omega_f, omega_top)
    grid = np.geomspace(omega_f, omega_top, 20 * len(w))[:, None]
    at_f = omega_f ** 2 / (omega_f ** 2 + w[None] ** 2)
    G = (grid * w[None] - eta * grid ** 2) / (grid ** 2 + w[None] ** 2) + eta * at_f
    b, _ = nnls(G, np.ones(len(grid)))  # some b_k may be 0: the grid is kept whole
    c0 = 1.0 - eta * float(np.sum(b * omega_f ** 2 / (omega_f ** 2 + w ** 2)))
    return w, -eta * b * w, c0 + eta * float(b.sum())


def factor_response(omega, w, residues, d) -> np.ndarray:
    """``S(i Omega)`` of relaxation terms ``S(s) = d + sum_k residues_k / (s + w_k)``:
    shape (nf,) for scalar ``residues`` (m,) and ``d``, (nf, n) for a diagonal factor's
    ``residues`` (m, n) and ``d`` (n,)."""
    s = 1j * np.asarray(omega, float)
    r = np.asarray(residues)
    if r.ndim == 1:
        return d + np.sum(r[None] / (s[:, None] + w[None]), axis=1)
    return np.asarray(d)[None] + np.sum(r[None] / (s[:, None, None] + w[None, :, None]),
                                        axis=1)


def dof_losses(omega, K) -> np.ndarray:
    """Per DOF the frequency-independent loss factor ``eta_i = H0_ii / Re K_ii`` at the
    lowest row (:func:`hysteretic_matrix`), 0 where ``Re K_ii <= 0``.  Shape (n,)."""
    H0 = hysteretic_matrix(omega, K)
    j = int(np.argmin(np.asarray(omega, float)))
    re = np.diag(np.asarray(K)[j].real)
    return np.where(re > 0, np.diag(H0) / np.where(re > 0, re, 1.0), 0.0)


def diagonal_factor(omega_f: float, omega_top: float, etas):
    """Per DOF the square root of the constant-loss factor, ``S_i`` with ``S_i^2`` of loss
    ``eta_i`` (``S_i`` of :func:`modulus_factor` with ``tan(arctan(eta_i) / 2)``, scaled so
    that ``Re S_i(iF)^2 = 1``), all on the same relaxation frequencies: the model
    ``diag(S) K_el diag(S)`` (:func:`two_sided`) keeps every entry's loss and its
    reciprocity.  Returns ``(w (m,), residues (m, n), d (n,))``."""
    cols, ds = [], []
    for eta in np.asarray(etas, float):
        half = math.tan(math.atan(max(eta, 0.0)) / 2)
        w, r, d = modulus_factor(omega_f, omega_top, half)  # the same w for every eta
        g = 1.0 / math.sqrt(1.0 - half * half)  # Re (1 + i half)^2 g^2 = 1
        cols.append(r * g)
        ds.append(d * g)
    return w, np.stack(cols, axis=1), np.array(ds)


def two_sided(model: SoilModel, w, residues, d) -> SoilModel:
    """The model ``diag(S) K diag(S)`` (:func:`diagonal_factor`'s ``S``): the series
    connections ``K S`` (:func:`times_factor`) and then ``S (K S)``.

    With ``S(s) = d + c (sI - a)^-1 b`` and ``G(s) = D0 + s D1 + C (sI - A)^-1 B``, the
    left product is ``S G = d G + c (sI - a)^-1 [b (D0 u + C x) + a b D1 u] + c b D1 u``:
    ``A' = [[A, 0], [b C, a]]``, ``B' = [B; b D0 + a b D1]``, ``C' = [d C, c]``,
    ``D0' = d D0 + c b D1``, ``D1' = d D1``."""
    a, b, c, dm = _diagonal_system(w, residues, d)
    G = times_factor(model, w, residues, d)
    nx, ns = G.n_states, a.shape[0]
    A = np.zeros((nx + ns, nx + ns))
    A[:nx, :nx] = G.A
    A[nx:, :nx] = b @ G.C
    A[nx:, nx:] = a
    B = np.vstack([G.B, b @ G.D0 + a @ b @ G.D1])
    C = np.hstack([dm @ G.C, c])
    return SoilModel(A, B, C, dm @ G.D0 + c @ b @ G.D1, dm @ G.D1, model.dofs,
                     model.scaling_length, metadata=dict(model.metadata))


def _diagonal_system(w, residues, d):
    """``(a, b, c, d)`` of ``S(s) = diag(d) + sum_k diag(residues_k) / (s + w_k)`` on n DOFs
    (``residues`` (m, n), ``d`` (n,)): ``a = -diag(w) (x) I``, ``b = 1 (x) I``,
    ``c = [diag(residues_1) ... diag(residues_m)]``."""
    r = np.asarray(residues, float)
    m, n = r.shape
    eye = np.eye(n)
    a = np.kron(np.diag(-np.asarray(w, float)), eye)
    b = np.kron(np.ones((m, 1)), eye)
    c = np.hstack([np.diag(r[k]) for k in range(m)])
    return a, b, c, np.diag(np.asarray(d, float))


def times_factor(model: SoilModel, w, residues, d) -> SoilModel:
    """The model ``K(s) S(s)`` (:func:`diagonal_factor`'s diagonal ``S``): the series
    connection ``q -> S -> K``, states ``[x_S (m n); x_K]``.

    With ``S(s) = d + c (sI - a)^-1 b`` (:func:`_diagonal_system`) and ``K(s) = D0 + s D1 +
    C (sI - A)^-1 B``:

        K S = (D0 + C (sI - A)^-1 B) S + D1 (s d + c b + c a (sI - a)^-1 b),

    so ``A' = [[a, 0], [B c, A]]``, ``B' = [b; B d]``, ``C' = [D0 c + D1 c a, C]``,
    ``D0' = D0 d + D1 c b``, ``D1' = D1 d``.
    """
    a, b, c, dm = _diagonal_system(w, residues, d)
    ns, nx = a.shape[0], model.n_states
    A = np.zeros((ns + nx, ns + nx))
    A[:ns, :ns] = a
    A[ns:, :ns] = model.B @ c
    A[ns:, ns:] = model.A
    B = np.vstack([b, model.B @ dm])
    C = np.hstack([model.D0 @ c + model.D1 @ c @ a, model.C])
    return SoilModel(A, B, C, model.D0 @ dm + model.D1 @ c @ b, model.D1 @ dm, model.dofs,
                     model.scaling_length, metadata=dict(model.metadata))
