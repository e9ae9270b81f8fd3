"""Vector fitting with common poles, stable by construction.

Model (same asymptotic form as the paper's ``Q^-1 P``, degree M+1 over degree M)::

    K(s) = D0 + s D1 + sum_k R_k / (s - a_k),

with real ``n x n`` matrices ``D0, D1``, poles ``a_k`` common to every entry (real, or
complex-conjugate pairs with conjugate residues) and ``Re a_k < 0``.

Pole relocation is the relaxed vector fitting of Gustavsen (IEEE Trans. Power Delivery
21 (2006) 1587-1592) in its fast, QR-compressed form (Deschrijver et al., IEEE MWCL 18
(2008) 383-385): with the weighting function ``sigma(s) = sum_k c~_k / (s - a_k) + d~``
the linear problem

    (sum_k c_k^(e) / (s - a_k) + d^(e) + s h^(e)) - F_e(s) sigma(s) ~ 0    for every entry e

plus the relaxation ``Re sum_j sigma(s_j) = nf`` is solved, and the zeros of ``sigma``
(eigenvalues of ``Lambda - b c~^T / d~``) become the new poles; unstable ones are flipped
``a -> -conj(a)``.  With the poles fixed, residues, ``D0`` and ``D1`` follow from a linear
least-squares problem.  Frequencies are scaled by ``omega_ref`` (largest data frequency)
and stiffness by ``k_ref`` so that the problem is well conditioned; each entry is weighted
by the inverse of its RMS magnitude (:func:`fit_weights`).

Vector fitting converges to a fixed point of the relocation, which is not exactly the
least-squares optimum; :func:`refine_poles` then minimizes the fit's weighted
least-squares error over the poles themselves (variable projection: the residues,
``D0`` and ``D1`` stay the linear least-squares solution for the current poles; poles
parametrized as ``-exp(p)`` and ``-exp(p) + i exp(q)``, so they stay stable) and keeps the
result only if it is better and its poles stay within ``POLE_BAND``.

The relocation converges to the fixed point nearest its start, and which one that is
depends on the start: :func:`fit_vector` starts from several pole sets (linear and
logarithmic spreads, the stabilized poles of a set-valued AAA approximation, the fit one
order lower grown by a pole) and keeps the best.  The nested start makes the weighted
error non-increasing in the order (:func:`fit_vector_orders`).

The state-space realization has ``n`` states per pole (``B`` = identity blocks): ``n M``
states for M poles, the same count as the paper's ``Q^-1 P`` of order M.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_triangular

from .model import SoilModel


@dataclass
class VectorFit:
    """Pole-residue model.  ``poles`` holds real poles and one member (Im > 0) of each pair."""

    poles: np.ndarray  # complex (np_,)
    residues: np.ndarray  # complex (np_, n, n)
    D0: np.ndarray
    D1: np.ndarray
    iterations: int = 0
    history: list = field(default_factory=list)
    starts: dict = field(default_factory=dict)  # starting poles tried: weighted error
    weighted_error: float = float("nan")  # the fit's weighted RMS error (fit_weights)
    alternatives: list = field(default_factory=list)  # the other starts' fits (VectorFit)

    @property
    def n(self) -> int:
        return self.D0.shape[0]

    @property
    def order(self) -> int:
        """Number of poles counting conjugates (= states per DOF)."""
        return int(sum(1 if _is_real(p) else 2 for p in self.poles))

    def evaluate(self, omega) -> np.ndarray:
        s = 1j * np.asarray(omega, dtype=float)
        out = self.D0[None] + s[:, None, None] * self.D1[None]
        for a, R in zip(self.poles, self.residues):
            out = out + R[None] / (s[:, None, None] - a)
            if not _is_real(a):
                out = out + R.conj()[None] / (s[:, None, None] - np.conj(a))
        return out

    frequency_response = evaluate

    def to_model(self, dofs, scaling_length: float, metadata: dict | None = None) -> SoilModel:
        n = self.n
        blocks_A, blocks_B, blocks_C = [], [], []
        I = np.eye(n)
        for a, R in zip(self.poles, self.residues):
            if _is_real(a):
                blocks_A.append(a.real * I)
                blocks_B.append(I)
                blocks_C.append(R.real)
            else:
                al, be = a.real, a.imag
                blocks_A.append(np.block([[al * I, be * I], [-be * I, al * I]]))
                blocks_B.append(np.vstack([2 * I, 0 * I]))
                blocks_C.append(np.hstack([R.real, R.imag]))
        N = sum(b.shape[0] for b in blocks_A)
        A = np.zeros((N, N))
        B = np.zeros((N, n))
        C = np.zeros((n, N))
        i = 0
        for a_, b_, c_ in zip(blocks_A, blocks_B, blocks_C):
            k = a_.shape[0]
            # a scalar state scaling per pole block leaves A's block unchanged and balances
            # the magnitudes of B and C
            d = np.sqrt(np.linalg.norm(b_) / max(np.linalg.norm(c_), 1e-300))
            A[i:i + k, i:i + k] = a_
            B[i:i + k] = b_ / d
            C[:, i:i + k] = c_ * d
            i += k
        return SoilModel(A, B, C, self.D0, self.D1, list(dofs), scaling_length,
                         metadata=dict(metadata or {}))


def _is_real(a, tol: float = 0.0) -> bool:
    return np.imag(a) == 0.0 if tol == 0.0 else abs(np.imag(a)) <= tol * abs(a)


def starting_poles(order: int, omega_max: float, omega_min: float = 0.0) -> np.ndarray:
    """Gustavsen's start: complex pairs with imaginary parts spread linearly over the band
    and real parts ``-Im / 100``; one real pole ``-omega_max`` when the order is odd."""
    npairs = order // 2
    lo = max(omega_min, omega_max / (10 * max(npairs, 1)))
    beta = np.linspace(lo, omega_max, npairs) if npairs else np.zeros(0)
    poles = list(-beta / 100 + 1j * beta)
    if order % 2:
        poles.insert(0, complex(-omega_max, 0.0))
    return np.array(poles, dtype=complex)


def log_starting_poles(order: int, omega_max: float, omega_min: float) -> np.ndarray:
    """Complex pairs with imaginary parts spread logarithmically from ``omega_min`` (at
    least ``omega_max / 1000``) to ``omega_max``, real parts ``-Im / 100``; one real pole at
    their geometric mean when the order is odd: a start for data whose features are spread
    over decades (relaxation at low frequency, resonances high up)."""
    npairs = order // 2
    lo = max(omega_min, omega_max / 1000)
    beta = np.geomspace(lo, omega_max, npairs) if npairs else np.zeros(0)
    poles = list(-beta / 100 + 1j * beta)
    if order % 2:
        poles.insert(0, complex(-np.sqrt(lo * omega_max), 0.0))
    return np.array(poles, dtype=complex)


def aaa_poles(z: np.ndarray, F: np.ndarray, n_poles: int) -> np.ndarray:
    """Poles of the set-valued AAA approximation of the columns of ``F`` at ``z``.

    One barycentric rational function of type (n_poles, n_poles) per column, all with the
    same support points and weights (the set-valued AAA of Lietaert, Meerbergen, Perez and
    Vandereycken, IMA J. Numer. Anal. 42 (2022)): support points are chosen greedily where
    the worst column's error is largest, the weights ``w`` minimize the stacked Loewner
    residual ``||[L_1; L_2; ...] w||`` with ``||w|| = 1`` (smallest right singular
    vector), and the common poles are the
    finite eigenvalues of the arrowhead pencil
    ``([0, w^T; 1, diag(z_S)], diag(0, 1, ..., 1))``.

    Parameters
    ----------
    z : ndarray, shape (nz,)
        Distinct sample points (here ``+-i Omega`` scaled).
    F : ndarray, shape (nz, ne)
        Values, one column per function (scaled to comparable size).
    n_poles : int
        Number of poles (``n_poles + 1`` support points).

    Returns
    -------
    ndarray, complex, shape (n_poles,)
        The poles, in no particular order; not necessarily stable.
    """
    from scipy.linalg import eigvals

    nz = len(z)
    R = np.broadcast_to(F.mean(axis=0), F.shape).copy()
    free = np.ones(nz, bool)
    support = []
    w = np.ones(1, complex)
    for _ in range(min(n_poles + 1, nz - 1)):
        err = np.where(free, np.abs(F - R).max(axis=1), -1.0)
        j = int(np.argmax(err))
        support.append(j)
        free[j] = False
        C = 1.0 / (z[free][:, None] - z[support][None, :])
        L = np.vstack([(F[free, e][:, None] - F[support, e][None, :]) * C
                       for e in range(F.shape[1])])
        w = np.linalg.svd(L, full_matrices=False)[2][-1].conj()
        R[free] = (C @ (w[:, None] * F[support])) / (C @ w)[:, None]
        R[support] = F[support]
    m = len(support)
    E = np.zeros((m + 1, m + 1), complex)
    E[0, 1:] = w
    E[1:, 0] = 1.0
    E[1:, 1:] = np.diag(z[support])
    Bm = np.eye(m + 1)
    Bm[0, 0] = 0.0
    with np.errstate(all="ignore"):
        ev = eigvals(E, Bm)
    return ev[np.isfinite(ev)]


def stable_pole_set(poles: np.ndarray, order: int, band: tuple[float, float],
                    tol: float = 1e-3, fill: float = 1.0) -> np.ndarray:
    """``order`` stable poles (counting conjugates) for vector fitting from any set.

    Unstable poles are reflected (``a -> -conj a``), |a| clipped to ``band``, and every
    pole folded to ``Im a >= 0`` (a pair kept once: the approximate conjugates of an
    approximation without exact real symmetry, such as AAA's, fall together); a pole with
    ``|Im a| <= tol |a|`` is real.  While the count (a pair counts 2) exceeds ``order``,
    the two closest poles (relative distance) are merged into their mean, or, if that
    leaves one too many, the pair closest to the axis becomes real; missing poles are
    added as real poles at ``-fill``.
    """
    lo, hi = band
    out = []
    for a in np.asarray(poles, complex):
        if not np.isfinite(a):
            continue
        r = min(max(abs(a), lo), hi)
        a = a / abs(a) * r if abs(a) > 0 else complex(-lo, 0.0)
        re = -max(abs(a.real), tol * r)
        im = abs(a.imag)
        out.append(complex(-r, 0.0) if im <= tol * r else complex(re, im))

    def count(ps):
        return sum(1 if p.imag == 0 else 2 for p in ps)

    while count(out) > order:
        if count(out) - order == 1 or len(out) < 2:
            cplx = [p for p in out if p.imag != 0]
            if cplx:
                p = min(cplx, key=lambda p: p.imag / abs(p))
                out[out.index(p)] = complex(-abs(p), 0.0)
            else:
                out.remove(min(out, key=lambda p: p.real))  # the fastest real pole
            continue
        best = None
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                d = abs(out[i] - out[j]) / max(abs(out[i]), abs(out[j]))
                if best is None or d < best[0]:
                    best = (d, i, j)
        _, i, j = best
        m = (out[i] + out[j]) / 2
        m = complex(-abs(m), 0.0) if abs(m.imag) <= tol * abs(m) else m
        out = [p for k, p in enumerate(out) if k not in (i, j)] + [m]
    out += [complex(-fill, 0.0)] * (order - count(out))
    return _sort_poles(np.array(out, complex))


def _basis(s: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """Real-coefficient partial-fraction basis, (nf, N) complex."""
    cols = []
    for a in poles:
        if _is_real(a):
            cols.append(1.0 / (s - a))
        else:
            cols.append(1.0 / (s - a) + 1.0 / (s - np.conj(a)))
            cols.append(1j / (s - a) - 1j / (s - np.conj(a)))
    return np.stack(cols, axis=1) if cols else np.zeros((len(s), 0), complex)


def _lambda_b(poles: np.ndarray):
    """Real block-diagonal pole matrix and input vector of sigma's realization."""
    N = sum(1 if _is_real(a) else 2 for a in poles)
    Lam = np.zeros((N, N))
    b = np.zeros(N)
    i = 0
    for a in poles:
        if _is_real(a):
            Lam[i, i] = a.real
            b[i] = 1.0
            i += 1
        else:
            Lam[i:i + 2, i:i + 2] = [[a.real, a.imag], [-a.imag, a.real]]
            b[i] = 2.0
            i += 2
    return Lam, b


def _sort_poles(lam: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Real poles, then pairs (one member, Im > 0), ordered by |Im|."""
    out = []
    for a in lam:
        if abs(a.imag) <= tol * max(abs(a), 1e-300):
            out.append(complex(a.real, 0.0))
        elif a.imag > 0:
            out.append(complex(a))
    return np.array(sorted(out, key=lambda z: (z.imag != 0, abs(z.imag), z.real)), complex)


def _relocate(s, F, poles, Wm, flip: bool = True):
    """One relaxed-VF pole relocation, F: (nf, ne) complex, Wm: (nf, ne) row weights."""
    nf, ne = F.shape
    Phi = _basis(s, poles)
    N = Phi.shape[1]
    rows_common = []
    for e in range(ne):
        w = Wm[:, e:e + 1]
        left = w * np.hstack([Phi, np.ones((nf, 1)), s[:, None]])
        right = -(w * F[:, e:e + 1] * np.hstack([Phi, np.ones((nf, 1))]))
        Ae = np.vstack([np.hstack([left.real, right.real]), np.hstack([left.imag, right.imag])])
        # the s column is purely imaginary and the constant purely real: fine for QR
        _, R = np.linalg.qr(Ae, mode="reduced")
        k = N + 2
        rows_common.append(R[k:k + N + 1, k:])
    Acom = np.vstack(rows_common)
    # relaxation: Re sum_j sigma(s_j) = nf, weighted like the data rows
    scale = np.linalg.norm(Acom) / (nf * np.sqrt(ne)) if Acom.size else 1.0
    relax = np.concatenate([np.sum(Phi.real, axis=0), [nf]]) * scale
    Afull = np.vstack([Acom, relax[None, :]])
    bfull = np.zeros(Afull.shape[0])
    bfull[-1] = nf * scale
    colnorm = np.linalg.norm(Afull, axis=0)
    colnorm[colnorm == 0] = 1.0
    x = np.linalg.lstsq(Afull / colnorm, bfull, rcond=None)[0] / colnorm
    ctil, dtil = x[:N], x[N]
    if abs(dtil) < 1e-8 or abs(dtil) > 1e8:
        # non-relaxed fallback: fix d~ and solve for c~
        dtil = 1e-8 * np.sign(dtil) if abs(dtil) < 1e-8 else 1e8 * np.sign(dtil)
        dtil = dtil if dtil != 0 else 1.0
        ctil = np.linalg.lstsq(Acom[:, :N], -Acom[:, N] * dtil, rcond=None)[0]
    Lam, b = _lambda_b(poles)
    zeros = np.linalg.eigvals(Lam - np.outer(b, ctil) / dtil)
    if flip:  # unstable zeros reflected into the left half-plane
        zeros = np.where(zeros.real > 0, -zeros.real + 1j * zeros.imag, zeros)
    return _sort_poles(zeros)


@dataclass
class _Problem:
    """A scaled fitting problem: ``s = i Omega / Omega_ref`` (nf,), data ``F`` (nf, ne)
    (one column per fitted entry ``entries[e] = (i, j)``, divided by ``k_ref``), row
    weights ``Wm`` (nf, ne), and the bounds (scaled) the fit keeps its entries' static
    stiffness ``K0_e`` and high-frequency damping ``D1_e`` in: ``lower``, ``upper`` (ne, 2),
    ``-inf``/``inf`` where free."""

    s: np.ndarray
    F: np.ndarray
    Wm: np.ndarray
    entries: list
    n: int
    symmetric: bool
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None


def _basis_static(prob: _Problem, poles):
    """The design of the linear least-squares problem of the residues for fixed ``poles``,
    parametrized by the static stiffness:
    ``K_e(s) = K0_e + sum_k c_ek (phi_k(s) - phi_k(0)) + s D1_e``, columns
    ``[phi_k(s) - phi_k(0), 1, s]`` (nf, N + 2), and ``phi_k(0)`` (N,) (real), so that
    ``D0_e = K0_e - sum_k c_ek phi_k(0)``."""
    s = prob.s
    Phi = _basis(s, poles)
    phi0 = _basis(np.zeros(1), poles).real[0] if len(poles) else np.zeros(0)
    X = np.hstack([Phi - phi0[None], np.ones((len(s), 1)), s[:, None]])
    return X, phi0


def _lstsq(A, b):
    """Minimum-norm least squares (LAPACK gelsy, complete orthogonal factorization: about
    twice as fast as numpy's SVD-based gelsd in the fit's inner loop, the same
    solutions)."""
    from scipy.linalg import lstsq

    return lstsq(A, b, lapack_driver="gelsy", check_finite=False)[0]


def _solve_entry(X, w, f, lower, upper, free_out: list | None = None):
    """Weighted least squares ``min |w (X c - f)|`` with the last two unknowns (``K0``,
    ``D1``) kept in ``[lower, upper]`` (2,): the free solution, then, while one of them is
    outside its bounds, the most violated one fixed at its bound and the rest re-solved
    (for the convex problem with two bounded unknowns this active set ends at the bounded
    optimum).  Returns ``(c, residual vector)``, the residual weighted and stacked
    ``[re; im]``; ``free_out``, if given, receives the indices of the unknowns left free
    (for :func:`_projected_jacobian`)."""
    ncol = X.shape[1]
    fixed = {}
    for _ in range(3):
        free = [j for j in range(ncol) if j not in fixed]
        known = sum((X[:, j] * v for j, v in fixed.items()), np.zeros(len(f), complex))
        Xw = w[:, None] * X[:, free]
        Xr = np.vstack([Xw.real, Xw.imag])
        colnorm = np.linalg.norm(Xr, axis=0)
        colnorm[colnorm == 0] = 1.0
        fe = w * (f - known)
        fr = np.concatenate([fe.real, fe.imag])
        sol = _lstsq(Xr / colnorm, fr) / colnorm
        c = np.zeros(ncol)
        c[free] = sol
        for j, v in fixed.items():
            c[j] = v
        if lower is None:
            break
        worst, which = 0.0, None
        for k, j in enumerate((ncol - 2, ncol - 1)):
            if j in fixed:
                continue
            span = max(upper[k] - lower[k], 1e-300) if np.isfinite(upper[k] - lower[k]) \
                else max(abs(c[j]), 1e-300)
            v = max(lower[k] - c[j], c[j] - upper[k], 0.0) / span
            if v > worst:
                worst, which = v, (j, min(max(c[j], lower[k]), upper[k]))
        if which is None:
            break
        fixed[which[0]] = which[1]
    if free_out is not None:
        free_out[:] = [j for j in range(ncol) if j not in fixed]
    r = w * (X @ c - f)
    return c, np.concatenate([r.real, r.imag])


def _coefficients(prob: _Problem, poles):
    """Least-squares coefficients per entry (:func:`_solve_entry`), stacked as
    ``(N + 2, ne)``: residue coefficients, then ``D0``, ``D1``."""
    X, phi0 = _basis_static(prob, poles)
    N = len(phi0)
    ne = prob.F.shape[1]
    coef = np.zeros((N + 2, ne))
    for e in range(ne):
        lo = None if prob.lower is None else prob.lower[e]
        hi = None if prob.upper is None else prob.upper[e]
        c, _ = _solve_entry(X, prob.Wm[:, e], prob.F[:, e], lo, hi)
        coef[:N, e] = c[:N]
        coef[N, e] = c[N] - phi0 @ c[:N]  # D0 from K0
        coef[N + 1, e] = c[N + 1]
    return coef


def _residues(prob: _Problem, poles):
    """Linear LS for residues, D0 and D1 with fixed poles; returns matrices."""
    coef = _coefficients(prob, poles)
    n, N = prob.n, coef.shape[0] - 2
    residues = np.zeros((len(poles), n, n), complex)
    D0 = np.zeros((n, n))
    D1 = np.zeros((n, n))
    for e, (i, j) in enumerate(prob.entries):
        c = coef[:, e]
        targets = [(i, j)] + ([(j, i)] if prob.symmetric and i != j else [])
        for (a, b) in targets:
            col = 0
            for k, p in enumerate(poles):
                if _is_real(p):
                    residues[k, a, b] = c[col]
                    col += 1
                else:
                    residues[k, a, b] = c[col] + 1j * c[col + 1]
                    col += 2
            D0[a, b] = c[N]
            D1[a, b] = c[N + 1]
    return residues, D0, D1


def looks_hysteretic(omega, K) -> bool:
    """True if ``Im K`` at the lowest frequency is far above a causal model's.

    A causal (rational) impedance has ``Im K ~ c Omega`` at low frequency, so
    ``Im K(Omega_1) / Im K(Omega_2) ~ Omega_1 / Omega_2`` for the two lowest frequencies;
    hysteretic damping keeps ``Im K / Re K`` constant instead.  Flags a diagonal entry whose
    ratio exceeds three times the causal one.
    """
    order = np.argsort(omega)
    if len(order) < 2:
        return False
    j1, j2 = order[0], order[1]
    if omega[j1] <= 0:
        return False
    for i in range(K.shape[1]):
        im1, im2 = K[j1, i, i].imag, K[j2, i, i].imag
        if im2 > 0 and im1 > 1e-3 * abs(K[j1, i, i]) and im1 / im2 > 3 * omega[j1] / omega[j2]:
            return True
    return False


def _pole_parameters(poles):
    """(theta, kinds): log(-Re a) (and log Im a for a pair) of each pole (scaled)."""
    theta, kinds = [], []
    for a in poles:
        if _is_real(a):
            theta.append(np.log(max(-a.real, 1e-300)))
            kinds.append(0)
        else:
            theta += [np.log(max(-a.real, 1e-300)), np.log(a.imag)]
            kinds.append(1)
    return np.array(theta), kinds


def _poles_of(theta, kinds):
    out, i = [], 0
    for k in kinds:
        if k == 0:
            out.append(complex(-np.exp(theta[i]), 0.0))
            i += 1
        else:
            out.append(complex(-np.exp(theta[i]), np.exp(theta[i + 1])))
            i += 2
    return np.array(out, dtype=complex)


def _projected_residual(theta, kinds, prob: _Problem):
    """Weighted residual of the linear least-squares fit for the poles ``theta``."""
    return _projection(theta, kinds, prob)[0]


def _projection(theta, kinds, prob: _Problem, jacobian: bool = False):
    """The variable-projection residual for the poles ``theta`` and, with ``jacobian``,
    its Jacobian (Golub & Pereyra, SIAM J. Numer. Anal. 10 (1973) 413-432; Inverse
    Problems 19 (2003) R1-R26): per entry ``e`` with ``A_e`` its free weighted columns
    (real and imaginary parts stacked), ``c_e`` the coefficients of its (bounded) least
    squares, ``r_e`` the residual and ``P_e`` the projector on the range of ``A_e``,

        d r_e / d theta_j = (I - P_e) dA_j c_e - A_e (A_e^T A_e)^-1 dA_j^T r_e,

    ``dA_j = W_e d X / d theta_j`` (the active bounds' columns do not depend on the poles;
    a rank-deficient ``A_e`` keeps the first term alone, Kaufman's form),

    where only the columns of the pole ``theta_j`` belongs to depend on it:
    ``phi(s) = 1 / (s - a) - 1 / (0 - a)`` (a real pole, ``a = -exp(theta)``) and the
    pair's ``1 / (s - a) + 1 / (s - conj a)``, ``i / (s - a) - i / (s - conj a)`` (minus
    their values at 0; ``a = -exp(theta_1) + i exp(theta_2)``), with
    ``d / d theta [1 / (s - a)] = (d a / d theta) / (s - a)^2``.  Returns ``(r, J)``
    (``J`` None without ``jacobian``)."""
    poles = _poles_of(theta, kinds)
    bad = np.full(2 * prob.F.size, 1e150)
    if not np.all(np.isfinite(poles)) or np.any(poles == 0):
        return bad, (np.zeros((bad.size, len(theta))) if jacobian else None)
    X, _ = _basis_static(prob, poles)
    if not np.all(np.isfinite(X)) or X.shape[1] != len(theta) + 2:
        # a pole on a data point, or a pair whose imaginary part underflowed to 0 (it
        # would count as one real pole): a step the solver rejects
        return bad, (np.zeros((bad.size, len(theta))) if jacobian else None)
    s = prob.s
    dcols = []  # per parameter: (column indices, their derivatives (nf, k))
    if jacobian:
        col = 0
        for a, k in zip(poles, kinds):
            if k == 0:  # da / dtheta = a
                dcols.append(([col], (a / (s - a) ** 2 - 1.0 / a)[:, None]))
                col += 1
                continue
            for da in (complex(a.real, 0.0), complex(0.0, a.imag)):  # theta_1, theta_2
                u = da / (s - a) ** 2 - da / a ** 2
                v = np.conj(da) / (s - np.conj(a)) ** 2 - np.conj(da) / np.conj(a) ** 2
                dcols.append(([col, col + 1], np.stack([u + v, 1j * (u - v)], axis=1)))
            col += 2
    out, jac = [], []
    for e in range(prob.F.shape[1]):
        lo = None if prob.lower is None else prob.lower[e]
        hi = None if prob.upper is None else prob.upper[e]
        free = []
        c, r = _solve_entry(X, prob.Wm[:, e], prob.F[:, e], lo, hi, free)
        out.append(r)
        if not jacobian:
            continue
        w = prob.Wm[:, e]
        Xw = w[:, None] * X[:, free]
        Xr = np.vstack([Xw.real, Xw.imag])
        colnorm = np.linalg.norm(Xr, axis=0)
        colnorm[colnorm == 0] = 1.0
        Q, R = np.linalg.qr(Xr / colnorm, mode="reduced")
        dR = np.abs(np.diag(R))
        full = bool(dR.size and dR.min() > 1e-10 * dR.max())  # else Kaufman's form alone
        Je = np.empty((2 * len(s), len(theta)))
        for j, (cols, dX) in enumerate(dcols):
            dA = w[:, None] * dX
            dA = np.vstack([dA.real, dA.imag])  # the weighted, stacked d X / d theta_j
            g = dA @ c[cols]
            Je[:, j] = g - Q @ (Q.T @ g)
            if full:  # - A (A^T A)^-1 dA^T r, with A = (Q R) diag(colnorm)
                v = np.zeros(len(free))
                v[cols] = (dA.T @ r) / colnorm[cols]  # the pole columns come first, free
                Je[:, j] -= Q @ solve_triangular(R, v, trans="T")
        jac.append(Je)
    return np.concatenate(out), (np.vstack(jac) if jacobian else None)


#: allowed pole magnitudes relative to the data band [min Omega > 0, max Omega]: a pole
#: far above it acts as a constant (D0 does that) and, as a nearly real pair with large
#: opposite residues, makes the model non-passive out of the band (cone tables, M >= 7)
POLE_BAND = (0.1, 3.0)


def _in_band(poles, band) -> bool:
    r = np.abs(poles)
    return bool(np.all(np.isfinite(r)) and np.all((r >= band[0]) & (r <= band[1])))


def refine_poles(prob: _Problem, poles, band=POLE_BAND, max_nfev: int = 40):
    """Poles that minimize the weighted least-squares error (variable projection).

    Parameters
    ----------
    prob : _Problem
        The scaled data, weights and fixed limits.
    poles : ndarray
        Starting poles (scaled), e.g. vector fitting's.
    band : (float, float)
        Allowed ``|a|`` relative to the data band ``[min |s|, max |s|]``: a pole that
        leaves it (too slow or too fast to be seen by the data) rejects the refinement.
    max_nfev : int
        Evaluations of the residual at most.

    Returns
    -------
    ndarray or None
        The refined poles, or None if the refinement did not lower the error or left
        the band.
    """
    from scipy.optimize import least_squares

    if len(poles) == 0:
        return None
    s = prob.s
    theta0, kinds = _pole_parameters(poles)
    with np.errstate(all="ignore"):
        r0 = _projected_residual(theta0, kinds, prob)
        try:
            sol = least_squares(_projected_residual, theta0, args=(kinds, prob),
                                jac=lambda th, kinds, prob: _projection(th, kinds, prob,
                                                                        True)[1],
                                method="lm", max_nfev=max_nfev)
        except (ValueError, np.linalg.LinAlgError):
            return None
    new = _poles_of(sol.x, kinds)
    lo = band[0] * float(np.abs(s[np.abs(s) > 0]).min())
    hi = band[1] * float(np.abs(s).max())
    if (not np.all(np.isfinite(new)) or np.any(np.abs(new) < lo) or np.any(np.abs(new) > hi)
            or not np.sum(sol.fun ** 2) < np.sum(r0 ** 2)):
        return None
    return _sort_poles(new)


#: weightings of the entries (:func:`fit_weights`)
ENTRY_WEIGHTINGS = ("relative", "rms")


def fit_weights(F: np.ndarray, frequency_weight=None, *, scale=None) -> np.ndarray:
    """Weights (nf, ne) of the fitted data ``F`` (nf, ne).

    With ``scale`` (nf, ne) — the local size of each entry, e.g.
    ``sqrt(|K_ii(Omega)| |K_jj(Omega)|)`` for entry (i, j) — each value is weighted by
    ``1 / scale``: the error is relative at every frequency, so the static range, the
    resonances and the high-frequency end count alike (the ``relative`` weighting).
    Without it each entry is weighted by the inverse of its RMS magnitude (``rms``: the
    error is relative to the entry as a whole, dominated by its largest values).  Either
    is multiplied by ``frequency_weight`` (nf,) if given (e.g. the response sensitivity,
    :func:`soil_fmu.fitting.response_weight`)."""
    if scale is not None:
        scale = np.asarray(scale, float)
        W = 1.0 / np.maximum(scale, 1e-12 * max(float(scale.max()), 1e-300))
    else:
        rms = np.sqrt(np.mean(np.abs(F) ** 2, axis=0))
        rms = np.maximum(rms, 1e-12 * max(float(rms.max()), 1e-300))  # an entry that is zero
        W = np.broadcast_to(1.0 / rms, F.shape).copy()
    if frequency_weight is not None:
        fw = np.asarray(frequency_weight, float)
        W = W * (fw / np.sqrt(np.mean(fw ** 2)))[:, None]
    return W


def local_scale(K: np.ndarray, entries) -> np.ndarray:
    """``sqrt(|K_ii| |K_jj|)`` (nf, ne) of each entry (i, j) of ``K`` (nf, n, n): the size
    against which an error of the entry is judged at each frequency (for a diagonal entry
    its own magnitude, for a coupling term the geometric mean of the two diagonal ones it
    couples: an error there changes the response as much as a relative error of that
    size on the diagonal)."""
    d = np.abs(np.diagonal(K, axis1=1, axis2=2))  # (nf, n)
    return np.stack([np.sqrt(d[:, i] * d[:, j]) for (i, j) in entries], axis=1)


def fit_vector(omega, K, order: int, *, iterations: int = 30, symmetric: bool | None = None,
               tol: float = 1e-10, static_point: bool = True, refine: bool = True,
               frequency_weight=None, start_poles=None, nested: bool = True,
               stable: bool = True, weighting: str = "rms", bounds=None) -> VectorFit:
    """Vector fit of ``K`` with ``order`` common poles (counting conjugates).

    Parameters
    ----------
    omega : array_like, shape (nf,)
        Frequencies [rad/s].
    K : array_like, shape (nf, n, n) or (nf,)
        Dynamic stiffness [N/m] (selectively scaled).
    order : int
        Number of poles (states per DOF).
    iterations : int
        Pole relocations at most; the best iterate is kept.
    symmetric : bool, optional
        Fit the upper triangle only (default: detected from the data).
    tol : float
        Stop when the poles move less than this (relative to the largest frequency).
    static_point : bool
        Add the causal static limit for hysteretic data (below).
    refine : bool
        Refine the converged poles by :func:`refine_poles` (variable projection).
    frequency_weight : array_like, shape (nf,), optional
        A weight per data frequency on top of the entries' (:func:`fit_weights`).
    start_poles : sequence of array_like, optional
        Further starting pole sets [rad/s] (grown or cut to ``order``).
    nested : bool
        Also start from the fit one order lower (:func:`fit_vector_orders`), grown by a
        pole where its error is largest: the error then does not rise with the order.
    stable : bool
        Reflect unstable poles (the default).  ``False`` is for comparisons only: the
        unconstrained relocation (no reflection, no AAA start, no refinement), a rational
        fit with the freedom of AAA's, whose unstable poles no time-domain model can have.
    weighting : {"rms", "relative"}
        How the entries' errors are weighted (:func:`fit_weights`): ``rms`` each entry
        by its RMS magnitude, ``relative`` each value by the local size of its entry
        (:func:`local_scale`), so the error is relative at every frequency.
    bounds : dict, optional
        Bounds the model's static stiffness and high-frequency damping must keep, per
        entry: ``{"static": (lo, hi), "dashpot": (lo, hi)}`` with ``lo``, ``hi`` (n, n)
        arrays [N/m] and [N s/m] (either key may be missing; ``-inf``/``inf`` for none).
        ``K(0)`` is a parameter of the fit (``D0 = K(0) + sum_k R_k / a_k``, conjugates
        included); a bound is met exactly where the free fit would leave it.

    Returns
    -------
    VectorFit
        Poles [1/s], residues [N/m / s], ``D0`` [N/m], ``D1`` [N s/m]; ``starts`` the
        weighted error reached from each start, ``alternatives`` the fits converged from
        the other starts (not refined; for a choice by passivity).

    Starts: Gustavsen's pairs spread linearly over the band (:func:`starting_poles`),
    pairs spread logarithmically (:func:`log_starting_poles`), the stabilized poles of the
    set-valued AAA approximation of the entries (:func:`aaa_poles`,
    :func:`stable_pole_set`), the given and the nested sets.  From each, relaxed
    relocations to convergence (the best iterate with every pole within ``POLE_BAND``);
    the best of them is refined by :func:`refine_poles`.

    ``symmetric=None`` detects symmetry of the data (then only the upper triangle is fitted
    and the model is exactly symmetric).

    ``static_point``: when the table reaches the quasi-static range (lowest frequency below
    1 % of the highest), has no ``Omega = 0`` row and looks hysteretic there (see
    :func:`looks_hysteretic`), the causal static limit ``K(0) = Re K(Omega_min)`` is added
    as a data point.  Hysteretic tables keep
    ``Im K / Re K`` constant down to the lowest frequency, which no causal model can do;
    without the static point the fit buys that last imaginary part with a very slow pole
    whose residue wrecks ``K(0)`` (negative static stiffness: the platform sinks).
    """
    omega = omega0 = np.asarray(omega, dtype=float)
    K = K0 = np.asarray(K, dtype=complex)
    if K.ndim == 1:
        K = K[:, None, None]
    nf, n, _ = K.shape
    if symmetric is None:
        symmetric = bool(np.allclose(K, np.swapaxes(K, 1, 2), rtol=1e-12, atol=0))
    j0 = int(np.argmin(omega))
    fw = None if frequency_weight is None else np.asarray(frequency_weight, float)
    if (static_point and 0.0 < omega[j0] <= 0.01 * omega.max()
            and looks_hysteretic(omega, K)):
        omega = np.concatenate([[0.0], omega])
        K = np.concatenate([K[j0:j0 + 1].real.astype(complex), K])
        nf += 1
        if fw is not None:
            fw = np.concatenate([[fw[j0]], fw])
    entries = [(i, j) for i in range(n) for j in range(n) if (j >= i or not symmetric)]
    omega_ref = float(omega.max())
    k_ref = float(np.max(np.abs(K[np.argmin(omega)])))
    s = 1j * omega / omega_ref
    F = np.stack([K[:, i, j] for (i, j) in entries], axis=1) / k_ref
    if weighting not in ENTRY_WEIGHTINGS:
        raise ValueError(f"weighting {weighting!r} is not one of {ENTRY_WEIGHTINGS}")
    Wm = fit_weights(F, fw, scale=local_scale(K, entries) / k_ref
                     if weighting == "relative" else None)
    lower = upper = None
    if bounds:
        lower, upper = np.full((len(entries), 2), -np.inf), np.full((len(entries), 2), np.inf)
        for col, key, unit in ((0, "static", k_ref), (1, "dashpot", k_ref / omega_ref)):
            if key in bounds:
                lo, hi = (np.asarray(b, float) for b in bounds[key])
                lower[:, col] = [lo[i, j] / unit for (i, j) in entries]
                upper[:, col] = [hi[i, j] / unit for (i, j) in entries]
    prob = _Problem(s, F, Wm, entries, n, symmetric, lower, upper)
    wmin = float(omega[omega > 0].min() / omega_ref) if np.any(omega > 0) else 1e-3
    band = (POLE_BAND[0] * wmin, POLE_BAND[1])
    starts = []
    if order > 0:
        starts = [("linear", starting_poles(order, 1.0, float(omega.min() / omega_ref))),
                  ("logarithmic", log_starting_poles(order, 1.0, wmin))]
        pos = omega > 0  # +-i Omega, the static point once
        z = np.concatenate([s, -s[pos]])
        Fz = np.concatenate([F, np.conj(F[pos])]) * Wm.mean(axis=0)
        if stable:
            starts.append(("AAA", stable_pole_set(aaa_poles(z, Fz, order), order, band)))
        given = list(start_poles or ())
        if nested and order > 1:  # the fit one order lower, grown by a pole
            given.append(fit_vector_orders(omega0, K0, order - 1, iterations=iterations,
                                           symmetric=symmetric, tol=tol,
                                           static_point=static_point, refine=refine,
                                           frequency_weight=frequency_weight,
                                           stable=stable, weighting=weighting,
                                           bounds=bounds)[-1].poles)
        for p in given:
            given = np.asarray(p, complex) / omega_ref
            starts.append(("given", _grow(prob, given, order, band, stable)))
    else:
        starts = [("none", np.zeros(0, complex))]
    best, tried, converged = None, {}, []
    for label, poles in starts:  # converge from every start, refine the best
        cand = _converge(prob, poles, iterations, tol, band, stable)
        for h in cand[3]:
            h["start"] = label
        tried[label] = cand[0]
        converged.append(cand)
        if best is None or cand[0] < best[0]:
            best = cand
    err0, poles, fitted, history, it = best

    def unscaled(poles, fitted, err, history=(), it=0):
        residues, D0, D1 = fitted
        return VectorFit(poles * omega_ref, residues * omega_ref * k_ref, D0 * k_ref,
                         D1 * k_ref / omega_ref, it, list(history), {}, float(err))
    alternatives = [unscaled(c[1], c[2], c[0], c[3], c[4]) for c in converged
                    if c is not best and np.isfinite(c[0])]
    if refine and order > 0 and stable:
        better = refine_poles(prob, poles)
        if better is not None:
            fit2 = _residues(prob, better)
            err = _weighted_error(prob, better, fit2)
            if err < err0:
                err0, poles, fitted = err, better, fit2
                history.append({"iteration": "refined", "pole_change": float("nan"),
                                "weighted_rms": err, "start": history[-1]["start"]})
    out = unscaled(poles, fitted, err0, history, it)
    out.starts, out.alternatives = tried, alternatives
    return out


def fit_vector_orders(omega, K, max_order: int, callback=None, **options) -> list[VectorFit]:
    """The vector fits of orders 1 .. ``max_order``, each started (among the other starts
    of :func:`fit_vector`) from the one before grown by a pole.

    The grown start reproduces the lower order's fit exactly (the new pole's residue is
    zero) and every later step keeps the best iterate, so the weighted least-squares error
    never rises with the order.

    Parameters
    ----------
    omega, K
        As for :func:`fit_vector`.
    max_order : int
        The highest order.
    callback : callable, optional
        Called without arguments after each order (progress).
    **options
        Keyword options of :func:`fit_vector` (``nested`` and ``start_poles`` excepted).

    Returns
    -------
    list of VectorFit
        ``fits[m - 1]`` has order m.
    """
    return extend_orders(omega, K, [], max_order, callback, **options)


def extend_orders(omega, K, fits: list, max_order: int, callback=None, **options) -> list:
    """:func:`fit_vector_orders` continued: ``fits`` (``fits[m - 1]`` of order m) extended
    in place up to ``max_order``, each new order started from the one before grown by a
    pole; returns ``fits``."""
    while len(fits) < max_order:
        fits.append(fit_vector(omega, K, len(fits) + 1, nested=False,
                               start_poles=[fits[-1].poles] if fits else None, **options))
        if callback is not None:
            callback()
    return fits


#: relocations without an improvement of the best weighted error (by 1e-6 of it) after
#: which :func:`_converge` stops
STALL = 8


def _converge(prob: _Problem, poles, iterations, tol, band, flip: bool = True):
    """Relaxed pole relocations from ``poles`` until they move less than ``tol`` or the
    best error stalls for ``STALL`` relocations; the best
    iterate, the start included, by the weighted error (non-smooth data make the poles
    wander instead of converging), among those with every pole in ``band`` (|a|) if any.
    Returns (error, poles, (residues, D0, D1), history, iterations)."""
    fitted = _residues(prob, poles)
    err = _weighted_error(prob, poles, fitted)
    best = (err if _in_band(poles, band) else np.inf, poles, fitted)
    history, it, it_best = [{"iteration": 0, "pole_change": float("nan"),
                             "weighted_rms": best[0]}], 0, 0
    for it in range(1, iterations + 1 if len(poles) else 1):
        new = _relocate(prob.s, prob.F, poles, prob.Wm, flip)
        if len(new) == len(poles):
            change = float(np.max(np.abs(np.sort_complex(new) - np.sort_complex(poles))))
        else:
            change = np.inf
        poles = new
        fitted = _residues(prob, poles)
        err = _weighted_error(prob, poles, fitted)
        history.append({"iteration": it, "pole_change": change, "weighted_rms": err})
        if err < best[0] and _in_band(poles, band):
            if err < best[0] * (1 - 1e-6):
                it_best = it
            best = (err, poles, fitted)
        if change < tol or it - it_best >= STALL:
            break
    return best + (history, it)


def _grow(prob: _Problem, poles, order, band, stable: bool = True):
    """``poles`` (e.g. a lower order's fit) grown to ``order`` poles: each new pole (a pair
    ``-W/100 +- i W``, or a real ``-W`` for the last one of an odd count) where the
    weighted error of the current least-squares fit is largest; truncated by
    :func:`stable_pole_set` if there are too many."""
    s = prob.s
    poles = np.asarray(poles, complex)
    count = sum(1 if _is_real(p) else 2 for p in poles)
    if count > order or (stable and np.any(poles.real >= 0)):
        poles = stable_pole_set(poles, min(order, count), band)
        count = sum(1 if _is_real(p) else 2 for p in poles)
    while count < order:
        fitted = _residues(prob, poles)
        e = np.sum(np.abs((_model_entries(prob, poles, fitted) - prob.F) * prob.Wm) ** 2,
                   axis=1)
        W = _new_pole_frequency(np.abs(s), e, poles, band[0] * 100)
        new = [complex(-W, 0.0)] if order - count == 1 else [complex(-W / 100, W)]
        poles = _sort_poles(np.concatenate([poles, new]))
        count = sum(1 if _is_real(p) else 2 for p in poles)
    return poles


def _new_pole_frequency(w, err, poles, lowest: float, apart: float = 0.2) -> float:
    """Where :func:`_grow` puts a new pole: the frequency ``w`` (scaled) of the largest
    error ``err`` (at least ``lowest``) that is not within ``apart`` (relative) of an
    existing pole's frequency (``|Im a|`` of a pair, ``|a|`` of a real pole); a new pole
    on top of an old one adds a nearly dependent basis function and nothing else."""
    have = np.array([abs(p.imag) if not _is_real(p) else abs(p) for p in poles])
    W = lowest
    for j in np.argsort(err)[::-1]:
        W = max(float(w[j]), lowest)
        if not have.size or np.all(np.abs(have - W) > apart * W):
            return W
    return W


def _model_entries(prob: _Problem, poles, fitted) -> np.ndarray:
    """The fitted entries (nf, ne) of the model ``(poles, fitted)`` at the data."""
    Km = VectorFit(poles, *fitted).evaluate(prob.s.imag)
    return np.stack([Km[:, i, j] for (i, j) in prob.entries], axis=1)


def _weighted_error(prob: _Problem, poles, fitted) -> float:
    return float(np.sqrt(np.mean(np.abs((_model_entries(prob, poles, fitted) - prob.F)
                                        * prob.Wm) ** 2)))
