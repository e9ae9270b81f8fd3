"""The coupled platform-soil system as one linear first-order system (eq. 22-25).

Platform ``J q'' + f_soil = f_rotor`` with the soil model ``f_soil = D0 q + D1 q' + C x``,
``x' = A x + B q``.  With ``z = [q, v, x]`` (``v = q'``)::

    z' = Ac z + Bc f_rotor,
    Ac = [[0, I, 0], [-J^-1 D0, -J^-1 D1, -J^-1 C], [B, 0, A]],   Bc = [0; J^-1; 0].

The paper's descriptor form (eq. 25), used for the modal tables (left eigenvectors, modal
content ``y^T f``), keeps the inertia on the left and is made symmetric by multiplying the
kinematic rows by J::

    E z' = Abar z + [f; 0; 0],   z = [v, q, x]   (horizontal-rocking, eq. 26),
    E = diag(J, J, I),   Abar = [[-D1, -D0, -C], [J, 0, 0], [0, B, A]],

and ``z = [q, v, x]`` for the vertical motion (the paper's Table 1-2 order).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soil_fmu.model import ModelError, SoilModel
from ssi_kernel.platform import Platform


@dataclass
class CoupledSystem:
    """The platform on the soil model as ``z' = Ac z + Bc f_rotor``, ``z = [q, v, x]``."""

    model: SoilModel
    platform: Platform
    J: np.ndarray
    Ac: np.ndarray
    Bc: np.ndarray

    @property
    def dofs(self) -> list[str]:
        return self.model.dofs

    @property
    def n(self) -> int:
        return self.model.n_dofs

    @property
    def n_states(self) -> int:
        return self.Ac.shape[0]

    def output_matrix(self) -> np.ndarray:
        """Rows giving ``[q; v; f_soil]`` from ``z = [q, v, x]``."""
        n, nx = self.n, self.model.n_states
        m = self.model
        R = np.zeros((3 * n, 2 * n + nx))
        R[:n, :n] = np.eye(n)
        R[n:2 * n, n:2 * n] = np.eye(n)
        R[2 * n:, :n] = m.D0
        R[2 * n:, n:2 * n] = m.D1
        R[2 * n:, 2 * n:] = m.C
        return R

    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.Ac)


def build_coupled(model: SoilModel, platform: Platform, omega: float | None = None
                  ) -> CoupledSystem:
    """Assemble ``z' = Ac z + Bc f`` (see module docstring).

    Parameters
    ----------
    model : SoilModel
        n DOFs, nx states; its scaling length must be the platform's L.
    platform : Platform or ssi_kernel.rigid_platform.ScaledPlatform
        Planar, or six DOFs.  A six-DOF platform with a spinning rotor (``J_p > 0``) adds
        its gyroscopic matrix at the rotor speed ``omega`` to the damping:
        ``J v' = -(D1 + G(omega)) v - D0 q - C x + f``.
    omega : float, optional
        The (constant) rotor speed [rad/s] of the gyroscopic terms; required when
        ``J_p > 0``.

    Returns
    -------
    CoupledSystem
        ``Ac`` (2n + nx square, 1/s), ``Bc`` (2n + nx, n) [1/kg], ``J`` (n, n) [kg].
    """
    if abs(model.scaling_length - platform.L) > 1e-12 * platform.L:
        raise ModelError(
            f"the soil model is scaled with L = {model.scaling_length:g} m but the platform "
            f"uses L = {platform.L:g} m; refit with `scaling_length` = {platform.L:g} or set "
            f"the platform's L to {model.scaling_length:g}")
    J = platform.mass_matrix(model.dofs)
    Jinv = np.linalg.inv(J)
    n, nx = model.n_dofs, model.n_states
    N = 2 * n + nx
    Ac = np.zeros((N, N))
    Ac[:n, n:2 * n] = np.eye(n)
    Ac[n:2 * n, :n] = -Jinv @ model.D0
    Ac[n:2 * n, n:2 * n] = -Jinv @ (model.D1 + gyroscopic_matrix(model, platform, omega))
    Ac[n:2 * n, 2 * n:] = -Jinv @ model.C
    Ac[2 * n:, :n] = model.B
    Ac[2 * n:, 2 * n:] = model.A
    Bc = np.zeros((N, n))
    Bc[n:2 * n] = Jinv
    return CoupledSystem(model, platform, J, Ac, Bc)


def gyroscopic_matrix(model: SoilModel, platform, omega: float | None) -> np.ndarray:
    """The platform's gyroscopic matrix on the model's DOFs at ``omega`` [rad/s] (zero
    for a planar platform or ``J_p = 0``); refused without a speed when ``J_p > 0``."""
    if getattr(platform, "gyroscopic_inertia", 0.0) == 0.0:
        return np.zeros((model.n_dofs, model.n_dofs))
    if omega is None:
        raise ModelError("the rotor spins with a polar inertia J_p > 0: its gyroscopic terms "
                         "need the rotor speed, which must be constant (a constant-speed "
                         "profile; the monolithic solver integrates a time-invariant system)")
    return platform.gyroscopic(float(omega), model.dofs)


#: the velocity state of each DOF, as the modal tables name it
VELOCITY_NAMES = {"w": "v_z", "u": "v_x", "phiL": "omega_y L", "ux": "v_x", "uy": "v_y",
                  "uz": "v_z", "rxL": "omega_x L", "ryL": "omega_y L", "rzL": "omega_z L"}


def paper_descriptor(model: SoilModel, platform: Platform, omega: float | None = None):
    """``(E, Abar, f_rows, labels)`` in the paper's state order (see module docstring).

    ``f_rows`` are the rows where the rotor force enters; ``labels`` name each state.  A
    six-DOF platform's gyroscopic matrix at ``omega`` [rad/s] joins the damping:
    ``-(D1 + G(omega))`` in the momentum rows.
    """
    J = platform.mass_matrix(model.dofs)
    n, nx = model.n_dofs, model.n_states
    N = 2 * n + nx
    vel_first = n > 1  # eq. (26): [v_x, omega_y L, u, phiL, z...]; vertical: [w, v_z, z...]
    iv = slice(0, n) if vel_first else slice(n, 2 * n)
    iq = slice(n, 2 * n) if vel_first else slice(0, n)
    ix = slice(2 * n, N)
    E = np.zeros((N, N))
    Ab = np.zeros((N, N))
    # momentum rows:  J v' = -D1 v - D0 q - C x + f
    rows_f = iv
    E[rows_f, iv] = J
    Ab[rows_f, iv] = -(model.D1 + gyroscopic_matrix(model, platform, omega))
    Ab[rows_f, iq] = -model.D0
    Ab[rows_f, ix] = -model.C
    # kinematic rows (times J):  J q' = J v
    E[iq, iq] = J
    Ab[iq, iv] = J
    # soil states:  x' = A x + B q
    E[ix, ix] = np.eye(nx)
    Ab[ix, ix] = model.A
    Ab[ix, iq] = model.B
    labels = [""] * N
    for k, d in enumerate(model.dofs):
        labels[iv.start + k] = VELOCITY_NAMES[d]
        labels[iq.start + k] = d
    for k in range(nx):
        labels[2 * n + k] = f"z{k + 1}"
    return E, Ab, rows_f, labels
