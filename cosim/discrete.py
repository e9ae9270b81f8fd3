"""Exact discretization of ``z' = Ac z + Bc f(t)`` for cubic Hermite forcing.

Over a step h the forcing is the cubic Hermite interpolant of ``f`` and ``f'`` at the step
ends, and the linear part is integrated without error::

    z_(k+1) = e^(Ac h) z_k + W0 Bc f_k + W1 Bc f'_k + W2 Bc f_(k+1) + W3 Bc f'_(k+1),

with ``W_m`` the matrix functions of the integrals ``int_0^h e^(Ac (h - tau)) tau^m / m!
d tau`` (m = 0..3; :func:`hermite_weights`).  The recursion runs in a unitary basis where
it decouples into scalar first-order filters (``scipy.signal.lfilter``), so a 250 s run at
h = 1e-4 s takes about a second:

* **modal** (:class:`ModalPropagator`): ``Ac = X diag(lambda) X^-1``; each mode is one
  filter, and of a conjugate pair only one member is propagated.  Its round-off grows with
  the eigenvector condition number ``cond(X)``, which is infinite for a defective system
  (a Jordan block: two modes that have merged).
* **Schur** (:class:`SchurPropagator`): ``D^-1 Ac D = Z T Z^H`` with ``D`` the diagonal
  balancing of ``Ac`` (``scipy.linalg.matrix_balance``), ``Z`` unitary, ``T`` upper
  triangular (complex Schur form).  ``e^(T h)`` and the ``W_m(T)`` are upper triangular
  too, so the recursion is solved row by row from the last: row ``i`` is a scalar filter
  whose input is its forcing plus ``sum_(j>i) [e^(T h)]_ij p_j`` of the rows already
  solved.  No eigenvectors: exact for any matrix, defective ones included, at about twice
  the modal cost.

:func:`propagator` takes the modal one while ``cond(X) <= MODAL_CONDITION`` (round-off
below about 1e-10 of the response) and the Schur one otherwise (a defective system has
``cond(X)`` of 1e11 and more).
"""

from __future__ import annotations

import numpy as np
from scipy import linalg, signal

from ssi_kernel.lti import polynomial_input_maps

#: the largest eigenvector condition number for which the modal propagator is used: its
#: round-off grows like cond(X) eps; measured 2026-12-17 on the 250 s run-up at 0.1 ms, the
#: modal and the Schur recursion differ by 6.5e-12 of the peak at cond 2.9e6 (the
#: half-space's response-weighted fit) and 3.8e-13 at 2.4e7 (the stratum's Q^-1 P), and the
#: Schur one costs twice as much
MODAL_CONDITION = 1e8


def hermite_weights(T: np.ndarray, h: float):
    """The exact step of ``p' = T p + g(t)`` with cubic Hermite forcing.

    Parameters
    ----------
    T : ndarray, shape (N, N) or (N,)
        The system matrix [1/s], or its eigenvalues (then every result is the diagonal of
        the matrix function, shape (N,)).
    h : float
        Step [s].

    Returns
    -------
    E, W0, W1, W2, W3 : ndarray
        ``p_(k+1) = E p_k + W0 g_k + W1 g'_k + W2 g_(k+1) + W3 g'_(k+1)``, ``E = e^(T h)``;
        from the Van Loan exponential of the block matrix
        ``[[T h, I, 0, 0, 0], [0, 0, I, 0, 0], [0, 0, 0, I, 0], [0, 0, 0, 0, I], 0]``
        (the step mapped to the unit interval, so that every block is of order one and
        none is lost to round-off), whose first block row holds ``e^(T h)`` and
        ``int_0^1 e^(T h (1 - sigma)) sigma^m / m! d sigma``.
    """
    T = np.asarray(T, dtype=complex)
    if T.ndim == 1:  # eigenvalues: a 5 x 5 exponential per mode, all in one call
        M = np.zeros((len(T), 5, 5), complex)
        M[:, 0, 0] = T * h
        for b in range(4):
            M[:, b, b + 1] = 1.0
        E = linalg.expm(M) if len(T) else np.zeros((0, 5, 5), complex)
        Phi, I0, I1, I2, I3 = (E[:, 0, b] for b in range(5))
        return (Phi, h * (I0 - 6 * I2 + 12 * I3), h ** 2 * (I1 - 4 * I2 + 6 * I3),
                h * (6 * I2 - 12 * I3), h ** 2 * (-2 * I2 + 6 * I3))
    N = T.shape[0]
    I = np.eye(N)
    # on the unit interval (tau = h sigma) every block is O(1): the exponential of
    # [[T h, I, 0, 0, 0], [0, 0, I, 0, 0], ...] holds e^(T h) and
    # I_m = int_0^1 e^(T h (1 - sigma)) sigma^m / m! d sigma
    M = np.zeros((5 * N, 5 * N), complex)
    M[:N, :N] = T * h
    for b in range(4):
        M[b * N:(b + 1) * N, (b + 1) * N:(b + 2) * N] = I
    E = linalg.expm(M)
    Phi = E[:N, :N]
    I0, I1, I2, I3 = (E[:N, (b + 1) * N:(b + 2) * N] for b in range(4))
    # g(tau) = c0 + c1 tau + c2 tau^2 + c3 tau^3, the cubic Hermite through g0, g'0, g1, g'1:
    # c0 = g0, c1 = g'0, c2 = 3 (g1 - g0)/h^2 - (2 g'0 + g'1)/h,
    # c3 = 2 (g0 - g1)/h^3 + (g'0 + g'1)/h^2, and int e^(T (h - tau)) tau^m = m! h^(m+1) I_m
    W0 = h * (I0 - 6 * I2 + 12 * I3)
    W1 = h ** 2 * (I1 - 4 * I2 + 6 * I3)
    W2 = h * (6 * I2 - 12 * I3)
    W3 = h ** 2 * (-2 * I2 + 6 * I3)
    return Phi, W0, W1, W2, W3


def hermite_step(Ac: np.ndarray, Bc: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact step of ``z' = Ac z + Bc f(t)`` with cubic Hermite forcing, as two real
    matrices.

    Parameters
    ----------
    Ac : ndarray, shape (N, N)
        System matrix [1/s].
    Bc : ndarray, shape (N, n)
        Input matrix.
    h : float
        Step [s].

    Returns
    -------
    Phi : ndarray, shape (N, N)
        ``e^(Ac h)``.
    H : ndarray, shape (N, 4 n)
        ``[W0 Bc, W1 Bc, W2 Bc, W3 Bc]`` (:func:`hermite_weights`), so that
        ``z_(k+1) = Phi z_k + H [f_k; f'_k; f_(k+1); f'_(k+1)]``: with the polynomial
        input maps ``G_k = int_0^h e^(Ac (h - tau)) Bc tau^k / k! d tau``
        (:func:`ssi_kernel.lti.polynomial_input_maps`, one balanced exponential of the
        size of the state plus four inputs) and the Hermite cubic's Taylor coefficients
        ``c2 = 6 (f1 - f0) / h^2 - (4 f'0 + 2 f'1) / h``,
        ``c3 = 12 (f0 - f1) / h^3 + 6 (f'0 + f'1) / h^2``.
    """
    Phi, (G0, G1, G2, G3) = polynomial_input_maps(Ac, Bc, h, degree=3)
    H = np.hstack([G0 - 6 / h ** 2 * G2 + 12 / h ** 3 * G3,
                   G1 - 4 / h * G2 + 6 / h ** 2 * G3,
                   6 / h ** 2 * G2 - 12 / h ** 3 * G3,
                   -2 / h * G2 + 6 / h ** 2 * G3])
    return Phi, H


class _Propagator:
    """The recursion in a basis ``z = V p``: ``advance`` maps the stacked forcing of a
    chunk of steps to the states ``p`` at the chunk's step ends; ``outputs`` maps ``p`` to
    the rows ``Rz z`` (real)."""

    kind = ""
    V: np.ndarray
    weight: np.ndarray  # 2 for one member of a conjugate pair (its mirror left out)

    def outputs(self, Rz: np.ndarray):
        """``(re, im)`` parts of ``Rz V`` (times the pair weights): ``Rz z = re @ p.re -
        im @ p.im``."""
        R = (Rz @ self.V) * self.weight[None, :]
        return np.ascontiguousarray(R.real), np.ascontiguousarray(R.imag)

    def state(self) -> np.ndarray:
        """The physical state ``z = Re(V (weight p))`` after the last step."""
        return (self.V @ (self.weight * self.p)).real

    def set_state(self, z) -> None:
        """Start the next step from the physical state ``z`` (another propagator's, e.g.
        of a system whose coefficients changed): ``p`` with ``Re(V (weight p)) = z``."""
        self.p = self._coordinates(np.asarray(z, float))


class ModalPropagator(_Propagator):
    """Modal recursion (module docstring): one filter per mode, one member per pair."""

    kind = "modal"

    def __init__(self, lam, X, Xinv, Bc, h):
        keep = np.flatnonzero(lam.imag >= 0)
        weight = np.where(lam.imag[keep] > 0, 2.0, 1.0)
        if len(keep) + int(np.sum(lam.imag > 0)) != len(lam):  # not in exact pairs
            keep, weight = np.arange(len(lam)), np.ones(len(lam))
        self.V, self.weight = X[:, keep], weight
        self._Xinv = Xinv[keep]
        G = (Xinv @ Bc)[keep]
        self.a, W0, W1, W2, W3 = hermite_weights(lam[keep], h)
        Gw = np.hstack([G * W[:, None] for W in (W0, W1, W2, W3)])
        self.Gw_re, self.Gw_im = np.ascontiguousarray(Gw.real), np.ascontiguousarray(Gw.imag)
        self.p = np.zeros(len(keep), complex)

    def _coordinates(self, z):
        return self._Xinv @ z  # a conjugate pair's kept member carries weight 2

    def advance(self, FsT: np.ndarray) -> np.ndarray:
        m = FsT.shape[1]
        b = np.empty((len(self.p), m), complex)
        b.real[...] = self.Gw_re @ FsT
        b.imag[...] = self.Gw_im @ FsT
        P = np.empty_like(b)
        for j in range(len(self.p)):
            P[j] = signal.lfilter([1.0], [1.0, -self.a[j]], b[j], zi=[self.a[j] * self.p[j]])[0]
        self.p = P[:, -1].copy()
        return P


class SchurPropagator(_Propagator):
    """Triangular recursion in the complex Schur basis (module docstring)."""

    kind = "Schur"

    def __init__(self, Ac, Bc, h):
        # balanced first (D^-1 Ac D, D diagonal powers of 2: exact), else the Schur form
        # of a strongly non-normal Ac (state units m, m/s, m s) has off-diagonal entries
        # 1e3 times its eigenvalues and the recursion loses digits to them
        Ab, (d, _) = linalg.matrix_balance(Ac, permute=False, separate=True)
        T, Z = linalg.schur(Ab.astype(complex), output="complex")
        self.V, self.weight = d[:, None] * Z, np.ones(Z.shape[1])
        self._Z, self._d = Z, d
        Phi, W0, W1, W2, W3 = hermite_weights(T, h)
        G = Z.conj().T @ (Bc / d[:, None])
        self.Phi = np.triu(Phi)
        self.a = np.diag(self.Phi).copy()
        Gw = np.hstack([W @ G for W in (W0, W1, W2, W3)])
        self.Gw_re, self.Gw_im = np.ascontiguousarray(Gw.real), np.ascontiguousarray(Gw.imag)
        self.p = np.zeros(Z.shape[1], complex)

    def _coordinates(self, z):
        return self._Z.conj().T @ (z / self._d)  # Z unitary: V p = d Z Z^H (z / d) = z

    def advance(self, FsT: np.ndarray) -> np.ndarray:
        N, m = len(self.p), FsT.shape[1]
        b = np.empty((N, m), complex)
        b.real[...] = self.Gw_re @ FsT
        b.imag[...] = self.Gw_im @ FsT
        P = np.empty_like(b)
        start = np.empty((N, m), complex)  # p_j at the start of each step of the chunk
        for i in range(N - 1, -1, -1):
            x = b[i]
            if i + 1 < N:
                x = x + self.Phi[i, i + 1:] @ start[i + 1:]
            P[i] = signal.lfilter([1.0], [1.0, -self.a[i]], x, zi=[self.a[i] * self.p[i]])[0]
            start[i, 0] = self.p[i]
            start[i, 1:] = P[i, :-1]
        self.p = P[:, -1].copy()
        return P


def propagator(Ac: np.ndarray, Bc: np.ndarray, h: float, kind: str | None = None
               ) -> tuple[_Propagator, dict]:
    """The exact recursion of ``z' = Ac z + Bc f`` on steps of ``h`` (module docstring):
    modal while the eigenvectors are well conditioned, Schur otherwise (``kind``
    ``"modal"`` or ``"Schur"`` takes that one without the condition number: a system
    close to one already judged).  Returns the propagator and facts for the run's
    metadata (``eigenvalues``, the eigenvector condition number, the kind)."""
    lam, X = np.linalg.eig(Ac)
    if kind is None:
        with np.errstate(all="ignore"):
            cond = float(np.linalg.cond(X))
    else:
        cond = 0.0 if kind == "modal" else float("inf")
    facts = {"coupled_eigenvalues": lam.tolist(), "eigenvector_condition": cond}
    if np.isfinite(cond) and cond <= MODAL_CONDITION:
        prop = ModalPropagator(lam, X, np.linalg.inv(X), Bc, h)
    else:
        prop = SchurPropagator(Ac, Bc, h)
    facts["integrator"] = prop.kind
    return prop, facts
