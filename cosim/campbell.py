"""The Campbell diagram: the coupled platform-soil modes against the rotor speed.

With a spinning rotor (polar inertia ``J_p > 0``) the platform's equations carry the
gyroscopic matrix ``G(Omega)`` (:mod:`ssi_kernel.rigid_platform`), and the eigenvalues of
the coupled system ``z' = Ac(Omega) z`` (:func:`cosim.coupled.build_coupled`) move with
the speed: a rocking pair coupled by the spin splits into a forward and a backward
whirl.  A mode's damped frequency ``beta_j(Omega) = Im lambda_j`` that crosses the
synchronous line ``beta = Omega`` (the unbalance's frequency) is a critical speed, if the
mode is damped little enough to peak and the unbalance excites it.
Without spin (``J_p = 0``) the lines are flat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .coupled import build_coupled

#: a crossing counts as a critical speed when the mode's damping ratio is below this:
#: a damped oscillator's response to a force of rising frequency has a peak only for
#: nu < 1 / sqrt(2)
RESONANT_DAMPING = 1.0 / np.sqrt(2.0)


#: a crossing counts as a critical speed when its mode's resonant response to the
#: unbalance (modal force over |Re lambda|, in the displacements) is at least this share
#: of the largest crossing's: the modes the rotor hardly excites are left out
CRITICAL_SHARE = 0.1


@dataclass
class Campbell:
    """Modes at each speed.

    Attributes
    ----------
    speeds : ndarray, shape (m,)
        Rotor speeds [rad/s].
    frequencies : ndarray, shape (m, k)
        Damped frequencies ``Im lambda > 0`` [rad/s] of the coupled system at each speed,
        ascending (k: the oscillating modes, the same count at every speed).
    damping : ndarray, shape (m, k)
        Their damping ratios ``-Re lambda / |lambda|``.
    critical : list of (float, float)
        ``(speed, frequency)`` [rad/s] where a mode with damping below
        :data:`RESONANT_DAMPING` crosses the synchronous line ``beta = Omega`` (linear
        interpolation between speeds) and the unbalance excites it (:data:`CRITICAL_SHARE`).
    """

    speeds: np.ndarray
    frequencies: np.ndarray
    damping: np.ndarray
    critical: list

    def to_csv(self, path) -> None:
        """Columns ``omega_r`` [rad/s], ``f1 .. fk`` [rad/s], ``nu1 .. nuk`` [-]."""
        k = self.frequencies.shape[1]
        header = (["omega_r"] + [f"f{j + 1}" for j in range(k)]
                  + [f"nu{j + 1}" for j in range(k)])
        with open(path, "w") as fh:
            fh.write("# Campbell diagram: damped frequencies f_j = Im lambda_j [rad/s] and "
                     "damping ratios nu_j of the coupled modes against the rotor speed "
                     "omega_r [rad/s]\n")
            fh.write(",".join(header) + "\n")
            for i, w in enumerate(self.speeds):
                fh.write(",".join(f"{v:.10g}" for v in [w, *self.frequencies[i],
                                                        *self.damping[i]]) + "\n")

    def plot(self, path, title: str = "Campbell diagram") -> None:
        """The modes' frequencies against the speed, coloured by damping, with the
        synchronous line and the critical speeds marked (PNG)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7.0, 4.6))
        top = float(self.speeds.max())
        shown = self.frequencies[:, self.frequencies.min(axis=0) <= 1.5 * top]
        nus = self.damping[:, self.frequencies.min(axis=0) <= 1.5 * top]
        for j in range(shown.shape[1]):
            sc = ax.scatter(self.speeds, shown[:, j], c=nus[:, j], s=6, cmap="viridis_r",
                            vmin=0, vmax=max(0.3, float(nus.max()) if nus.size else 0.3))
        ax.plot([0, top], [0, top], "k--", lw=1, label="synchronous: beta = omega_r")
        for w, f in self.critical:
            ax.plot([w], [f], "o", mfc="none", color="tab:red", ms=8)
        if self.critical:
            ax.plot([], [], "o", mfc="none", color="tab:red", label="critical speeds")
        if shown.shape[1]:
            fig.colorbar(sc, ax=ax, label="damping ratio nu")
        ax.set_xlabel("rotor speed omega_r [rad/s]")
        ax.set_ylabel("damped frequency Im lambda [rad/s]")
        ax.set_ylim(0, 1.5 * top)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)


def campbell(model, platform, speeds) -> Campbell:
    """The coupled modes at each rotor speed (module docstring).

    Parameters
    ----------
    model : soil_fmu.model.SoilModel
        Six DOFs (or planar: the lines are then flat).
    platform : ssi_kernel.rigid_platform.ScaledPlatform or ssi_kernel.platform.Platform
    speeds : array_like, shape (m,)
        Rotor speeds [rad/s], ascending.

    Returns
    -------
    Campbell
    """
    speeds = np.asarray(speeds, float)
    freqs, damp, resp = [], [], []
    n = model.n_dofs
    for w in speeds:
        sys = build_coupled(model, platform, float(w))
        lam, X = np.linalg.eig(sys.Ac)
        sel = np.flatnonzero(lam.imag > 0)
        sel = sel[np.argsort(lam[sel].imag)]
        osc = lam[sel]
        freqs.append(osc.imag)
        damp.append(-osc.real / np.abs(osc))
        # each mode's resonant response to the unbalance at this speed: the modal force
        # (X^-1 Bc F^)_j over |Re lambda_j|, in the displacements X[:n, j]
        F = platform.harmonic_force(np.array([max(float(w), 1e-9)]), model.dofs)[0]
        with np.errstate(all="ignore"):
            modal = np.linalg.solve(X, sys.Bc @ F)[sel]
        resp.append(np.linalg.norm(X[:n, sel], axis=0) * np.abs(modal)
                    / np.maximum(-osc.real, 1e-300))
    k = min(len(f) for f in freqs)  # a pair that turns real at some speed is dropped
    F = np.array([f[:k] for f in freqs])
    D = np.array([d[:k] for d in damp])
    R = np.array([r[:k] for r in resp])
    found = []
    for j in range(k):
        g = F[:, j] - speeds
        for i in np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0):
            if max(D[i, j], D[i + 1, j]) >= RESONANT_DAMPING:
                continue  # so damped that the unbalance response has no peak there
            s = speeds[i] + (speeds[i + 1] - speeds[i]) * g[i] / (g[i] - g[i + 1])
            found.append((float(s), float(max(R[i, j], R[i + 1, j]))))
    top = max((r for _, r in found), default=0.0)
    critical = sorted((s, s) for s, r in found if r >= CRITICAL_SHARE * top)
    return Campbell(speeds, F, D, critical)
