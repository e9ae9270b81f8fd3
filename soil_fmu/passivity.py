"""Passivity of a soil impedance: the soil must not create energy.

For harmonic motion ``q = Re(q^ e^{i Omega t})`` the mean power the platform feeds into
the soil is ``(Omega / 2) q^H G(Omega) q^`` with the dissipation matrix

    G(Omega) = (K(i Omega) - K(i Omega)^H) / (2 i)      (Hermitian, N/m).

A passive soil has ``G(Omega) >= 0`` (positive semidefinite) for every ``Omega > 0``.
For the model ``K(s) = D0 + s D1 + C (sI - A)^-1 B`` the high-frequency limit is
``G ~ Omega sym(D1)``, so ``sym(D1) >= 0`` is necessary.  The static stiffness must be
positive semidefinite too, ``sym K(0) >= 0``: ``K(s)/s`` (force per velocity) has a pole at
``s = 0`` with residue ``K(0)``, and a passive (positive-real) ``K(s)/s`` needs it
``>= 0``.  A fit can be dissipative at every ``Omega > 0`` and still have ``K(0) < 0``
(a slow pole with a large negative residue, typically produced by hysteretic data whose
``Im K`` does not vanish at low frequency); coupled to a mass it is statically unstable.

:func:`check_passivity` evaluates the smallest eigenvalue of ``G`` on a dense
logarithmic grid from ``omega_min / 100`` to ``100 omega_max`` (plus the data grid, and
the model's sign changes of ``G`` found by the Hamiltonian test with the midpoints between
them, so that narrow violations are not missed) and
reports the margin ``min_Omega lambda_min(G(Omega)) / |K(i Omega)|`` — relative to the
*local* size of the impedance (its largest entry at that frequency), so that a violation
at 1 rad/s is not hidden by ``|K| ~ Omega D1`` at 2e4 rad/s — and the frequency bands
where it is negative.  :func:`enforce_passivity` perturbs the residues and ``D1`` of a vector fit
(poles kept) by the smallest weighted change of the response on the data grid that makes
``G`` non-negative at the violating frequencies (linearized constraints, iterated).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .vectfit import VectorFit, _is_real


@dataclass
class PassivityReport:
    """Outcome of :func:`check_passivity` (attributes as commented, SI units)."""

    passive: bool
    margin: float  # min over the grid of lambda_min(G) / |K| local (negative: violation)
    worst_omega: float  # rad/s where lambda_min(G) is smallest
    d1_min_eig: float  # smallest eigenvalue of sym(D1), N s/m
    static_min_eig: float  # smallest eigenvalue of sym K(0), N/m
    violations: list  # [(omega_lo, omega_hi), ...] rad/s where G has a negative eigenvalue
    grid: tuple  # (omega_lo, omega_hi, points)

    def summary(self) -> str:
        tail = (f"sym(D1) min eig {self.d1_min_eig:.4g} N s/m, sym K(0) min eig "
                f"{self.static_min_eig:.4g} N/m")
        if self.passive:
            return (f"passive on {self.grid[0]:.3g}..{self.grid[1]:.3g} rad/s "
                    f"(margin {self.margin:.3e}; {tail})")
        bands = ", ".join(f"{a:.4g}-{b:.4g}" for a, b in self.violations[:6]) or "none"
        more = "" if len(self.violations) <= 6 else f" (+{len(self.violations) - 6} more)"
        return (f"NOT passive: dissipation matrix negative at {bands}{more} rad/s; "
                f"worst at {self.worst_omega:.4g} rad/s, margin {self.margin:.3e}; {tail}")

    def to_dict(self) -> dict:
        return {"passive": self.passive, "margin": self.margin,
                "worst_omega": self.worst_omega, "d1_min_eig": self.d1_min_eig,
                "static_min_eig": self.static_min_eig,
                "violations_rad_s": [list(v) for v in self.violations],
                "grid_rad_s": list(self.grid)}


def dissipation_eigenvalues(K: np.ndarray) -> np.ndarray:
    """Eigenvalues of ``(K - K^H) / 2i`` for K of shape (nf, n, n), ascending, (nf, n)."""
    G = (K - np.conj(np.swapaxes(K, 1, 2))) / 2j
    return np.linalg.eigvalsh(G)


def passivity_grid(omega_data, points: int = 4000, model=None) -> np.ndarray:
    """Log grid [rad/s] from ``min(omega_data)/100`` to ``100 max(omega_data)`` plus the
    data frequencies, where :func:`check_passivity` evaluates the dissipation; with a
    ``model`` also the frequencies where its dissipation changes sign
    (:func:`hamiltonian_crossings`, where the test applies) and the geometric midpoints
    between consecutive ones, so that a violation narrower than the grid's spacing (0.4 %)
    is not missed."""
    omega_data = np.asarray(omega_data, dtype=float)
    pos = omega_data[omega_data > 0]
    lo = pos.min() / 100.0
    hi = pos.max() * 100.0
    parts = [np.geomspace(lo, hi, points), pos]
    cross = _crossings_of(model) if model is not None else np.zeros(0)
    if cross.size:
        edges = np.concatenate([[cross[0] / 2], cross, [cross[-1] * 2]])
        parts += [cross, np.sqrt(edges[:-1] * edges[1:])]
    return np.unique(np.concatenate(parts))


def _crossings_of(model) -> np.ndarray:
    """:func:`hamiltonian_crossings` of a SoilModel or a VectorFit; empty where the test
    does not apply (``sym(D1)`` not positive definite, ``K(0)`` not symmetric, unstable)."""
    if isinstance(model, VectorFit):
        n = model.n
        model = model.to_model(["w", "u", "phiL"][3 - n:] if n <= 3 else
                               [f"d{i}" for i in range(n)], 1.0)
    if not hasattr(model, "A") or model.n_states == 0 or not model.is_stable():
        return np.zeros(0)
    try:
        with np.errstate(all="ignore"):
            return hamiltonian_crossings(model)
    except (ValueError, np.linalg.LinAlgError):
        return np.zeros(0)


def check_passivity(model_or_response, omega_data, *, D1=None, points: int = 4000,
                    tol: float = 0.0) -> PassivityReport:
    """Passivity of a model on a frequency grid (module docstring).

    Parameters
    ----------
    model_or_response : SoilModel or VectorFit
        Anything with ``frequency_response(omega)`` -> (nf, n, n) [N/m] and ``D1``.
    omega_data : array_like
        The data's frequencies [rad/s]; the grid spans 1/100 of the lowest to 100 times
        the highest (:func:`passivity_grid`).
    D1 : ndarray, optional
        High-frequency damping [N s/m] if the model has none.
    points : int
        Grid points.
    tol : float
        Allowed negative margin (relative to the local ``|K(i Omega)|``, and to
        ``|K(0)|`` for the static stiffness).

    Returns
    -------
    PassivityReport
    """
    return _report(*_evaluate(model_or_response, omega_data, points, D1), tol)


def _evaluate(model_or_response, omega_data, points: int, D1):
    """The relative dissipation ``lambda_min(G) / |K|`` on the check's grid:
    ``(grid, rel, max |K| on the grid, D1, sym K(0))`` (:func:`check_passivity`)."""
    model = (model_or_response if callable(getattr(model_or_response, "frequency_response",
                                                   None)) else None)
    grid = passivity_grid(omega_data, points, model)
    if model is not None:
        K = model_or_response.frequency_response(grid)
        K0 = model_or_response.frequency_response(np.array([0.0]))[0].real
        D1 = model_or_response.D1
    else:
        K = model_or_response(grid)
        K0 = model_or_response(np.array([0.0]))[0].real
    lam = dissipation_eigenvalues(K)[:, 0]
    local = np.abs(K).max(axis=(1, 2))
    local[local == 0] = 1.0
    return grid, lam / local, float(local.max()), D1, K0


def _report(grid, rel, kmax, D1, K0, tol) -> PassivityReport:
    """The :class:`PassivityReport` of an evaluation by :func:`_evaluate`."""
    neg = rel < -tol
    bands = []
    if np.any(neg):
        idx = np.flatnonzero(neg)
        start = idx[0]
        for a, b in zip(idx[:-1], idx[1:]):
            if b != a + 1:
                bands.append((float(grid[start]), float(grid[a])))
                start = b
        bands.append((float(grid[start]), float(grid[idx[-1]])))
    d1 = float(np.linalg.eigvalsh(0.5 * (D1 + D1.T))[0]) if D1 is not None else float("nan")
    k0 = float(np.linalg.eigvalsh(0.5 * (K0 + K0.T))[0])
    k0_size = max(float(np.abs(K0).max()), 1e-300)
    passive = (not bands and (D1 is None or d1 >= -tol * kmax) and k0 >= -tol * k0_size)
    k = int(np.argmin(rel))
    return PassivityReport(bool(passive), float(rel[k]), float(grid[k]), d1, k0, bands,
                           (float(grid[0]), float(grid[-1]), int(len(grid))))


def _param_vector(fit: VectorFit):
    """Real parameters (residue entries, D1 and D0 entries) and a function to rebuild.

    A symmetric fit (every residue, ``D0`` and ``D1`` symmetric) is parametrized by its
    upper triangles, so that the perturbed model stays symmetric (reciprocal): an
    antisymmetric perturbation would change the dissipation ``(K - K^H) / 2i`` too and
    would otherwise be a cheap, unphysical way to meet the constraints.
    """
    n = fit.n
    mats = [fit.D0, fit.D1] + [R for R in fit.residues]
    symmetric = all(np.abs(M - M.T).max() <= 1e-12 * max(np.abs(M).max(), 1e-300)
                    for M in mats)
    iu = np.triu_indices(n) if symmetric else np.indices((n, n)).reshape(2, -1)
    m = len(iu[0])

    def pack(M):
        return M[iu]

    def unpack(v):
        M = np.zeros((n, n))
        M[iu] = v
        if symmetric:
            M = M + np.triu(M, 1).T
        return M

    parts = []
    for a, R in zip(fit.poles, fit.residues):
        parts.append(pack(R.real))
        if not _is_real(a):
            parts.append(pack(R.imag))
    parts.append(pack(fit.D1))
    parts.append(pack(fit.D0))
    x0 = np.concatenate(parts)

    def rebuild(x):
        res = np.zeros_like(fit.residues)
        i = 0
        for k, a in enumerate(fit.poles):
            re = unpack(x[i:i + m])
            i += m
            im = np.zeros((n, n))
            if not _is_real(a):
                im = unpack(x[i:i + m])
                i += m
            res[k] = re + 1j * im
        D1 = unpack(x[i:i + m])
        D0 = unpack(x[i + m:i + 2 * m])
        return VectorFit(fit.poles.copy(), res, D0, D1, fit.iterations, list(fit.history))

    rebuild.symmetric = symmetric
    rebuild.entries = m
    rebuild.unpack = unpack
    rebuild.d1_slice = slice(len(x0) - 2 * m, len(x0) - m)
    rebuild.pack = pack
    return x0, rebuild


def _response_matrix(fit: VectorFit, omega, rebuild, x0=None):
    """Linear map from the parameters to K on ``omega`` (complex, (nf*n*n, npar)).

    ``K`` is linear in the residues, ``D1`` and ``D0``: the column of a parameter is its
    partial-fraction basis function (``1/(s-a) + 1/(s-conj a)`` for a real part,
    ``i/(s-a) - i/(s-conj a)`` for an imaginary part, ``s`` for D1, 1 for D0) times the
    entries it sets (one, or a symmetric pair).  The map does not depend on the point
    ``x0``.
    """
    from .vectfit import _basis

    s = 1j * np.asarray(omega, dtype=float)
    n, m = fit.n, rebuild.entries
    funcs = np.hstack([_basis(s, fit.poles), s[:, None], np.ones((len(s), 1))])  # (nf, nb)
    patterns = np.stack([rebuild.unpack(np.eye(m)[q]) for q in range(m)])  # (m, n, n)
    J = funcs[:, :, None, None, None] * patterns[None, None]  # (nf, nb, m, n, n)
    return np.transpose(J, (0, 3, 4, 1, 2)).reshape(len(s) * n * n, funcs.shape[1] * m)


def enforce_passivity(fit: VectorFit, omega_data, K_data, *, max_iter: int = 40,
                      margin: float = 1e-6, frequency_weight=None, weights=None,
                      bounds=None) -> tuple[VectorFit, PassivityReport]:
    """Smallest weighted residue/D1 perturbation that makes the vector fit passive.

    Minimizes ``sum_j sum_e W_je^2 |Delta K_e(i Omega_j)|^2`` over the data, with ``W`` the
    fit's own weights (``weights`` (nf, n, n), or ``frequency_weight`` (nf,) over each
    entry's RMS, or each entry's RMS alone), so that the passive model is the one closest
    to the data in the fit's norm, subject to
    ``v^T Delta G(Omega_k) v >= -lambda_min(Omega_k) + margin |K(i Omega_k)|`` at the local
    minima of the violation (``v`` its eigenvector; the margin relative to the local size
    of K), iterated until the model is passive on the check's grid *and* by the
    Hamiltonian test with the margin :data:`ENFORCE_MARGIN` (:func:`passivity_problem`;
    its sign changes become constraint frequencies), at most ``max_iter`` times; the
    returned report says whether it is.  Poles, hence stability, are unchanged;
    ``bounds`` (``{"static": (lo, hi), "dashpot": (lo, hi)}``, (n, n) arrays, the limits a
    fit keeps, :func:`soil_fmu.limits.bounds`) keeps ``K(0)`` and ``D1`` in them.
    """
    with np.errstate(all="ignore"), warnings.catch_warnings():
        # the linearization on nearly singular steps: the outcome is checked
        warnings.simplefilter("ignore", RuntimeWarning)
        return _enforce(fit, omega_data, K_data, max_iter, margin, frequency_weight,
                        weights, bounds)


#: points of the grid on which the enforcement looks for violations (plus the data, the
#: model's sign changes and their midpoints, :func:`passivity_grid`); the verdict is the
#: Hamiltonian test's
ENFORCE_GRID = 1000


def _enforce(fit, omega_data, K_data, max_iter, margin, frequency_weight=None,
             weights=None, bounds=None):
    x0, rebuild = _param_vector(fit)
    omega_data = np.asarray(omega_data, dtype=float)
    n = fit.n
    if weights is None:
        rms = np.sqrt(np.mean(np.abs(K_data) ** 2, axis=0))
        rms[rms == 0] = 1.0
        fw = np.ones(len(omega_data)) if frequency_weight is None else np.asarray(
            frequency_weight, float) / np.sqrt(np.mean(np.asarray(frequency_weight) ** 2))
        weights = fw[:, None, None] / rms[None]
    Wd = np.asarray(weights, float).reshape(len(omega_data), n * n).ravel()
    Jd = _response_matrix(fit, omega_data, rebuild, x0) * Wd[:, None]  # rows (nf, n, n)
    H = np.real(Jd.conj().T @ Jd)
    npar = len(x0)
    # the bounds of K(0) and D1: rows of linear functions of the parameters and limits
    iu = np.triu_indices(n) if rebuild.symmetric else np.indices((n, n)).reshape(2, -1)
    bound_rows, bound_lo, bound_hi = [], [], []
    if bounds:
        J0 = _response_matrix(fit, np.array([0.0]), rebuild, x0).real.reshape(n, n, -1)
        eye = np.eye(npar)[rebuild.d1_slice]
        for key, rows in (("static", [J0[i, j] for i, j in zip(*iu)]), ("dashpot", eye)):
            if key in bounds:
                lo, hi = (np.asarray(b, float) for b in bounds[key])
                bound_rows += list(rows)
                bound_lo += [lo[i, j] for i, j in zip(*iu)]
                bound_hi += [hi[i, j] for i, j in zip(*iu)]
    bound_rows, bound_lo, bound_hi = (np.array(v) for v in (bound_rows, bound_lo, bound_hi))
    keep_static = bool(bounds) and "static" in bounds
    keep_dashpot = bool(bounds) and "dashpot" in bounds
    x = x0.copy()
    evaluation = _evaluate(rebuild(x), omega_data, ENFORCE_GRID, None)
    report = _report(*evaluation, 0.0)
    constraints_omega: list[float] = []
    for _ in range(max_iter):
        crossings = np.zeros(0)
        if report.passive:  # on the grid; the gate is the Hamiltonian test with a margin
            crossings = _margin_crossings(rebuild(x), ENFORCE_MARGIN)
            if crossings is None or not crossings.size:
                break
        current = rebuild(x)
        grid, rel = evaluation[:2]  # of the check just made, on its grid
        # local minima of the relative dissipation below the margin
        idx = [i for i in range(len(grid))
               if rel[i] < margin and (i == 0 or rel[i] <= rel[i - 1])
               and (i == len(grid) - 1 or rel[i] <= rel[i + 1])]
        new = {float(grid[i]) for i in idx}
        if crossings.size:  # the violations between the Hamiltonian's sign changes
            edges = np.concatenate([[crossings[0] / 2], crossings, [crossings[-1] * 2]])
            new |= set(np.sqrt(edges[:-1] * edges[1:]).tolist()) | set(crossings.tolist())
        constraints_omega = sorted(set(constraints_omega) | new)
        om_c = np.array(constraints_omega)
        Jc = _response_matrix(fit, om_c, rebuild, x)
        Kc = current.evaluate(om_c)
        A_rows, b_rows = [], []
        for k in range(len(om_c)):
            G = (Kc[k] - Kc[k].conj().T) / 2j
            w, V = np.linalg.eigh(G)
            target = margin * float(np.abs(Kc[k]).max())
            for j in range(n):
                if w[j] < target:
                    v = V[:, j]
                    # v^H G v = Im(v^H K v): its gradient over the parameters
                    dK = Jc[k * n * n:(k + 1) * n * n].reshape(n, n, -1)
                    grad = np.imag(np.einsum("i,ijp,j->p", v.conj(), dK, v))
                    A_rows.append(grad)
                    b_rows.append(target - w[j])
        # D1 symmetric part must stay >= 0 (high-frequency limit)
        D1s = 0.5 * (current.D1 + current.D1.T)
        w1, V1 = np.linalg.eigh(D1s)
        for j in range(n):
            if w1[j] < 0 and not keep_dashpot:
                grad = np.zeros(npar)
                v = V1[:, j]
                # d(v^T D1 v) over the D1 parameters (upper triangle if symmetric)
                dd = (2 * np.outer(v, v) - np.diag(v * v) if rebuild.symmetric
                      else np.outer(v, v))
                grad[rebuild.d1_slice] = rebuild.pack(dd)
                A_rows.append(grad)
                b_rows.append(-w1[j] + 1e-12 * abs(D1s).max())
        # static stiffness sym K(0) >= margin (K(s)/s positive real at s = 0)
        K0 = current.evaluate(np.array([0.0]))[0].real
        w0, V0 = np.linalg.eigh(0.5 * (K0 + K0.T))
        target = margin * float(np.abs(K0).max())
        J0 = _response_matrix(fit, np.array([0.0]), rebuild, x).real.reshape(n, n, -1)
        for j in range(n):
            if w0[j] < target and not keep_static:
                v = V0[:, j]
                A_rows.append(np.einsum("i,ijp,j->p", v, J0, v))
                b_rows.append(target - w0[j])
        if not A_rows:
            break
        if len(bound_rows):  # lo <= value(x) + rows @ step <= hi, aimed 1e-6 of the
            now = bound_rows @ x  # interval inside it (the QP meets it to ~1e-9)
            inset = 1e-6 * np.where(np.isfinite(bound_hi - bound_lo), bound_hi - bound_lo,
                                    0.0)
            for lim, sign in ((bound_lo + inset, 1.0), (bound_hi - inset, -1.0)):
                ok = np.isfinite(lim)
                A_rows += list(sign * bound_rows[ok])
                b_rows += list(sign * (lim[ok] - now[ok]))
        Acon = np.array(A_rows)
        bcon = np.array(b_rows)
        scale = np.sqrt(np.diag(H)).clip(min=1e-300)
        step = least_distance(H / np.outer(scale, scale), Acon / scale, bcon)
        if step is None:  # the linearized constraints cannot be met: give up
            break
        x = x + step / scale
        evaluation = _evaluate(rebuild(x), omega_data, ENFORCE_GRID, None)
        report = _report(*evaluation, 0.0)
    out = rebuild(x)
    if report.passive and passivity_problem(out.to_model(_dof_names(n), 1.0)) is not None:
        report.passive = False  # passive on the grid only: the gate below refuses it
    return out, report


def _dof_names(n: int) -> list[str]:
    return ["w", "u", "phiL"][3 - n:] if n <= 3 else [f"d{i}" for i in range(n)]


def least_distance(H, A, b, E=None):
    """The convex quadratic program ``min y^T H y / 2`` subject to ``A y >= b`` and
    ``E y = 0`` (``H`` symmetric positive semidefinite), exactly.

    On the null space ``y = N w`` of ``E`` and with ``H_N = N^T H N = L^T L`` (its
    eigenvalues floored at 1e-12 of the largest), ``u = L w`` turns it into the
    least-distance problem ``min |u|`` subject to ``G u >= b``, ``G = A N L^-1``, which is
    solved by non-negative least squares (Lawson & Hanson, *Solving Least Squares
    Problems*, 1974, ch. 23): with ``z >= 0`` minimizing ``|[G^T; b^T] z - e_last|`` and
    its residual ``r``, ``u = -r[:-1] / r[-1]`` (each constraint first scaled so that its
    row of ``[G, b]`` has norm 1, which leaves the solution unchanged).

    Parameters
    ----------
    H : ndarray, shape (p, p)
    A : ndarray, shape (m, p)
    b : ndarray, shape (m,)
    E : ndarray, shape (k, p), optional

    Returns
    -------
    ndarray, shape (p,), or None if the constraints cannot be met.
    """
    from scipy.optimize import nnls

    p = H.shape[0]
    N = np.eye(p)
    if E is not None and len(E):
        _, sv, Vt = np.linalg.svd(E)
        rank = int(np.sum(sv > 1e-12 * sv.max())) if sv.size else 0
        N = Vt[rank:].T
    lam, V = np.linalg.eigh(N.T @ H @ N)
    lam = np.maximum(lam, 1e-12 * max(float(lam.max()), 1e-300))
    Linv = V / np.sqrt(lam)
    G = A @ N @ Linv
    rows = np.linalg.norm(np.hstack([G, b[:, None]]), axis=1)  # the same problem, rows of
    rows[rows == 0] = 1.0  # [G, b] scaled to norm 1
    G, b = G / rows[:, None], b / rows
    M = np.vstack([G.T, b[None, :]])
    rhs = np.zeros(M.shape[0])
    rhs[-1] = 1.0
    z = nnls(M, rhs, maxiter=50 * M.shape[1])[0]
    r = M @ z - rhs
    if not abs(r[-1]) > 1e-12:
        return None
    return N @ (Linv @ (-r[:-1] / r[-1]))


#: Hamiltonian eigenvalues within this fraction of the largest one are at the origin
ORIGIN = 1e-6


def hamiltonian_crossings(model, tol: float = 1e-9) -> np.ndarray:
    """Frequencies [rad/s] where the dissipation of ``model`` changes sign, without any
    frequency grid (the Hamiltonian-matrix test).

    With ``K(0) = D0 - C A^-1 B`` symmetric, the force per velocity is

        K(s) / s = K(0) / s + Hp(s),     Hp(s) = D1 + C (sI - A)^-1 (A^-1 B),

    and ``K(0) / (i Omega)`` has no Hermitian part, so ``G(Omega) / Omega`` is the
    Hermitian part of ``Hp(i Omega)``.  For ``R = D1 + D1^T > 0`` that part is singular
    exactly at the imaginary eigenvalues ``i Omega`` of the Hamiltonian matrix

        M = [[A - B' R^-1 C, -B' R^-1 B'^T], [C^T R^-1 C, -A^T + C^T R^-1 B'^T]],
        B' = A^-1 B.

    Since ``Hp(i Omega) -> D1`` for ``Omega -> infinity``, the model is dissipative at every
    frequency iff ``sym(D1) > 0`` and this returns an empty array.

    An eigenvalue counts as imaginary if ``|Re lambda| <= tol |lambda|``; with a ``tol``
    well above round-off (the gate's :data:`GATE_MARGIN`) also the near-crossings, where
    the dissipation nearly touches zero, are returned: a verdict that round-off cannot
    flip (near a tangency two imaginary eigenvalues meet and round-off of 1e-16 moves them
    by about 1e-8 relative).  Eigenvalues at the origin (no dissipation at Omega = 0, as
    a causal model has; round-off splits such a double eigenvalue into a pair about
    1e-8 of the largest eigenvalue away from it) are not crossings: those within
    ``ORIGIN`` of the largest.

    Parameters
    ----------
    model : SoilModel
        Stable, with ``A`` invertible, ``sym(D1)`` positive definite and ``K(0)``
        symmetric.
    tol : float
        Relative distance from the imaginary axis of the eigenvalues that count.

    Returns
    -------
    ndarray
        The crossing frequencies ``Omega > 0`` [rad/s], sorted.

    Raises
    ------
    ValueError
        If the model is outside the test's assumptions.
    """
    A, B, C, D1 = model.A, model.B, model.C, model.D1
    R = D1 + D1.T
    if np.linalg.eigvalsh(R)[0] <= 0:
        raise ValueError("the Hamiltonian test needs sym(D1) positive definite")
    K0 = model.static_stiffness()
    if np.abs(K0 - K0.T).max() > 1e-9 * np.abs(K0).max():
        raise ValueError("the Hamiltonian test needs a symmetric static stiffness K(0)")
    if model.n_states == 0:
        return np.zeros(0)
    Bp = np.linalg.solve(A, B)
    Ri = np.linalg.inv(R)
    M = np.block([[A - Bp @ Ri @ C, -Bp @ Ri @ Bp.T],
                  [C.T @ Ri @ C, -A.T + C.T @ Ri @ Bp.T]])
    lam = np.linalg.eigvals(M)
    scale = max(np.abs(lam).max(), 1.0)
    on_axis = lam[(np.abs(lam.real) <= tol * np.abs(lam)) & (lam.imag > ORIGIN * scale)]
    return np.sort(on_axis.imag)


#: the passivity gate's margin: no eigenvalue of the Hamiltonian test within this
#: relative distance of the imaginary axis (:func:`hamiltonian_crossings`), so that the
#: model's dissipation does not even nearly touch zero, a verdict that round-off of
#: another machine's linear algebra cannot flip; the enforcement aims at
#: ``ENFORCE_MARGIN``, twice that
GATE_MARGIN = 1e-6
ENFORCE_MARGIN = 2 * GATE_MARGIN


def _margin_crossings(model, margin: float):
    """:func:`hamiltonian_crossings` of ``model`` (a SoilModel or a VectorFit) with the
    relative distance ``margin``; None if the test does not apply (``sym(D1)`` not
    positive definite, ``K(0)`` not symmetric)."""
    if isinstance(model, VectorFit):
        model = model.to_model(_dof_names(model.n), 1.0)
    try:
        with np.errstate(all="ignore"):
            return hamiltonian_crossings(model, tol=margin)
    except (ValueError, np.linalg.LinAlgError):
        return None


def is_passive_hamiltonian(model, margin: float = 1e-9) -> bool:
    """Passivity by :func:`hamiltonian_crossings` (no frequency grid): ``sym(D1) > 0``,
    ``sym K(0) >= 0`` and no eigenvalue of the Hamiltonian test within ``margin``
    (relative) of the imaginary axis: no sign change of the dissipation at any
    frequency."""
    R = model.D1 + model.D1.T
    if np.linalg.eigvalsh(R)[0] < 0:
        return False  # G ~ Omega sym(D1) is negative at high frequency
    K0 = model.static_stiffness()
    if np.linalg.eigvalsh((K0 + K0.T) / 2)[0] < 0:
        return False
    return hamiltonian_crossings(model, tol=margin).size == 0


def passivity_problem(model, omega_max: float = 2e4, margin: float = GATE_MARGIN
                      ) -> str | None:
    """Why ``model`` is not passive, or None: the Hamiltonian test where it applies
    (``sym(D1) > 0``, symmetric ``K(0)``), with the gate's ``margin`` (no eigenvalue
    within that relative distance of the imaginary axis: the dissipation neither changes
    sign nor nearly touches zero at any frequency), else the dissipation on a grid from
    1e-3 to ``omega_max`` rad/s."""
    with np.errstate(all="ignore"):  # a model near the float range: reported below
        return _passivity_problem(model, omega_max, margin)


def _passivity_problem(model, omega_max, margin):
    K0 = model.static_stiffness()
    if np.linalg.eigvalsh((K0 + K0.T) / 2)[0] < 0:
        return "negative static stiffness K(0)"
    R = model.D1 + model.D1.T
    if np.linalg.eigvalsh(R)[0] < 0:
        return "negative high-frequency damping sym(D1)"
    try:
        cross = hamiltonian_crossings(model, tol=margin)
        return (f"the dissipation changes sign (or nearly touches zero) at "
                f"{', '.join(f'{w:.4g}' for w in cross[:4])} rad/s") if cross.size else None
    except ValueError:  # outside the Hamiltonian test's assumptions: a dense grid
        rep = check_passivity(model, np.geomspace(1e-3, omega_max, 50))
        return None if rep.passive else rep.summary()
