"""Shared test helpers: exactly rational soil models built from mechanical networks."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from soil_fmu.model import SoilModel

#: the installed command (its entry point handles Ctrl-C from the first instant)
COSIM = str(Path(sys.executable).with_name("cosim"))


@pytest.fixture(scope="session")
def paper_vf():
    """The vector fits (default weighting) of both built-in paper tables at the paper's
    orders, computed once per test session: {case: FitResult}."""
    from soil_fmu import datasets
    from soil_fmu.fitting import FitOptions, fit_table

    out = {}
    for case in datasets.PAPER_CASES:
        ds = datasets.get(case)
        out[case] = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                              **ds.conversion)
    return out


@pytest.fixture(scope="session")
def stratum_vf(tmp_path_factory, paper_vf):
    """The built-in stratum table's vector fit at the paper's orders, and its JSON file."""
    model = paper_vf["stratum"].model
    path = tmp_path_factory.mktemp("stratum_vf") / "stratum.json"
    model.to_json(path)
    return model, path


@pytest.fixture(scope="session")
def default_fits():
    """The default fit (``FitOptions()``: order auto, relative weighting, K(0) and D1
    kept) of every built-in table, computed once per test session: {name: FitResult}."""
    from soil_fmu import datasets
    from soil_fmu.fitting import fit_table

    return {name: fit_table(datasets.get(name).load(), **datasets.get(name).conversion)
            for name in datasets.names("planar")}


def network_model(n_dofs: int, n_masses: int, seed: int = 0, scale=(2e7, 4e5, 3e3),
                  dofs=None):
    """Spring-dashpot network with internal masses, exactly rational of known degree.

    Interface DOFs q (n_dofs) and internal masses y (n_masses) connected by a random
    symmetric positive definite stiffness K and damping C; masses diag(m).  The dynamic
    stiffness seen at q is the Schur complement

        K(s) = Z_qq - Z_qy Z_yy^-1 Z_yq,    Z = K + s C + s^2 blockdiag(0, m),

    passive, reciprocal, of McMillan degree 2 n_masses: realized exactly as a SoilModel
    (states [y, y']) on ``dofs`` (default the planar ones of n_dofs).  Returns
    (model, K, C, m).
    """
    rng = np.random.default_rng(seed)
    n = n_dofs + n_masses
    k_s, c_s, m_s = scale
    R = rng.normal(size=(n, n))
    Kt = k_s * (R @ R.T / n + 0.3 * np.eye(n))
    R = rng.normal(size=(n, n))
    Ct = c_s * (R @ R.T / n + 0.2 * np.eye(n))
    m = m_s * rng.uniform(0.5, 2.0, n_masses)
    q, y = slice(0, n_dofs), slice(n_dofs, n)
    Minv = np.diag(1.0 / m)
    # internal: m y'' + C_yy y' + K_yy y = -(C_yq q' + K_yq q)
    # force:    f = K_qq q + C_qq q' + K_qy y + C_qy y'
    # states x = [y, m y' + C_yq q]  (momentum-like, removes the q' input)
    nm = n_masses
    A = np.zeros((2 * nm, 2 * nm))
    B = np.zeros((2 * nm, n_dofs))
    # y' = Minv (p - C_yq q) ; p' = m y'' + C_yq q' = -C_yy y' - K_yy y - K_yq q
    A[:nm, nm:] = Minv
    B[:nm] = -Minv @ Ct[y, q]
    A[nm:, :nm] = -Kt[y, y]
    A[nm:, nm:] = -Ct[y, y] @ Minv
    B[nm:] = Ct[y, y] @ Minv @ Ct[y, q] - Kt[y, q]
    # f = K_qq q + C_qq q' + K_qy y + C_qy Minv (p - C_yq q)
    C = np.hstack([Kt[q, y], Ct[q, y] @ Minv])
    D0 = Kt[q, q] - Ct[q, y] @ Minv @ Ct[y, q]
    D1 = Ct[q, q]
    if dofs is None:
        dofs = {1: ["w"], 2: ["u", "phiL"], 3: ["w", "u", "phiL"]}[n_dofs]
    model = SoilModel(A, B, C, D0, D1, dofs)
    return model, Kt, Ct, m


def network_response(Kt, Ct, m, n_dofs, s):
    """Direct Schur-complement evaluation of the network, independent of the realization."""
    s = np.atleast_1d(s)
    n = Kt.shape[0]
    out = []
    for sk in s:
        Mfull = np.zeros((n, n))
        Mfull[n_dofs:, n_dofs:] = np.diag(m)
        Z = Kt + sk * Ct + sk ** 2 * Mfull
        q, y = slice(0, n_dofs), slice(n_dofs, n)
        out.append(Z[q, q] - Z[q, y] @ np.linalg.solve(Z[y, y], Z[y, q]))
    return np.array(out)


@pytest.fixture
def omega_grid():
    return np.linspace(0.5, 200.0, 80)
