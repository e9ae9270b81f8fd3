"""Spectra of time histories and the steady-state unbalance response.

* :func:`amplitude_spectrum`: one-sided amplitude spectrum ``2 |X_k| / N`` of a sampled
  history (the paper plots it on a logarithmic axis, Figs. 8-13).
* :func:`steady_state_from_table`: harmonic response of the platform at constant rotor
  speed ``Omega`` computed straight from the impedance table (no fit)::

      q^ = (K(Omega) - Omega^2 J)^-1 F^(Omega),   F^_u = m_r e_r Omega^2, F^_w = i m_r e_r Omega^2,

  with ``K`` interpolated between the table's frequencies by cubic splines of its real and
  imaginary parts (selectively scaled, symmetrized as the fit is).
* :func:`steady_state_from_model`: the same with the fitted model's ``K(i Omega)``.
* :func:`envelope`: running maximum of ``|q(t)|`` in windows, against the instantaneous
  rotor speed, to compare the run-up with the steady state (delay and reduction of the
  peak during a passage through resonance, Markert & Seidler 2001).
"""

from __future__ import annotations

import numpy as np

from soil_fmu.model import SoilModel
from soil_fmu.response import steady_amplitudes, table_interpolant
from soil_fmu.tables import ImpedanceTable
from ssi_kernel.platform import Platform


def amplitude_spectrum(t: np.ndarray, x: np.ndarray):
    """One-sided amplitude spectrum ``2 |X_k| / N`` of a uniformly sampled signal.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times [s], uniform.
    x : ndarray, shape (N,)
        The signal (its mean is removed).

    Returns
    -------
    f : ndarray
        Frequencies [Hz] (multiply by 2 pi for rad/s).
    amplitude : ndarray
        In the unit of ``x``.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    dt = float(np.median(np.diff(t)))
    X = np.fft.rfft(x - x.mean())
    f = np.fft.rfftfreq(len(x), dt)
    amp = 2.0 * np.abs(X) / len(x)
    return f, amp


def scaled_table_matrix(table_si: ImpedanceTable, scaling_length: float, symmetrize=True):
    t = table_si.symmetrized() if symmetrize else table_si
    return t.scaled_matrix(scaling_length)


def steady_state_from_table(table_si: ImpedanceTable, platform: Platform, omega=None, *,
                            symmetrize: bool = True):
    """Steady-state amplitudes (m) per DOF at rotor speeds ``omega`` [rad/s].

    Returns ``(omega, dofs, amplitudes (len(omega), n), omega_data, amplitudes_at_data)``;
    ``omega`` defaults to 2000 points over the table's range.
    """
    dofs, K = scaled_table_matrix(table_si, platform.L, symmetrize)
    om = table_si.frequency
    if omega is None:
        omega = np.linspace(max(om.min(), 1e-6), om.max(), 2000)
    omega = np.asarray(omega, dtype=float)
    amp = steady_amplitudes(table_interpolant(om, K), platform, omega, dofs)
    amp_data = steady_amplitudes(lambda w: K, platform, om, dofs)
    return omega, dofs, amp, om, amp_data


def steady_state_from_model(model: SoilModel, platform: Platform, omega) -> np.ndarray:
    """Steady-state unbalance response with the fitted model's ``K(i Omega)``.

    Parameters
    ----------
    model : SoilModel
    platform : Platform
    omega : array_like, shape (m,)
        Rotor speeds [rad/s].

    Returns
    -------
    ndarray, shape (m, n)
        Amplitudes ``|q^|`` [m] of ``(K(i Omega) - Omega^2 J) q^ = F^(Omega)``.
    """
    return steady_amplitudes(model.frequency_response, platform, np.asarray(omega, float),
                             model.dofs)


def envelope(t, q, omega_r, window: float = 0.5):
    """Maximum of ``|q|`` in consecutive windows of ``window`` seconds.

    Returns ``(t_mid, omega_mid, env)``; ``q`` may be (nt,) or (nt, n).
    """
    t = np.asarray(t, dtype=float)
    q = np.abs(np.asarray(q, dtype=float))
    dt = float(np.median(np.diff(t)))
    m = max(1, int(round(window / dt)))
    nwin = len(t) // m
    if nwin == 0:
        return t[:1], np.asarray(omega_r)[:1], q[:1]
    qs = q[:nwin * m].reshape((nwin, m) + q.shape[1:])
    env = qs.max(axis=1)
    tm = t[:nwin * m].reshape(nwin, m).mean(axis=1)
    om = np.asarray(omega_r)[:nwin * m].reshape(nwin, m).mean(axis=1)
    return tm, om, env


def plot_response_check(table_si: ImpedanceTable, model: SoilModel, platform: Platform,
                        path, title: str = "response check", check: dict | None = None
                        ) -> None:
    """Figure of :func:`response_check`: per DOF the steady-state unbalance amplitude [m]
    over the rotor speed [rad/s], straight from the table (line, the table's frequencies
    as dots) and from the model (dashed), on the grid refined at both curves' peaks,
    which are marked; ``check`` the response check if already computed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    check = check if check is not None else response_check(table_si, model, platform)
    omega, dofs, _, om_d, amp_d = steady_state_from_table(table_si, platform)
    extra = [v for c in check.values() for v in (c["omega_table"], c["omega_model"])]
    omega = np.unique(np.concatenate([omega, extra]))
    _, _, amp_t, _, _ = steady_state_from_table(table_si, platform, omega)
    amp_m = steady_state_from_model(model, platform, omega)
    ncol = min(len(dofs), 3)
    nrow = -(-len(dofs) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False)
    for i, (ax, d) in enumerate(zip(axes.ravel(), dofs)):
        ax.plot(omega, amp_t[:, i], color="k", lw=1.2, label="from the table")
        ax.plot(om_d, amp_d[:, i], "k.", ms=4)
        ax.plot(omega, amp_m[:, i], "--", color="tab:red", lw=1.2, label="from the model")
        c = check.get(d)
        if c:
            ax.plot([c["omega_table"]], [c["peak_table"]], "ko", mfc="none", ms=7)
            ax.plot([c["omega_model"]], [c["peak_model"]], "o", color="tab:red", mfc="none",
                    ms=7)
            ax.set_title(f"{d}: peaks {c['peak_deviation']:+.2%}")
        ax.set_xlabel("rotor speed [rad/s]")
        ax.set_ylabel(f"amplitude of {d} [m]")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(title, fontsize=9 if len(title) > 90 else None)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def response_check(table_si: ImpedanceTable, model: SoilModel, platform: Platform,
                   operating_speed: float | None = None) -> dict:
    """The steady-state unbalance response from the table and from the model, compared
    (:func:`soil_fmu.response.response_check`, peaks refined, per group of DOFs that
    neither the soil nor the platform's inertia couples, the table selectively scaled and
    symmetrized as the fit is).

    Returns
    -------
    dict
        DOF -> ``{"peak_table", "peak_model"}`` [m], ``"omega_table", "omega_model"``
        [rad/s], ``"peak_deviation"`` (model / table - 1), ``"curve_deviation"``,
        ``"band"`` and, with ``operating_speed``, ``"operating"``.
    """
    from soil_fmu.response import response_check as check

    from .modal import decoupled_groups

    dofs, K = scaled_table_matrix(table_si, platform.L)
    out = {}
    for group in decoupled_groups(model):
        bd = [d for d in group if d in dofs]
        idx = [dofs.index(d) for d in bd]
        out.update(check(table_si.frequency, K[:, idx][:, :, idx], model.submodel(bd), bd,
                         platform, operating_speed))
    return out
