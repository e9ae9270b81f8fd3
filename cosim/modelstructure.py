"""Exact dependencies of the soil FMU's outputs and derivatives (FMI ``ModelStructure``).

The soil model (``x' = A x + B q``, ``f = D0 q + D1 q' + C x``) of a pile group is block
sparse: the vertical DOF does not couple to the horizontal-rocking pair, and a state
belongs to one block.  A host that builds its Jacobian from ``ModelStructure`` (an implicit
ME solver, an algebraic-loop solver) gains from the exact pattern; declaring "depends on
everything" is allowed but costs it.  The patterns follow from the matrices' structural
zeros (boolean products, so no round-off can turn a zero into a dependency):

* ``f_i``: ``q_j`` where ``D0_ij != 0``, ``v_j`` where ``D1_ij != 0``, ``x_k`` where
  ``C_ik != 0``;
* ``m_i = (C x)_i``: ``x_k`` where ``C_ik != 0``;
* ``dm_i = (C A x + C B q)_i``: ``x`` where ``(|C| |A|)_i != 0``, ``q`` where
  ``(|C| |B|)_i != 0``;
* ``pf0..2_i`` (the projected force over the next interface step for the motion held at
  ``q``): ``x`` where ``(|C| R)_i != 0`` and ``q`` where ``D0_ij != 0`` or
  ``(|C| R |B|)_ij != 0``, with ``R`` the reachability of ``A`` (the pattern of
  ``e^(A t)``, the transitive closure of ``I + |A|``);
* ``der(x_k)``: ``x`` where ``A_kl != 0``, ``q`` where ``B_kj != 0``;
* ``der(work) = f . v``: the union of the ``f_i`` patterns and every ``v_j``;
  ``der(work_memory) = (C x) . v``: the ``m_i`` patterns and every ``v_j``.
"""

from __future__ import annotations

import numpy as np


def _nz(M) -> np.ndarray:
    return np.asarray(M) != 0


def _bool_mul(X, Y) -> np.ndarray:
    return (X.astype(np.int64) @ Y.astype(np.int64)) > 0


def reachability(A) -> np.ndarray:
    """Boolean pattern of ``e^(A t)`` (any t > 0): the transitive closure of ``I + |A|``,
    shape (nx, nx)."""
    nx = np.asarray(A).shape[0]
    R = np.eye(nx, dtype=bool) | _nz(A)
    while True:
        R2 = _bool_mul(R, R)
        if np.array_equal(R2, R):
            return R
        R = R2


def soil_dependencies(A, B, C, D0, D1) -> dict:
    """Dependencies of the soil FMU's outputs and derivatives (module docstring).

    Parameters
    ----------
    A, B, C, D0, D1 : ndarray
        The model in the physical ports, shapes (nx, nx), (nx, n), (n, nx), (n, n), (n, n).

    Returns
    -------
    dict
        ``{(group, i): {"q": [j..], "v": [j..], "x": [k..]}}`` for the groups ``f, m, dm,
        pf`` (i a port index; the pattern of ``pf`` holds for ``pf0, pf1, pf2``), ``der_x``
        (i a state index), ``der_work`` and ``der_work_memory`` (i = 0); indices 0-based.
    """
    A, B, C, D0, D1 = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C, D0, D1))
    n, nx = D0.shape[0], A.shape[0]
    if nx == 0:
        A, B, C = np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0))
    SA, SB, SC = _nz(A), _nz(B), _nz(C)
    R = reachability(A) if nx else np.zeros((0, 0), bool)
    CA, CB = _bool_mul(SC, SA), _bool_mul(SC, SB)
    CR = _bool_mul(SC, R)
    CRB = _bool_mul(CR, SB)

    def where(row) -> list[int]:
        return [int(k) for k in np.flatnonzero(row)]

    out = {}
    for i in range(n):
        out[("f", i)] = {"q": where(_nz(D0)[i]), "v": where(_nz(D1)[i]), "x": where(SC[i])}
        out[("m", i)] = {"q": [], "v": [], "x": where(SC[i])}
        out[("dm", i)] = {"q": where(CB[i]), "v": [], "x": where(CA[i])}
        out[("pf", i)] = {"q": where(_nz(D0)[i] | CRB[i]), "v": [], "x": where(CR[i])}
    for k in range(nx):
        out[("der_x", k)] = {"q": where(SB[k]), "v": [], "x": where(SA[k])}
    for name, group in (("der_work", "f"), ("der_work_memory", "m")):
        dep = {"q": set(), "v": set(range(n)), "x": set()}
        for i in range(n):
            for key in dep:
                dep[key] |= set(out[(group, i)][key])
        out[(name, 0)] = {key: sorted(v) for key, v in dep.items()}
    return out
