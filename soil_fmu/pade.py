"""The paper's rational fit ``K = Q^-1 P`` (Cazzani & Ruge 2013, eq. 7) and its realization.

    P(lambda) = P0 + lambda P1 + ... + lambda^(M+1) P_(M+1),
    Q(lambda) = I  + lambda Q1 + ... + lambda^M Q_M,          lambda = i Omega,

with real ``n x n`` coefficient matrices (``n = 1`` for zz, ``n = 2`` for the
horizontal-rocking block).  The coefficients solve the linear least-squares problem

    Q(lambda_j) K_j - P(lambda_j) = 0,     j = 1..nf,

(real and imaginary parts stacked).  It decouples by rows: row ``r`` of ``P`` and ``Q``
only meets row ``r`` of ``Q K``, so each row is a separate problem with ``n (2M + 2)``
unknowns.

Conditioning.  Monomials ``lambda^k`` on the data interval are a Vandermonde basis whose
condition number grows like ``10^(M/2)`` or worse.  We therefore work in the scaled
variable ``mu = lambda / Omega_ref`` (``Omega_ref`` = largest data frequency, so the data
lie on ``mu = i x``, ``0 < x <= 1``) with the normalized data ``K / k_ref`` and expand
``P`` and ``Q`` in the *imaginary-axis Chebyshev basis*

    phi_k(mu) = i^k T_k(-i mu),   so that   phi_k(i x) = i^k T_k(x),

which are real polynomials in ``mu`` (``T_k`` has the parity of ``k``) and of modulus at
most one on the data.  The constraint ``Q(0) = I`` is imposed exactly by the basis
``psi_k = phi_k - phi_k(0)`` for ``Q``.  Columns are equilibrated before the QR-based
solve.  At M = 12 on the built-in BEM tables the least-squares matrix has a condition
number of 2e4-3e5 (reported as ``condition``), against about 1e36 for raw monomials in
Omega and 4e6-4e7 for column-scaled monomials.  The monomial coefficients in ``mu`` are
obtained afterwards by an exact change of basis.

Realization.  Polynomial division ``P = Q (D0 + mu D1) + R`` with ``deg R < M`` and the
block observer form of the strictly proper left fraction ``Q^-1 R`` give ``M n`` states::

    A = [[-a_(M-1), I, 0, ...], [-a_(M-2), 0, I, ...], ..., [-a_0, 0, ..., 0]],
    B = [r_(M-1); ...; r_0],   C = [I, 0, ..., 0],

with ``a_k = Q_M^-1 Q_k`` and ``r_k = Q_M^-1 R_k``; then the frequency scaling is undone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev as npcheb
from scipy import linalg

from ssi_kernel.errors import SSIError

from .model import ModelError, SoilModel

#: relative singular-value cut-off of the least-squares solve.  Data that are exactly
#: rational of a lower order than requested make the problem rank deficient (a common
#: factor of P and Q is free); the minimum-norm solution is taken and the spurious
#: pole-zero pairs it creates are the paper's "spurious modes" (section 7).
RCOND = 1e-12


class FitError(SSIError, ValueError):
    """A fit that cannot be computed from the given data and options."""


def imaginary_chebyshev_coefficients(degree: int) -> np.ndarray:
    """Monomial coefficients of ``phi_k(mu) = i^k T_k(-i mu)``, k = 0..degree.

    Row ``k`` holds the real coefficients of ``mu^0 .. mu^degree``.
    """
    out = np.zeros((degree + 1, degree + 1))
    for k in range(degree + 1):
        t = npcheb.cheb2poly(np.eye(degree + 1)[k])  # T_k(x) = sum t_j x^j
        for j, tj in enumerate(t):
            if tj != 0.0:  # i^k (-i mu)^j = i^(k-j) mu^j, and k - j is even
                out[k, j] = tj * (-1.0) ** ((k - j) // 2)
    return out


def imaginary_chebyshev_values(x: np.ndarray, degree: int) -> np.ndarray:
    """``phi_k(i x) = i^k T_k(x)`` for k = 0..degree, shape (len(x), degree+1)."""
    V = npcheb.chebvander(np.asarray(x, dtype=float), degree)
    return V * (1j) ** np.arange(degree + 1)[None, :]


@dataclass
class PadeFit:
    """Result of :func:`fit_pade`.

    ``P`` has shape (M+2, n, n) and ``Q`` (M+1, n, n): monomial coefficients of
    ``lambda^k`` in SI (``Q[0] = I``).  ``P_scaled``/``Q_scaled`` are the coefficients in
    ``mu = lambda / omega_ref`` for ``K / k_ref``, which is what the realization uses.
    """

    order: int
    P: np.ndarray
    Q: np.ndarray
    P_scaled: np.ndarray
    Q_scaled: np.ndarray
    omega_ref: float
    k_ref: float
    condition: float
    residual_norm: float
    rank_deficiency: int = 0

    @property
    def n(self) -> int:
        return self.P.shape[1]

    def evaluate(self, omega) -> np.ndarray:
        """``Q(i Omega)^-1 P(i Omega)`` straight from the polynomials, (nf, n, n)."""
        mu = 1j * np.asarray(omega, dtype=float) / self.omega_ref
        Pm = np.polynomial.polynomial.polyval(mu, self.P_scaled)  # (n, n, nf)
        Qm = np.polynomial.polynomial.polyval(mu, self.Q_scaled)
        Pm, Qm = np.moveaxis(Pm, -1, 0), np.moveaxis(Qm, -1, 0)
        return self.k_ref * np.linalg.solve(Qm, Pm)

    def to_model(self, dofs, scaling_length: float, metadata: dict | None = None) -> SoilModel:
        """State-space realization ``D0 + s D1 + C (sI - A)^-1 B`` with ``M n`` states."""
        A, B, C, D0, D1 = realize_left_fraction(self.P_scaled, self.Q_scaled)
        w, k = self.omega_ref, self.k_ref
        A, B, C = _balance(w * A, B, k * w * C)
        return SoilModel(A, B, C, k * D0, k * D1 / w, list(dofs), scaling_length,
                         metadata=dict(metadata or {}))


def realize_left_fraction(P: np.ndarray, Q: np.ndarray):
    """Realize ``Q(mu)^-1 P(mu)``, ``deg P = M+1``, ``deg Q = M``, as (A, B, C, D0, D1)."""
    M = Q.shape[0] - 1
    n = Q.shape[1]
    QM = Q[M]
    if M == 0:
        D0 = np.linalg.solve(Q[0], P[0])
        D1 = np.linalg.solve(Q[0], P[1])
        return np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0)), D0, D1
    if np.linalg.cond(QM) > 1e13:
        raise FitError(
            f"the leading coefficient Q_{M} of the fit is singular: the data do not support "
            f"order M = {M}; lower `order`"
        )
    D1 = np.linalg.solve(QM, P[M + 1])
    D0 = np.linalg.solve(QM, P[M] - Q[M - 1] @ D1)
    R = np.zeros((M, n, n))
    for k in range(M):
        R[k] = P[k] - Q[k] @ D0 - (Q[k - 1] @ D1 if k >= 1 else 0.0)
    a = np.linalg.solve(QM[None], Q[:M])  # a_k = QM^-1 Q_k
    r = np.linalg.solve(QM[None], R)
    N = M * n
    A = np.zeros((N, N))
    B = np.zeros((N, n))
    C = np.zeros((n, N))
    for i in range(M):
        A[i * n:(i + 1) * n, :n] = -a[M - 1 - i]
        if i + 1 < M:
            A[i * n:(i + 1) * n, (i + 1) * n:(i + 2) * n] = np.eye(n)
        B[i * n:(i + 1) * n] = r[M - 1 - i]
    C[:, :n] = np.eye(n)
    return A, B, C, D0, D1


def _balance(A, B, C):
    """Diagonal similarity that balances A (and B, C with it); K(s) is unchanged."""
    if A.size == 0:
        return A, B, C
    _, (scale, _) = linalg.matrix_balance(A, permute=False, separate=True)
    Tinv = 1.0 / scale
    return (Tinv[:, None] * A * scale[None, :], Tinv[:, None] * B, C * scale[None, :])


def minimum_samples(order: int) -> int:
    """Frequencies needed so that the least-squares problem is not underdetermined.

    Per row: ``n (M + 2) + n M`` real unknowns, ``2 n`` real equations per frequency.
    """
    return order + 1


def fit_pade(omega, K, order: int) -> PadeFit:
    """Least-squares fit of ``K_j`` (shape (nf, n, n), scaled SI) by ``Q^-1 P`` of order M.

    Parameters
    ----------
    omega : (nf,) circular frequencies [rad/s], increasing, >= 0.
    K : (nf, n, n) complex dynamic stiffness in N/m (selectively scaled).
    order : M, degree of Q (P has degree M+1).
    """
    omega = np.asarray(omega, dtype=float)
    K = np.asarray(K, dtype=complex)
    if K.ndim == 1:
        K = K[:, None, None]
    nf, n, _ = K.shape
    M = int(order)
    if M < 0:
        raise FitError(f"order M = {order} must be >= 0")
    if nf < minimum_samples(M):
        raise FitError(
            f"{nf} frequencies are too few for the Q^-1 P fit of order M = {M} "
            f"({2 * (M + 1) * n} real unknowns per row, {2 * n} equations per frequency): "
            f"use `order` = {max(0, nf - 1)} or less, or more frequencies"
        )
    omega_ref = float(omega.max())
    k_ref = float(np.max(np.abs(K[np.argmin(omega)])))
    if not (omega_ref > 0 and k_ref > 0):
        raise FitError("the data need a positive frequency and a non-zero stiffness")
    Kn = K / k_ref
    x = omega / omega_ref
    phi = imaginary_chebyshev_values(x, M + 1)  # (nf, M+2)
    psi = phi[:, 1:M + 1] - (np.arange(1, M + 1) % 2 == 0)[None, :]  # Q basis, psi_k(0)=0
    coef_phi = imaginary_chebyshev_coefficients(M + 1)
    coef_psi = coef_phi[1:M + 1, :M + 1].copy()
    coef_psi[:, 0] -= (np.arange(1, M + 1) % 2 == 0)

    Pc = np.zeros((M + 2, n, n))
    Qc = np.zeros((M, n, n))
    worst_cond, res2, min_rank = 1.0, 0.0, 0
    for r in range(n):
        # unknowns: q[k, m] (k=1..M, m=0..n-1) then p[k, c] (k=0..M+1, c=0..n-1)
        nq, npar = M * n, (M + 2) * n
        rows = np.zeros((nf, n, nq + npar), dtype=complex)
        for c in range(n):
            for m in range(n):
                rows[:, c, m:nq:n] = psi * Kn[:, m, c][:, None]
            rows[:, c, nq + c::n] = -phi
        rhs = -Kn[:, r, :]  # (nf, n)
        Areal = np.concatenate([rows.real.reshape(nf * n, -1), rows.imag.reshape(nf * n, -1)])
        breal = np.concatenate([rhs.real.reshape(-1), rhs.imag.reshape(-1)])
        keep = np.any(Areal != 0.0, axis=1) | (breal != 0.0)
        Areal, breal = Areal[keep], breal[keep]
        colnorm = np.linalg.norm(Areal, axis=0)
        colnorm[colnorm == 0] = 1.0
        scaled = Areal / colnorm
        sol, _, rank, sv = np.linalg.lstsq(scaled, breal, rcond=RCOND)
        min_rank = min(min_rank, int(rank) - Areal.shape[1])
        res2 += float(np.sum((scaled @ sol - breal) ** 2))
        sol = sol / colnorm
        worst_cond = max(worst_cond, sv[0] / sv[-1])
        Qc[:, r, :] = sol[:nq].reshape(M, n)
        Pc[:, r, :] = sol[nq:].reshape(M + 2, n)

    # change of basis to monomials in mu
    P_mu = np.einsum("kj,kab->jab", coef_phi, Pc)
    Q_mu = np.zeros((M + 1, n, n))
    Q_mu[0] = np.eye(n)
    if M:
        Q_mu += np.einsum("kj,kab->jab", coef_psi, Qc)
    powers = omega_ref ** -np.arange(M + 2)
    P_si = k_ref * P_mu * powers[:, None, None]
    Q_si = Q_mu * powers[:M + 1, None, None]
    return PadeFit(M, P_si, Q_si, P_mu, Q_mu, omega_ref, k_ref, float(worst_cond),
                   float(np.sqrt(res2)), rank_deficiency=-min_rank)


def pade_model(omega, K, order, dofs, scaling_length, metadata=None) -> tuple[PadeFit, SoilModel]:
    """Fit and realize in one call (the realization may be unstable: see deflation)."""
    fit = fit_pade(omega, K, order)
    try:
        model = fit.to_model(dofs, scaling_length, metadata)
    except np.linalg.LinAlgError as exc:
        raise ModelError(f"realization of the order-{order} fit failed: {exc}") from None
    return fit, model
