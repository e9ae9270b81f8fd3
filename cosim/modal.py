"""Modal tables of the coupled platform-soil system, like the paper's Tables 1-4.

For each decoupled block (vertical; horizontal-rocking) the pencil of the paper's
descriptor form ``E z' = Abar z + f`` (:func:`cosim.coupled.paper_descriptor`) gives the
eigenvalues ``lambda_j = alpha_j + i beta_j`` [1/s], ``|lambda_j|``, the damping ratio
``nu_j = -alpha_j / |lambda_j|`` (eq. 16), and the left eigenvectors ``y_j``
(``y_j^H Abar = lambda_j y_j^H E``), whose components measure the modal content
``y_j^T f`` of the excitation (eq. 13, 18).  The *significant* components are those with
``|y_jk| >= 10 %`` of the largest, listed in decreasing order as 1-based state indices
(state order: vertical ``[w, v_z, z_1..z_M]``, horizontal-rocking
``[v_x, omega_y L, u, phiL, z_1..z_2M]``).  Eigenvalues shifted by a deflation of the
coupled system are marked (the paper's asterisk).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from soil_fmu.deflation import deflate
from soil_fmu.model import SoilModel
from ssi_kernel.constants import DOF6_ORDER, DOF_ORDER
from ssi_kernel.platform import Platform

from .coupled import paper_descriptor


@dataclass
class ModalRow:
    index: int  # 1-based, after sorting by |lambda|
    eigenvalue: complex
    significant: list[int]
    deflated: bool = False
    original: complex | None = None
    repeated: bool = False  # another eigenvalue within REPEATED of this one

    @property
    def alpha(self) -> float:
        return float(self.eigenvalue.real)

    @property
    def beta(self) -> float:
        return float(self.eigenvalue.imag)

    @property
    def abs_lambda(self) -> float:
        return float(abs(self.eigenvalue))

    @property
    def nu(self) -> float:
        return -self.alpha / self.abs_lambda if self.abs_lambda > 0 else float("nan")

    @property
    def flag(self) -> str:
        """A warning for the table: unstable, or lightly damped (nu < 1 %)."""
        if self.alpha >= 0:
            return "UNSTABLE"
        if self.repeated:
            return ("repeated eigenvalue (nearly defective: its eigenvectors nearly "
                    "coincide, y_j is ill-determined)")
        return "lightly damped (nu < 1 %)" if self.nu < 0.01 else ""


@dataclass
class ModalTable:
    dofs: list[str]
    rows: list[ModalRow]
    labels: list[str]
    soil_deflated: list = field(default_factory=list)
    speed: float | None = None  # the rotor speed [rad/s] of the gyroscopic terms, if any

    @property
    def name(self) -> str:
        names = {("w",): "vertical", ("u", "phiL"): "horizontal-rocking",
                 ("uz",): "vertical", ("ux", "ryL"): "x sway - rocking about y",
                 ("uy", "rxL"): "y sway - rocking about x", ("rzL",): "torsion"}
        return names.get(tuple(self.dofs), "coupled " + "-".join(self.dofs))

    def stable(self) -> bool:
        return all(r.alpha < 0 for r in self.rows)

    def rows_in_band(self, lo: float, hi: float) -> list[ModalRow]:
        """Rows with ``lo <= beta <= hi`` (upper members of pairs and real ones excluded)."""
        return [r for r in self.rows if lo <= r.beta <= hi]

    # ------------------------------------------------------------------ output
    def markdown(self) -> str:
        """Rows grouped in conjugate pairs, like the paper (``j, j+1``, ``+-beta``)."""
        lines = [f"**{self.name}** (states: {', '.join(self.labels[:2 * len(self.dofs)])}, "
                 f"z1..z{len(self.labels) - 2 * len(self.dofs)})", "",
                 "significant y_j: the 1-based indices of the states whose components of the "
                 "left eigenvector y_j are at least 10 % of its largest, in decreasing order "
                 "(the states through which a force excites mode j, eq. 13).", "",
                 "| j | alpha_j = Re | beta_j = Im | abs(lambda_j) | nu_j | significant y_j | "
                 "note |",
                 "|---|---:|---:|---:|---:|---|---|"]
        i = 0
        rows = self.rows
        while i < len(rows):
            r = rows[i]
            star = "*" if r.deflated else ""
            sig = "; ".join(str(k) for k in r.significant)
            if r.beta != 0 and i + 1 < len(rows) and abs(rows[i + 1].eigenvalue - np.conj(
                    r.eigenvalue)) <= 1e-9 * max(1.0, r.abs_lambda):
                lines.append(f"| {r.index}, {rows[i + 1].index} | {star}{r.alpha:.7f} | "
                             f"±{abs(r.beta):.7f} | {r.abs_lambda:.7f} | {r.nu:.4f} | {sig} | "
                             f"{r.flag} |")
                i += 2
            else:
                lines.append(f"| {r.index} | {star}{r.alpha:.7f} | {r.beta:.7f} | "
                             f"{r.abs_lambda:.7f} | {r.nu:.4f} | {sig} | {r.flag} |")
                i += 1
        notes = [r for r in self.rows if r.deflated]
        if notes:
            lines.append("")
            lines.append("\\* shifted by deflation of the coupled system; original: " + ", ".join(
                f"{r.original.real:.5g}{r.original.imag:+.5g}i" for r in notes))
        if self.soil_deflated:
            lines.append("")
            lines.append("soil-model poles moved by deflation when fitting: " + ", ".join(
                f"{complex(o).real:.5g}{complex(o).imag:+.5g}i" for o, _ in self.soil_deflated))
        return "\n".join(lines)


#: eigenvalues closer than this (relative) count as repeated: a defective or nearly
#: defective pencil, whose eigenvectors (and the table's y_j) are ill-determined
REPEATED = 1e-5


def modal_table(model: SoilModel, platform: Platform, deflate_coupled: bool = False,
                threshold: float = 0.1, omega: float | None = None) -> ModalTable:
    """Modal table of one decoupled block of the coupled system.

    Parameters
    ----------
    model : SoilModel
        One decoupled block (its DOFs coupled with no others, soil and inertia alike).
    platform : Platform
    deflate_coupled : bool
        Shift unstable coupled eigenvalues (marked, the paper's asterisk).
    threshold : float
        Relative size of the significant left-eigenvector components.
    omega : float, optional
        Rotor speed [rad/s] of a six-DOF platform's gyroscopic terms (``J_p > 0``).

    Returns
    -------
    ModalTable
    """
    E, Ab, _, labels = paper_descriptor(model, platform, omega)
    lam, vl, vr = linalg.eig(Ab, E, left=True, right=True)
    original = lam.copy()
    shifted = np.zeros(len(lam), bool)
    if deflate_coupled and np.any(lam.real >= 0):
        # deflate E^-1 Abar: eigenvectors (hence y_j) are kept, eigenvalues mirrored
        res = deflate(np.linalg.solve(E, Ab))
        for o, s in zip(res.original, res.shifted):
            k = int(np.argmin(np.abs(lam - o)))
            lam[k] = s
            shifted[k] = True
    order = sorted(range(len(lam)), key=lambda k: (round(abs(lam[k]), 9), -lam[k].imag))
    gap = np.abs(lam[:, None] - lam[None, :]) + np.diag(np.full(len(lam), np.inf))
    repeated = gap.min(axis=1, initial=np.inf) <= REPEATED * np.maximum(np.abs(lam), 1e-300)
    rows = []
    for i, k in enumerate(order, start=1):
        y = np.abs(vl[:, k])
        big = y.max()
        sig = [int(j) + 1 for j in np.argsort(-y) if y[j] >= threshold * big]
        rows.append(ModalRow(i, complex(lam[k]), sig, bool(shifted[k]),
                             complex(original[k]) if shifted[k] else None,
                             bool(repeated[k])))
    gyro = getattr(platform, "gyroscopic_inertia", 0.0) > 0
    return ModalTable(list(model.dofs), rows, labels, speed=omega if gyro else None)


def modal_tables(model: SoilModel, platform: Platform, deflate_coupled: bool = False,
                 omega: float | None = None):
    """One table per decoupled block of the model (its ``blocks``: vertical and
    horizontal-rocking for the fits here, one coupled block for a general soil whose w is
    coupled with u and phiL, as the simulator takes it; six DOFs: the groups that neither
    the soil, nor the platform's mass, nor its gyroscopic terms at ``omega`` couple)."""
    tables = []
    blocks_meta = (model.metadata or {}).get("blocks", [])
    groups = decoupled_groups(model, platform, omega)
    for dofs in groups:
        sub = model.submodel(dofs)
        t = modal_table(sub, platform, deflate_coupled, omega=omega)
        for bm in blocks_meta:
            if bm.get("dofs") == dofs:
                t.soil_deflated = [(complex(*d["original"]) if isinstance(d["original"], list)
                                    else complex(d["original"]), None)
                                   for d in bm.get("deflated_eigenvalues", [])]
        tables.append(t)
    return tables


def decoupled_groups(model: SoilModel, platform=None, omega: float | None = None
                     ) -> list[list[str]]:
    """The DOF groups of the model's blocks; the platform's inertia couples u and phiL, so
    those stay in one group whatever the soil.  Six DOFs: the soil's blocks joined
    wherever the platform's mass matrix (the paper's by default) or its gyroscopic matrix
    at ``omega`` couples two DOFs, each group in the family's order."""
    if model.dofs[0] in DOF6_ORDER:
        return _six_dof_groups(model, platform, omega)
    groups = [list(b["dofs"]) for b in model.blocks]
    merged = []
    for g in groups:
        for m in merged:
            if ({"u", "phiL"} & set(g)) and ({"u", "phiL"} & set(m)):
                m.extend(g)
                break
        else:
            merged.append(list(g))
    return [[d for d in DOF_ORDER if d in m] for m in merged]


def _six_dof_groups(model: SoilModel, platform, omega) -> list[list[str]]:
    from ssi_kernel.rigid_platform import RigidPlatform

    from .coupled import gyroscopic_matrix

    if platform is None:
        platform = RigidPlatform.paper().scaled(model.scaling_length)
    dofs = list(model.dofs)
    link = np.abs(platform.mass_matrix(dofs)) > 0
    link |= np.abs(gyroscopic_matrix(model, platform, omega)) > 0
    for b in model.blocks:
        ix = [dofs.index(d) for d in b["dofs"]]
        link[np.ix_(ix, ix)] = True
    label = list(range(len(dofs)))  # connected components of the coupling graph

    def root(i):
        while label[i] != i:
            i = label[i]
        return i
    for i, j in zip(*np.nonzero(link)):
        label[root(int(i))] = root(int(j))
    groups: dict[int, list[str]] = {}
    for i, d in enumerate(dofs):
        groups.setdefault(root(i), []).append(d)
    return sorted(groups.values(), key=lambda g: DOF6_ORDER.index(g[0]))


def write_tables_csv(tables: list[ModalTable], path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["block", "j", "alpha", "beta", "abs_lambda", "nu", "significant",
                    "deflated", "note"])
        for t in tables:
            for r in t.rows:
                w.writerow([t.name, r.index, f"{r.alpha:.10g}", f"{r.beta:.10g}",
                            f"{r.abs_lambda:.10g}", f"{r.nu:.6g}",
                            ";".join(str(k) for k in r.significant),
                            "yes" if r.deflated else "", r.flag])
