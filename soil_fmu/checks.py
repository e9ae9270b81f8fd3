"""Physical plausibility checks of an impedance table (any source, any units).

* **dissipation**: the soil takes energy, ``Im K >= 0`` for zz and the dissipation matrix
  ``(K - K^H) / 2i`` of the horizontal-rocking block positive semidefinite for
  ``Omega > 0`` (tolerance ``tol`` relative to the block's largest ``|K|``);
* **static limit**: at the lowest frequency the real parts of zz, hh, rr are positive
  and the real 2x2 block is positive definite (a stable foundation); the ratio
  ``Im/Re`` there is reported (about twice the hysteretic damping for BEM data);
* **smoothness**: a jump between neighbouring frequencies larger than ``jump_factor``
  times the median jump of that component is a warning (digitizing errors, solver
  artefacts, a resonance undersampled by the grid).

The result lists errors (physically impossible data) and warnings (suspicious data).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .tables import ImpedanceTable


@dataclass
class CheckReport:
    source: str
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    info: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors

    def lines(self) -> list[str]:
        out = [f"checks of {self.source}: " + ("ok" if self.ok else "FAILED")]
        out += [f"  error: {m}" for m in self.errors]
        out += [f"  warning: {m}" for m in self.warnings]
        out += [f"  info: {m}" for m in self.info]
        return out


#: a dimensionless table's values K / (Es d^n) above this are those of an SI table (the
#: built-in dimensionless tables reach 1e4; an SI pile group's stiffness 1e7-1e11 N/m)
DIMENSIONLESS_LIMIT = 1e6
#: a dimensionless frequency a0 = Omega d / cs above this is a frequency in rad/s or Hz
A0_LIMIT = 20.0


def _units(rep: CheckReport, table, values) -> None:
    """Refuse a dimensionless table whose values or frequencies are those of an SI
    table (a0 tables are converted with Es, d, cs: N/m values there become 1e16 N/m)."""
    if not table.dimensionless:
        return
    big = float(np.max(np.abs(values))) if np.size(values) else 0.0
    if big > DIMENSIONLESS_LIMIT:
        rep.errors.append(
            f"the table is dimensionless (an a0 column) but its values reach {big:.3g}: a "
            f"dimensionless K / (Es d^n) of a foundation is of order 1-1e4, so these look "
            f"like SI values (N/m, N m/rad): check the units; give the frequency column as "
            f"omega [rad/s] with SI values, or divide the values by Es d^n")
    top = float(np.max(table.frequency)) if len(table.frequency) else 0.0
    if top > A0_LIMIT:
        rep.errors.append(
            f"the table is dimensionless but its a0 = Omega d / cs reaches {top:.4g}: a pile "
            f"group's tables stop near a0 = 1-2, so the column looks like rad/s or Hz: check "
            f"the units; name it omega [rad/s] (SI values) or convert it to a0")


def check_table(table: ImpedanceTable, *, tol: float = 1e-3, jump_factor: float = 12.0,
                max_warnings: int = 8) -> CheckReport:
    """Dissipation, static-limit and smoothness checks (see module docstring).

    Parameters
    ----------
    table : ImpedanceTable
    tol : float
        Relative tolerance of the dissipation check.
    jump_factor : float
        A jump between neighbouring frequencies this many times the typical one is
        reported.
    max_warnings : int

    Returns
    -------
    CheckReport
        ``errors`` (energy generation, negative static stiffness) and ``warnings``.
    """
    rep = CheckReport(table.source)
    f = table.frequency
    unit = "a0" if table.dimensionless else "rad/s"
    c = table.components
    _units(rep, table, np.array([v for v in c.values()]))
    pos = f > 0
    # --- dissipation
    if "zz" in c:
        scale = np.abs(c["zz"]).max()
        bad = pos & (c["zz"].imag < -tol * scale)
        if np.any(bad):
            j = int(np.argmin(np.where(bad, c["zz"].imag, np.inf)))
            rep.errors.append(
                f"zz: Im K < 0 (energy generation) at {int(bad.sum())} frequencies, worst "
                f"{c['zz'][j].imag:.4g} at {unit} = {f[j]:.4g}")
    if "hh" in c and "rr" in c:
        K = np.zeros((len(f), 2, 2), complex)
        K[:, 0, 0], K[:, 1, 1] = c["hh"], c["rr"]
        K[:, 0, 1], K[:, 1, 0] = c["rh"], c["hr"]
        # dimensionless entries carry different powers of d: compare in a balanced scaling
        s = np.sqrt(np.abs(K[:, 0, 0]).max() / np.abs(K[:, 1, 1]).max())
        Kb = K.copy()
        Kb[:, 1, 1] *= s * s
        Kb[:, 0, 1] *= s
        Kb[:, 1, 0] *= s
        G = (Kb - np.conj(np.swapaxes(Kb, 1, 2))) / 2j
        lam = np.linalg.eigvalsh(G)[:, 0]
        scale = np.abs(Kb).max()
        bad = pos & (lam < -tol * scale)
        if np.any(bad):
            j = int(np.argmin(np.where(bad, lam, np.inf)))
            rep.errors.append(
                f"horizontal-rocking block: dissipation matrix (K - K^H)/2i not positive "
                f"semidefinite at {int(bad.sum())} frequencies, worst at {unit} = {f[j]:.4g} "
                f"(min eigenvalue {lam[j] / scale:.3e} of max|K|)")
    elif "hh" in c:
        bad = pos & (c["hh"].imag < -tol * np.abs(c["hh"]).max())
        if np.any(bad):
            rep.errors.append(f"hh: Im K < 0 at {int(bad.sum())} frequencies")
    # --- static limit
    j0 = int(np.argmin(f))
    for name in ("zz", "hh", "rr"):
        if name in c:
            v = c[name][j0]
            if v.real <= 0:
                rep.errors.append(
                    f"{name}: static limit Re K = {v.real:.4g} at {unit} = {f[j0]:.4g} is not "
                    "positive (an unsupported foundation)")
            else:
                rep.info.append(f"{name}: lowest-frequency Im/Re = {v.imag / v.real:.3f} "
                                f"at {unit} = {f[j0]:.4g}")
    if "hh" in c and "rr" in c:
        K0 = np.array([[c["hh"][j0].real, c["rh"][j0].real],
                       [c["hr"][j0].real, c["rr"][j0].real]])
        if np.linalg.det(0.5 * (K0 + K0.T)) <= 0 and K0[0, 0] > 0:
            rep.errors.append("horizontal-rocking block: static real part not positive definite "
                              f"(det {np.linalg.det(K0):.4g}) at {unit} = {f[j0]:.4g}")
    _jumps(rep, [(k, c[k]) for k in ("zz", "hh", "hr", "rh", "rr") if k in c], f, unit,
           jump_factor, max_warnings)
    if "hr" in c and "rh" in c and not np.array_equal(c["hr"], c["rh"]):
        rel = np.abs(c["hr"] - c["rh"]) / np.maximum(np.abs(0.5 * (c["hr"] + c["rh"])), 1e-300)
        rep.info.append(f"hr and rh differ: median {np.median(rel) * 100:.1f} %, max "
                        f"{rel.max() * 100:.1f} % (a reciprocal soil has hr = rh; the fit "
                        "symmetrizes by default)")
    return rep


def _jumps(rep: CheckReport, series, f, unit: str, jump_factor: float,
           max_warnings: int) -> None:
    """Warn of a jump between neighbouring frequencies larger than ``jump_factor`` times
    the median one, per ``(name, values)`` of ``series`` (5 rows or more)."""
    if len(f) < 5:
        return
    nwarn = 0
    for name, v in series:
        d = np.abs(np.diff(v))
        med = np.median(d)
        if med <= 0:
            continue
        for j in np.flatnonzero(d > jump_factor * med):
            if nwarn < max_warnings:
                rep.warnings.append(
                    f"{name}: jump of {d[j]:.4g} between {unit} = {f[j]:.4g} and "
                    f"{f[j + 1]:.4g} ({d[j] / med:.0f} times the median step)")
            nwarn += 1
    if nwarn > max_warnings:
        rep.warnings.append(f"... {nwarn - max_warnings} more jumps")


def check_matrix_table(table, *, tol: float = 1e-3, jump_factor: float = 12.0,
                       max_warnings: int = 8) -> CheckReport:
    """The checks of :func:`check_table` for a six-DOF table, block by block.

    Each block of :meth:`~soil_fmu.matrix_table.MatrixTable.blocks` (balanced by
    ``D = diag(max|K_ii|^-1/2)``, so that entries of different units compare) must have a
    positive semidefinite dissipation matrix ``(K - K^H) / 2i`` for ``Omega > 0`` and a
    positive definite static real part at the lowest frequency; the lowest-frequency
    ``Im/Re`` of each diagonal entry, a non-reciprocal coupling (``K_ij != K_ji``) and jumps
    between neighbouring frequencies are reported.

    Parameters
    ----------
    table : soil_fmu.matrix_table.MatrixTable
    tol, jump_factor, max_warnings
        As for :func:`check_table`.

    Returns
    -------
    CheckReport
    """
    rep = CheckReport(table.source)
    f = table.frequency
    unit = "a0" if table.dimensionless else "rad/s"
    _units(rep, table, table.K)
    pos = f > 0
    j0 = int(np.argmin(f))
    dofs = list(table.dofs)
    for block in table.blocks():
        ix = [dofs.index(d) for d in block]
        K = table.K[:, ix][:, :, ix]
        name = "{" + ", ".join(block) + "}"
        d = 1.0 / np.sqrt(np.maximum(np.abs(np.einsum("kii->ki", K)).max(axis=0), 1e-300))
        Kb = K * d[None, :, None] * d[None, None, :]
        G = (Kb - np.conj(np.swapaxes(Kb, 1, 2))) / 2j
        lam = np.linalg.eigvalsh(G)[:, 0]
        scale = np.abs(Kb).max()
        bad = pos & (lam < -tol * scale)
        if np.any(bad):
            j = int(np.argmin(np.where(bad, lam, np.inf)))
            rep.errors.append(
                f"block {name}: dissipation matrix (K - K^H)/2i not positive semidefinite "
                f"(energy generation) at {int(bad.sum())} frequencies, worst at {unit} = "
                f"{f[j]:.4g} (min eigenvalue {lam[j] / scale:.3e} of max|K|)")
        K0 = Kb[j0].real
        if np.linalg.eigvalsh(0.5 * (K0 + K0.T))[0] <= 0:
            rep.errors.append(f"block {name}: static real part not positive definite at "
                              f"{unit} = {f[j0]:.4g} (an unsupported foundation)")
        for a, dof in enumerate(block):
            v = K[j0, a, a]
            if v.real > 0:
                rep.info.append(f"{dof}_{dof}: lowest-frequency Im/Re = {v.imag / v.real:.3f} "
                                f"at {unit} = {f[j0]:.4g}")
        for a in range(len(block)):
            for b in range(a + 1, len(block)):
                kab, kba = K[:, a, b], K[:, b, a]
                rel = np.abs(kab - kba) / np.maximum(np.abs(0.5 * (kab + kba)), 1e-300)
                if rel.max() > 1e-9:
                    rep.info.append(
                        f"{block[a]}_{block[b]} and {block[b]}_{block[a]} differ: median "
                        f"{np.median(rel) * 100:.1f} %, max {rel.max() * 100:.1f} % (a "
                        "reciprocal soil has a symmetric K; the fit symmetrizes)")
    _jumps(rep, [(f"{r}_{c}", table.K[:, i, k]) for i, r in enumerate(dofs)
                 for k, c in enumerate(dofs) if table.given[i, k]], f, unit, jump_factor,
           max_warnings)
    return rep
