"""The numpy kernel against scipy and closed forms: matrix exponential, Van Loan maps of
polynomial inputs, moments, the soil's projected force and interface matrix, its work."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import network_model
from scipy import integrate, linalg

from ssi_kernel.lti import expm, hermite_to_taylor, moment_matrix, polynomial_input_maps
from ssi_kernel.soil_stepper import SoilStepper


def _stiff_matrix(rng, n=8):
    """A stable matrix with eigenvalues from -1e4 to -1 and oscillatory pairs."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    D = np.diag(-np.geomspace(1.0, 1e4, n))
    D[0, 1], D[1, 0] = 300.0, -300.0
    return Q @ D @ Q.T


@pytest.mark.parametrize("scale", [1e-3, 1.0, 30.0, 3e3])
def test_expm_equals_scipy(scale):
    rng = np.random.default_rng(1)
    for M in (rng.normal(size=(7, 7)) * min(scale, 1.0), _stiff_matrix(rng) * 1e-3 * scale,
              np.triu(np.ones((5, 5)), 1) * scale):
        ref = linalg.expm(M)
        got = expm(M)
        assert np.abs(got - ref).max() <= 1e-12 * max(np.abs(ref).max(), 1.0), scale


def test_polynomial_input_maps_equal_quadrature():
    """G_k = int_0^h e^(A (h - tau)) B tau^k / k! d tau, by adaptive quadrature."""
    rng = np.random.default_rng(2)
    A = _stiff_matrix(rng, 6) * 1e-2
    B = rng.normal(size=(6, 2))
    h = 3e-2
    Phi, G = polynomial_input_maps(A, B, h, 3)
    assert np.allclose(Phi, linalg.expm(A * h), rtol=0, atol=1e-14)
    for k in range(4):
        ref, _ = integrate.quad_vec(
            lambda tau, k=k: linalg.expm(A * (h - tau)) @ B * tau ** k / math.factorial(k),
            0.0, h, epsabs=1e-18, epsrel=1e-13)
        assert np.abs(G[k] - ref).max() <= 1e-11 * np.abs(ref).max(), k


def test_moment_matrix_and_hermite_cubic():
    h = 0.37
    H = moment_matrix(h, 2)
    for a in range(3):
        for b in range(3):
            ref, _ = integrate.quad(lambda t, a=a, b=b: (h - t) ** a / math.factorial(a)
                                    * t ** b / math.factorial(b), 0, h, epsrel=1e-14)
            assert H[a, b] == pytest.approx(ref, rel=1e-13)
    y0, dy0, y1, dy1 = 0.3, -1.2, 0.9, 2.5
    c2, c3 = hermite_to_taylor(y0, dy0, y1, dy1, h)
    assert y0 + dy0 * h + c2 * h ** 2 / 2 + c3 * h ** 3 / 6 == pytest.approx(y1, rel=1e-14)
    assert dy0 + c2 * h + c3 * h ** 2 / 2 == pytest.approx(dy1, rel=1e-14)


def _force_history(model, x0, u, h, nodes):
    """Soil force along the cubic input motion, independently: the state by quadrature of
    the variation-of-constants integral at each node (scipy)."""
    n = model.n_dofs
    q0, v, a, j = u[:n], u[n:2 * n], u[2 * n:3 * n], u[3 * n:]
    def qf(s):
        return q0 + v * s + a * s ** 2 / 2 + j * s ** 3 / 6

    out = []
    for t in nodes:
        xt = linalg.expm(model.A * t) @ x0
        if t > 0:
            xt = xt + integrate.quad_vec(lambda s, t=t: linalg.expm(model.A * (t - s))
                                         @ model.B @ qf(s), 0, t, epsabs=0, epsrel=1e-12)[0]
        dq = v + a * t + j * t ** 2 / 2
        out.append(model.C @ xt + model.D0 @ qf(t) + model.D1 @ dq)
    return np.array(out)


def test_projected_force_and_interface_matrix_are_exact():
    """e_free + SJ d is the L2 projection onto quadratics of the force over the step for
    the motion q + d0 tau + d1 tau^2/2 + d2 tau^3/6, computed here from the force at
    Gauss-Legendre nodes (least squares in the Legendre basis); the projection is
    self-adjoint: int e . p = int f . p for every quadratic p; and the soil's work over
    the step equals int f . q' by quadrature."""
    model, *_ = network_model(2, 2, seed=5, scale=(3e8, 2e6, 3e3))
    n, h = model.n_dofs, 2e-3
    st = SoilStepper(model.A, model.B, model.C, model.D0, model.D1, h)
    rng = np.random.default_rng(3)
    st.x = rng.normal(size=model.n_states) * 1e-5
    q0 = rng.normal(size=n) * 1e-4
    d = rng.normal(size=3 * n) * np.repeat([1e-2, 1.0, 1e2], n)  # (v, a, j)
    u = np.concatenate([q0, d])
    e = st.outputs(np.concatenate([q0, d[:n]]))[3 * n:6 * n] + st.interface_jacobian @ d
    xg, wg = np.polynomial.legendre.leggauss(12)
    tau, w = h * (xg + 1) / 2, h * wg / 2
    f = _force_history(model, st.x.copy(), u, h, tau)
    # L2 projection by weighted least squares on 1, tau, tau^2/2
    V = np.stack([np.ones_like(tau), tau, tau ** 2 / 2], axis=1)
    coef = np.linalg.solve(V.T @ (w[:, None] * V), V.T @ (w[:, None] * f))  # (3, n)
    # per coefficient (measured 7e-13; 1.5e-5 in e2 before the balancing of expm_balanced)
    assert np.all(np.abs(e - coef.reshape(-1)) <= 1e-11 * np.abs(coef.reshape(-1)))
    proj = V @ e.reshape(3, n)
    for p in V.T:
        assert np.allclose(w @ (p[:, None] * proj), w @ (p[:, None] * f), rtol=1e-11, atol=0)
    dq = d[:n] + d[n:2 * n] * tau[:, None] + d[2 * n:] * tau[:, None] ** 2 / 2
    work = float(np.sum(w[:, None] * f * dq))
    st.step(h, u)
    assert st.work == pytest.approx(work, rel=1e-12)  # measured 2e-16
