"""Spurious-mode removal by spectral shift ("deflation", Cazzani & Ruge 2013, section 7).

For a diagonalizable real matrix ``A = X diag(lambda) Y^T`` (``Y^T X = I``, right
eigenvectors ``x_k`` in the columns of X, left eigenvectors ``y_k`` in the columns of Y)
the rank-one updates

    A' = A + sum_k (lambda'_k - lambda_k) x_k y_k^T

move the eigenvalues ``lambda_k`` to ``lambda'_k`` and keep every right and left
eigenvector.  Unstable eigenvalues (``Re lambda >= 0``) are mirrored into the left half
plane, ``lambda' = -max(Re lambda, delta |lambda|) + i Im lambda`` (``delta`` = minimum
damping ratio given to an eigenvalue on the imaginary axis), complex pairs together so
that ``A'`` stays real.  Applied to the soil model's ``A`` it changes each spurious
term ``R_k / (s - lambda_k)`` of ``K(s)`` into ``R_k / (s - lambda'_k)`` with the same
residue ``R_k = C x_k y_k^T B``.

The paper reports that deflation sometimes fails.  Here failure is detected: when the
eigenvector matrix is ill conditioned (nearly defective A) the update is inaccurate, and
the result is checked (eigenvalues of ``A'`` against the intended ones) before it is
accepted; a :class:`DeflationError` says so otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from ssi_kernel.errors import SSIError


class DeflationError(SSIError, RuntimeError):
    """Deflation could not produce a stable matrix with the intended spectrum."""


@dataclass
class DeflationResult:
    A: np.ndarray
    original: np.ndarray  # eigenvalues that were moved
    shifted: np.ndarray  # where they went
    eigenvector_condition: float

    @property
    def changed(self) -> bool:
        return len(self.original) > 0


def unstable_eigenvalues(A: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Eigenvalues with ``Re >= -tol``."""
    if A.size == 0:
        return np.zeros(0, dtype=complex)
    lam = np.linalg.eigvals(A)
    return lam[lam.real >= -tol]


def deflate(A: np.ndarray, min_damping: float = 1e-3, check_tol: float = 1e-6) -> DeflationResult:
    """Mirror the eigenvalues of real ``A`` with ``Re >= 0`` into the left half plane.

    Returns the deflated matrix and the moved eigenvalues (before and after).  Raises
    :class:`DeflationError` if the result is not stable or its spectrum is not the one
    intended to relative accuracy ``check_tol`` (e.g. a defective A).
    """
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return DeflationResult(A.copy(), np.zeros(0, complex), np.zeros(0, complex), 1.0)
    lam, Yl, Xr = linalg.eig(A, left=True, right=True)
    bad = lam.real >= 0.0
    cond = float(np.linalg.cond(Xr))
    if not np.any(bad):
        return DeflationResult(A.copy(), np.zeros(0, complex), np.zeros(0, complex), cond)
    # normalize left eigenvectors: y_k^H x_k = 1  (scipy: a^H vl = lam vl^H ... )
    Yh = Yl.conj().T  # rows y_k^H with y_k^H A = lambda_k y_k^H
    dots = np.einsum("ij,ji->i", Yh, Xr)
    if np.any(np.abs(dots) < 1e-14 * np.linalg.norm(Yh, axis=1) * np.linalg.norm(Xr, axis=0)):
        raise DeflationError(
            "deflation failed: an unstable eigenvalue is defective (left and right eigenvectors "
            "orthogonal), so it cannot be shifted with its eigenvectors kept; change the fit "
            "order or use `method=vf`"
        )
    Yh = Yh / dots[:, None]
    new = lam.copy()
    re = np.maximum(lam.real[bad], min_damping * np.abs(lam[bad]))
    re = np.where(re > 0, re, min_damping * max(1.0, float(np.abs(lam).max())))
    new[bad] = -re + 1j * lam.imag[bad]
    update = (Xr[:, bad] * (new[bad] - lam[bad])[None, :]) @ Yh[bad]
    if np.abs(update.imag).max() > 1e-8 * max(1.0, np.abs(update).max()):
        raise DeflationError(
            "deflation failed: the unstable eigenvalues do not come in conjugate pairs "
            "numerically (ill-conditioned eigenvectors); change the fit order or use `method=vf`"
        )
    A2 = A + update.real
    got = np.linalg.eigvals(A2)
    # each intended eigenvalue must be found in the new spectrum
    scale = max(1.0, float(np.abs(new).max()))
    dist = np.abs(got[:, None] - new[None, :]).min(axis=0)
    if got.real.max() >= 0.0 or dist.max() > check_tol * scale:
        raise DeflationError(
            "deflation failed: after the spectral shift the matrix still has eigenvalues with "
            f"non-negative real part or a spectrum off by {dist.max() / scale:.2e} (relative); "
            f"eigenvector condition number {cond:.2e}. This is the failure the paper reports "
            "for the vertical half-space at M = 7: change the order (`order`) or use "
            "`method=vf`, which is stable by construction"
        )
    return DeflationResult(A2, lam[bad], new[bad], cond)
