"""Exact stepping of linear time-invariant systems with polynomial inputs (numpy only).

This is the numerical kernel of both FMUs (the soil impedance and the rotor platform).
It needs nothing but numpy, because an FMU runs on a host that has Python and numpy but
not this project (nor scipy); it travels in each FMU's resources.

For ``x' = A x + B u(t)`` with an input that is a cubic over the step,
``u(tau) = c0 + c1 tau + c2 tau^2 / 2 + c3 tau^3 / 6``, the exact solution after a step h is

    x(h) = Phi x(0) + G0 c0 + G1 c1 + G2 c2 + G3 c3,
    Phi = e^(A h),   G_k = int_0^h e^(A (h - tau)) B tau^k / k! d tau,

all read off one matrix exponential of the augmented matrix (Van Loan)::

    exp(h [[A, B, 0, 0, 0], [0, 0, I, 0, 0], [0, 0, 0, I, 0], [0, 0, 0, 0, I], [0, 0, 0, 0, 0]])
      = [[Phi, G0, G1, G2, G3], ...].

:func:`expm` is the scaling-and-squaring Pade(13) algorithm of Higham (SIAM J. Matrix
Anal. Appl. 26 (2005) 1179-1193), accurate to working precision.
"""

from __future__ import annotations

import math

import numpy as np

_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
           1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
           33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential ``e^M`` by scaling and squaring with the Pade(13) approximant
    (Higham 2005), accurate to working precision relative to ``||e^M||``.

    Parameters
    ----------
    M : ndarray, shape (n, n)

    Returns
    -------
    ndarray, shape (n, n)
    """
    M = np.asarray(M, dtype=float)
    n = M.shape[0]
    if n == 0:
        return np.zeros((0, 0))
    norm = np.linalg.norm(M, 1)
    s = 0
    if norm > _THETA13:
        s = int(np.ceil(np.log2(norm / _THETA13)))
    A = M / (2.0 ** s)
    b = _PADE13
    I = np.eye(n)
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2
             + b[1] * I)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * I
    R = np.linalg.solve(V - U, V + U)
    for _ in range(s):
        R = R @ R
    return R


def balance(M: np.ndarray, max_sweeps: int = 50):
    """Diagonal similarity ``Mb = D^-1 M D`` with row and column norms equalized.

    Osborne's iteration with powers of 2 (no rounding): each sweep scales state i by the
    power of 2 nearest ``sqrt(r_i / c_i)`` (off-diagonal 1-norms of row i and column i).

    Returns
    -------
    d : ndarray, shape (n,)
        The diagonal of ``D``.
    Mb : ndarray, shape (n, n)
    """
    Mb = np.array(M, dtype=float)
    n = Mb.shape[0]
    d = np.ones(n)
    for _ in range(max_sweeps):
        done = True
        for i in range(n):
            c = np.abs(Mb[:, i]).sum() - abs(Mb[i, i])
            r = np.abs(Mb[i, :]).sum() - abs(Mb[i, i])
            if c == 0.0 or r == 0.0:
                continue
            f = 2.0 ** round(0.5 * math.log2(r / c))
            if f != 1.0 and (c * f + r / f) < 0.95 * (c + r):
                Mb[:, i] *= f
                Mb[i, :] /= f
                d[i] *= f
                done = False
        if done:
            break
    return d, Mb


def expm_balanced(M: np.ndarray) -> np.ndarray:
    """``e^M`` through :func:`balance`: ``e^M = D e^(D^-1 M D) D^-1``.

    For the augmented matrices of the exact steppers, whose entries span many orders of
    magnitude (stiffnesses times h next to unit integrator couplings), this keeps the
    small blocks (moments, higher Taylor terms) accurate to working precision relative to
    their own size instead of the norm of the whole matrix.
    """
    d, Mb = balance(M)
    return d[:, None] * expm(Mb) / d[None, :]


def polynomial_input_maps(A: np.ndarray, B: np.ndarray, h: float, degree: int = 3):
    """Exact one-step maps of ``x' = A x + B u`` for a polynomial input (module docstring).

    Parameters
    ----------
    A : ndarray, shape (nx, nx)
        System matrix [1/s].
    B : ndarray, shape (nx, nu)
        Input matrix.
    h : float
        Step [s].
    degree : int
        Degree of the input polynomial ``u(tau) = sum_k c_k tau^k / k!``.

    Returns
    -------
    Phi : ndarray, shape (nx, nx)
        ``e^(A h)``.
    G : list of ndarray, shape (nx, nu)
        ``G_k = int_0^h e^(A (h - tau)) B tau^k / k! d tau``, k = 0..degree, so that
        ``x(h) = Phi x(0) + sum_k G_k c_k``.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    nx, nu = B.shape
    size = nx + (degree + 1) * nu
    M = np.zeros((size, size))
    M[:nx, :nx] = A
    M[:nx, nx:nx + nu] = B
    for k in range(degree):
        r = nx + k * nu
        M[r:r + nu, r + nu:r + 2 * nu] = np.eye(nu)
    E = expm_balanced(M * h)
    Phi = E[:nx, :nx]
    G = [E[:nx, nx + k * nu:nx + (k + 1) * nu] for k in range(degree + 1)]
    return Phi, G


def moment_matrix(h: float, degree: int = 2) -> np.ndarray:
    """``H[k, j] = int_0^h (h - tau)^k / k! * tau^j / j! d tau = h^(k+j+1) / (k+j+1)!``.

    A polynomial ``p(tau) = sum_j d_j tau^j / j!`` of degree ``degree`` has the moments
    ``mu_k = int_0^h (h - tau)^k / k! p(tau) d tau = (H d)_k``, so its L2 projection onto
    polynomials of that degree is fixed by ``d = H^-1 mu`` (the moments are what an LTI
    system's repeated integrators compute exactly).
    """
    k = np.arange(degree + 1)
    fact = [math.factorial(i) for i in range(2 * degree + 2)]
    return np.array([[h ** (a + b + 1) / fact[a + b + 1] for b in k] for a in k])


def hermite_to_taylor(y0, dy0, y1, dy1, h: float):
    """Taylor coefficients ``(c2, c3)`` at the start of the cubic Hermite interpolant.

    The cubic ``y(tau) = y0 + dy0 tau + c2 tau^2 / 2 + c3 tau^3 / 6`` has ``y(h) = y1`` and
    ``y'(h) = dy1`` for ``c3 = (6 h (dy0 + dy1) - 12 (y1 - y0)) / h^3`` and
    ``c2 = (dy1 - dy0) / h - c3 h / 2``.
    """
    c3 = (6.0 * h * (dy0 + dy1) - 12.0 * (y1 - y0)) / h ** 3
    c2 = (dy1 - dy0) / h - 0.5 * c3 * h
    return c2, c3


def hermite_weights(Phi, G, h: float):
    """Maps of the Hermite data ``(y0, dy0, y1, dy1)`` of a cubic input to ``x(h)``.

    Parameters
    ----------
    Phi, G : ndarray, list of ndarray
        From :func:`polynomial_input_maps` with ``degree=3``.
    h : float
        Step [s].

    Returns
    -------
    W0, W1, W2, W3 : ndarray, shape (nx, nu)
        ``x(h) = Phi x(0) + W0 y0 + W1 dy0 + W2 y1 + W3 dy1``.
    """
    G0, G1, G2, G3 = G
    # c2 = (dy1 - dy0)/h - c3 h/2,  c3 = (6 h (dy0 + dy1) - 12 (y1 - y0)) / h^3
    a_y0, a_dy0, a_y1, a_dy1 = 12 / h ** 3, 6 / h ** 2, -12 / h ** 3, 6 / h ** 2  # c3
    b_y0, b_dy0, b_y1, b_dy1 = -a_y0 * h / 2, -1 / h - a_dy0 * h / 2, -a_y1 * h / 2, \
        1 / h - a_dy1 * h / 2  # c2
    W0 = G0 + b_y0 * G2 + a_y0 * G3
    W1 = G1 + b_dy0 * G2 + a_dy0 * G3
    W2 = b_y1 * G2 + a_y1 * G3
    W3 = b_dy1 * G2 + a_dy1 * G3
    return W0, W1, W2, W3
