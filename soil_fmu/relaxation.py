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

The table's elastic part ``K_el = K / (1 + i eta)`` (``eta`` the block's
frequency-independent loss at its lowest rows, :func:`block_loss`: ``Im K ~ H0 + Omega C``
through the two lowest rows, material damping and the radiation's slope) is causal: it is
fitted as any table (:func:`soil_fmu.fitting.fit_table` with ``keep_damping_from``), and
the model is ``K_el(s) S(s)`` (:func:`times_factor`, ``m n`` more states): its loss factor
is the table's over the band, its ``Re K`` the table's at ``Omega_F`` and drifting away
from it as above, its ``K(0)`` the causal model's, ``c0`` times the table's.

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
    b, _ = nnls(G, np.ones(len(grid)))
    keep = b > 0
    w, b = w[keep], b[keep]
    c0 = 1.0 - eta * float(np.sum(b * omega_f ** 2 / (omega_f ** 2 + w ** 2)))
    return w, -eta * b * w, c0 + eta * float(b.sum())


def factor_response(omega, w, residues, d) -> np.ndarray:
    """``S(i Omega)`` of :func:`modulus_factor`'s terms, shape (nf,)."""
    s = 1j * np.asarray(omega, float)
    return d + np.sum(residues[None] / (s[:, None] + w[None]), axis=1)


def times_factor(model: SoilModel, w, residues, d) -> SoilModel:
    """The model ``K(s) S(s)`` (:func:`modulus_factor`'s scalar ``S`` on every DOF): the
    series connection ``q -> S -> K``, states ``[x_S (m n); x_K]``.

    With ``S(s) = d + c (sI - a)^-1 b`` (``a = -diag(w)``, ``b = 1``, ``c = residues``,
    each times the identity of the DOFs) and ``K(s) = D0 + s D1 + C (sI - A)^-1 B``:

        K S = (D0 + C (sI - A)^-1 B) S + D1 (s d + c b + c a (sI - a)^-1 b),

    so ``A' = [[a, 0], [B c, A]]``, ``B' = [b; B d]``, ``C' = [D0 c + D1 c a, C]``,
    ``D0' = D0 d + D1 c b``, ``D1' = D1 d``.
    """
    n, m = model.n_dofs, len(w)
    eye = np.eye(n)
    a = np.kron(np.diag(-np.asarray(w, float)), eye)
    b = np.kron(np.ones((m, 1)), eye)
    c = np.kron(np.asarray(residues, float)[None], eye)
    nx = model.n_states
    A = np.zeros((m * n + nx, m * n + nx))
    A[:m * n, :m * n] = a
    A[m * n:, :m * n] = model.B @ c
    A[m * n:, m * n:] = model.A
    B = np.vstack([b, model.B * d])
    C = np.hstack([model.D0 @ c + model.D1 @ c @ a, model.C])
    D0 = model.D0 * d + model.D1 @ c @ b
    return SoilModel(A, B, C, D0, model.D1 * d, model.dofs, model.scaling_length,
                     metadata=dict(model.metadata))


def block_loss(omega, K) -> float:
    """The block's frequency-independent loss factor ``eta``: the mean over its diagonal
    entries of ``H0_ii / Re K_ii`` at the lowest row (:func:`hysteretic_matrix`), 0 where
    ``Re K_ii <= 0``."""
    H0 = hysteretic_matrix(omega, K)
    j = int(np.argmin(np.asarray(omega, float)))
    re = np.diag(np.asarray(K)[j].real)
    return float(np.mean(np.where(re > 0, np.diag(H0) / np.where(re > 0, re, 1.0), 0.0)))
