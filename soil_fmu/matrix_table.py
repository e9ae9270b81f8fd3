"""Six-DOF impedance tables: any set of the rigid foundation's six DOFs, in blocks.

DOFs of the rigid cap at the base point B (the cap centre at the soil surface), axes
right-handed with z up::

    ux, uy, uz   translations along x, y, z          [m]
    rx, ry, rz   rotations about the x, y, z axes    [rad]

Forces ``f_ux, f_uy, f_uz`` [N] and moments ``f_rx, f_ry, f_rz`` [N m] about B.  The
impedance ``K(i Omega)`` (time factor ``exp(i Omega t)``, ``Im K > 0`` dissipates) maps a
unit motion of DOF ``col`` to the force or moment of DOF ``row``: ``f = K q``.

CSV contract (``docs/contracts.md``): a frequency column ``a0`` or ``omega`` and pairs
``<row>_<col>_re, <row>_<col>_im``.  With ``a0`` the values are ``K / (Es d^n)`` with
``n = 1 + [row is a rotation] + [col is a rotation]`` (1: force per translation, 2: force
per rotation or moment per translation, 3: moment per rotation); with ``omega`` they are
SI: N/m, N/rad, N m/m, N m/rad.  The planar columns of the paper keep their meaning::

    zz = uz_uz,  hh = ux_ux,  hr = ry_ux,  rh = ux_ry,  rr = ry_ry.

The entries given must form blocks: the DOFs that any given off-diagonal entry couples
form one block, and a block needs all its entries (a missing ``<col>_<row>`` of a given
``<row>_<col>`` is taken equal to it: a reciprocal soil has a symmetric K).  A doubly
symmetric group (symmetric about the x-z and the y-z planes) may give the entries of the
x-z plane and torsion only, with ``symmetry="xz-yz"``::

    uy_uy = ux_ux,  rx_rx = ry_ry,  rx_uy = -ry_ux,  uy_rx = -ux_ry

(the mirror image of a motion in the x-z plane, turned by 90 degrees about z: ``uy``
takes the role of ``ux`` and ``-rx`` that of ``ry``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .tables import (
    FREQUENCY_COLUMNS,
    ImpedanceTable,
    TableError,
    _require_conversion,
    _where,
    check_frequencies,
    check_static_row,
    parse_rows,
    read_text,
    split_csv,
    write_csv,
)

DOFS = ("ux", "uy", "uz", "rx", "ry", "rz")
ROTATIONS = frozenset(("rx", "ry", "rz"))
#: the planar columns as six-DOF entries (row = force or moment, col = unit motion)
PLANAR_ENTRIES = {"zz": ("uz", "uz"), "hh": ("ux", "ux"), "hr": ("ry", "ux"),
                  "rh": ("ux", "ry"), "rr": ("ry", "ry")}
#: the planar model's DOF of each six-DOF DOF (phiL is the scaled rotation phi L)
PLANAR_DOF = {"uz": "w", "ux": "u", "ry": "phiL"}
SYMMETRIES = ("none", "xz-yz")
#: xz-yz completion: target entry <- (sign, source entry)
_XZ_YZ = {("uy", "uy"): (1.0, ("ux", "ux")), ("rx", "rx"): (1.0, ("ry", "ry")),
          ("rx", "uy"): (-1.0, ("ry", "ux")), ("uy", "rx"): (-1.0, ("ux", "ry"))}
#: units of K in SI, by (row is a rotation, col is a rotation)
UNITS = {(False, False): "N/m", (False, True): "N/rad", (True, False): "N m/m",
         (True, True): "N m/rad"}


def model_dof(dof: str) -> str:
    """The six-DOF model's name of a table DOF: a rotation scaled by L (``rx`` ->
    ``rxL``), a translation as it is."""
    return dof + "L" if dof in ROTATIONS else dof


def exponent(row: str, col: str) -> int:
    """Exponent ``n`` of ``K = (k + i d) Es d^n`` for the entry ``row_col``."""
    return 1 + (row in ROTATIONS) + (col in ROTATIONS)


def unit(row: str, col: str) -> str:
    """SI unit of the entry ``row_col`` (N/m, N/rad, N m/m or N m/rad)."""
    return UNITS[(row in ROTATIONS, col in ROTATIONS)]


def _entry_name(row: str, col: str) -> str:
    return f"{row}_{col}"


@dataclass
class MatrixTable:
    """Impedance matrix of a set of the six rigid-foundation DOFs against frequency.

    Attributes
    ----------
    frequency : (nf,) float array
        ``a0`` [-] or ``omega`` [rad/s], as ``frequency_name`` says.
    frequency_name : str
        ``"a0"`` (values ``K / (Es d^n)``) or ``"omega"`` (SI values).
    dofs : tuple of str
        The DOFs the table describes, in the order of :data:`DOFS`.
    K : (nf, n, n) complex array
        ``K[k, i, j]``: force or moment of ``dofs[i]`` per unit motion of ``dofs[j]``.
    given : (n, n) bool array
        Entries the table holds (given, reciprocal or completed by symmetry); the others
        are zero because the blocks do not couple them.
    comments : list of str
        Header comment lines, the provenance.
    source : str
        Where the table came from, for messages.
    """

    frequency: np.ndarray
    frequency_name: str
    dofs: tuple[str, ...]
    K: np.ndarray
    given: np.ndarray
    comments: list[str] = field(default_factory=list)
    source: str = "<table>"

    @property
    def dimensionless(self) -> bool:
        return self.frequency_name == "a0"

    def __len__(self) -> int:
        return len(self.frequency)

    def entry(self, row: str, col: str) -> np.ndarray:
        """The (nf,) complex values of entry ``row_col`` (zeros if the blocks do not couple
        them)."""
        for d in (row, col):
            if d not in self.dofs:
                raise TableError(f"{self.source}: the table has no DOF {d!r}; it has "
                                 f"{', '.join(self.dofs)}")
        return self.K[:, self.dofs.index(row), self.dofs.index(col)].copy()

    # ------------------------------------------------------------------ structure
    def blocks(self, rtol: float = 1e-9) -> list[tuple[str, ...]]:
        """Groups of DOFs that the data couple.

        Entries ``i != j`` with ``|K_ij| <= rtol sqrt(|K_ii| |K_jj|)`` at every frequency
        are zero (by symmetry of the group); the blocks are the connected sets of the
        others, each in the order of :data:`DOFS` and ordered by their first DOF.
        """
        n = len(self.dofs)
        diag = np.abs(np.einsum("kii->ki", self.K))
        scale = np.sqrt(diag[:, :, None] * diag[:, None, :])
        coupled = np.any(np.abs(self.K) > rtol * scale, axis=0)
        coupled = coupled | coupled.T
        seen, out = set(), []
        for i in range(n):
            if i in seen:
                continue
            stack, comp = [i], set()
            while stack:
                k = stack.pop()
                if k in comp:
                    continue
                comp.add(k)
                stack.extend(j for j in range(n) if coupled[k, j] and j not in comp)
            seen |= comp
            out.append(tuple(self.dofs[k] for k in sorted(comp)))
        return out

    # ------------------------------------------------------------------ conversion
    def to_si(self, es: float | None = None, diameter: float | None = None,
              cs: float | None = None, hysteretic_damping: float = 0.0) -> MatrixTable:
        """SI table: ``omega = a0 cs / d`` and ``K = k Es* d^n`` (:func:`exponent`), ``Es* =
        Es (1 + i zeta)``, ``zeta = hysteretic_damping``; an SI table is returned as a copy
        (times ``1 + i zeta``)."""
        if not (math.isfinite(hysteretic_damping) and 0.0 <= hysteretic_damping < 1.0):
            raise TableError(f"hysteretic damping zeta = {hysteretic_damping!r} must be in "
                             "[0, 1) (Es* = Es (1 + i zeta); typical soils 0.02-0.10)")
        factor = 1.0 + 1j * hysteretic_damping
        if not self.dimensionless:
            out = self._copy()
            out.K = out.K * factor
            return out
        _require_conversion(self, es, diameter, cs)
        n = np.array([[exponent(r, c) for c in self.dofs] for r in self.dofs])
        K = self.K * es * factor * float(diameter) ** n[None, :, :]
        comments = list(self.comments) + [
            f" converted to SI with Es = {es:g} Pa, d = {diameter:g} m, cs = {cs:g} m/s"
            + (f", hysteretic damping {hysteretic_damping:g}" if hysteretic_damping else "")]
        return MatrixTable(self.frequency * cs / diameter, "omega", self.dofs, K,
                           self.given.copy(), comments, self.source)

    def symmetrized(self) -> MatrixTable:
        """Copy with ``K_ij = K_ji = (K_ij + K_ji) / 2`` (a reciprocal soil's K is
        symmetric)."""
        out = self._copy()
        out.K = 0.5 * (self.K + np.swapaxes(self.K, 1, 2))
        return out

    def scaled_matrix(self, scaling_length: float) -> tuple[list[str], np.ndarray]:
        """Selectively scaled matrices (eq. 10 for every rotation) of an SI table.

        Returns ``(dofs, K)``: the model's DOFs (``ux, uy, uz`` and ``rxL, ryL, rzL`` =
        rotation times L, :data:`ssi_kernel.constants.DOF6_ORDER`) and ``K`` of shape
        ``(nf, n, n)`` in N/m, ``K_s = T K T`` with ``T = diag(1 or 1/L)`` (1/L on the
        rotations): a moment over L per rotation times L.
        """
        if self.dimensionless:
            raise TableError(f"{self.source}: scaled_matrix needs an SI table; call "
                             "to_si(es, d, cs) first")
        if not (math.isfinite(scaling_length) and scaling_length > 0):
            raise TableError(f"scaling length L = {scaling_length!r} m must be positive")
        t = np.array([1.0 / scaling_length if d in ROTATIONS else 1.0 for d in self.dofs])
        return ([model_dof(d) for d in self.dofs],
                self.K * t[None, :, None] * t[None, None, :])

    def _copy(self) -> MatrixTable:
        return MatrixTable(self.frequency.copy(), self.frequency_name, self.dofs,
                           self.K.copy(), self.given.copy(), list(self.comments), self.source)

    def is_planar(self) -> bool:
        """True if the DOFs are among the paper's planar ones (uz, ux, ry)."""
        return set(self.dofs) <= set(PLANAR_DOF)

    def to_planar(self) -> ImpedanceTable:
        """The same data as a planar :class:`~soil_fmu.tables.ImpedanceTable` (zz, hh, hr,
        rh, rr), for a table whose DOFs are among uz, ux, ry."""
        if not self.is_planar():
            extra = [d for d in self.dofs if d not in PLANAR_DOF]
            raise TableError(f"{self.source}: not a planar table (it has {', '.join(extra)}"
                             "); the planar model holds uz, ux and ry only")
        comps = {}
        for name, (r, c) in PLANAR_ENTRIES.items():
            if r in self.dofs and c in self.dofs:
                comps[name] = self.entry(r, c)
        return ImpedanceTable(self.frequency.copy(), self.frequency_name, comps,
                              list(self.comments), self.source)

    # ------------------------------------------------------------------ output
    def to_csv(self, path: str | Path | None = None) -> str:
        """Write the table in the six-DOF CSV contract (every entry of every block, zero
        couplings between blocks left out); returns the text."""
        pairs = [(i, j) for i in range(len(self.dofs)) for j in range(len(self.dofs))
                 if self.given[i, j]]
        return write_csv(self.comments, self.frequency_name, self.frequency,
                         [_entry_name(self.dofs[i], self.dofs[j]) for i, j in pairs],
                         [self.K[:, i, j] for i, j in pairs], path)


def from_planar(table: ImpedanceTable) -> MatrixTable:
    """A planar table (zz, hh, hr, rh, rr) as a :class:`MatrixTable` over uz, ux, ry."""
    entries = {PLANAR_ENTRIES[c]: v for c, v in table.components.items()}
    return _assemble(table.frequency, table.frequency_name, entries, table.comments,
                     table.source, where=table.source)


def completed(table, symmetry: str) -> MatrixTable:
    """``table`` (planar or six-DOF) as a :class:`MatrixTable` completed by ``symmetry``
    (module docstring; ``"none"``: as it is)."""
    if isinstance(table, ImpedanceTable):
        table = from_planar(table)
    n = len(table.dofs)
    entries = {(table.dofs[i], table.dofs[j]): table.K[:, i, j].copy()
               for i in range(n) for j in range(n) if table.given[i, j]}
    comments = list(table.comments) + ([f" completed by symmetry {symmetry}"]
                                       if symmetry != "none" else [])
    return _assemble(table.frequency, table.frequency_name, entries, comments,
                     table.source, where=table.source, symmetry=symmetry)


def _assemble(frequency, frequency_name, entries: dict, comments, source, *, where,
              symmetry: str = "none") -> MatrixTable:
    """Check that ``entries`` {(row, col): values} form blocks, complete them, build K."""
    entries = dict(entries)
    if symmetry not in SYMMETRIES:
        raise TableError(f"{where}: unknown symmetry {symmetry!r}; choose "
                         f"{' or '.join(SYMMETRIES)}")
    if symmetry == "xz-yz":
        for target, (sign, src) in _XZ_YZ.items():
            if src not in entries:
                continue
            implied = sign * entries[src]
            if target in entries:
                given = entries[target]
                scale = max(np.max(np.abs(implied)), np.max(np.abs(given)), 1e-300)
                dev = np.max(np.abs(given - implied)) / scale
                if dev > 1e-6:
                    raise TableError(
                        f"{where}: {_entry_name(*target)} is given and differs from "
                        f"{'-' if sign < 0 else ''}{_entry_name(*src)} by {dev:.2g} of its "
                        "size, but symmetry xz-yz makes them equal; drop the symmetry or "
                        "the entry")
            else:
                entries[target] = implied
    # reciprocity: a missing transpose of a given entry is that entry
    for (r, c), v in list(entries.items()):
        if (c, r) not in entries:
            entries[(c, r)] = v.copy()
    dofs = tuple(d for d in DOFS if any(d in rc for rc in entries))
    n = len(dofs)
    idx = {d: i for i, d in enumerate(dofs)}
    given = np.zeros((n, n), bool)
    for r, c in entries:
        given[idx[r], idx[c]] = True
    # blocks of the given pattern; every entry of a block is needed
    for d in dofs:
        if not given[idx[d], idx[d]]:
            raise TableError(f"{where}: {_entry_name(d, d)}_re/_im missing: DOF {d} appears "
                             "in a coupling entry but has no diagonal entry")
    reach = given.copy()
    for _ in range(n):
        reach = reach | ((reach.astype(int) @ reach.astype(int)) > 0)
    missing = [_entry_name(dofs[i], dofs[j]) for i in range(n) for j in range(n)
               if reach[i, j] and not given[i, j]]
    if missing:
        hint = (" (a doubly symmetric group can say symmetry xz-yz instead)"
                if symmetry == "none" and any("uy" in m or "rx" in m for m in missing) else "")
        raise TableError(
            f"{where}: the entries given couple DOFs into blocks, and a block needs all its "
            f"entries: {', '.join(m + '_re/_im' for m in missing)} missing (give zeros if "
            f"the coupling is negligible){hint}")
    K = np.zeros((len(frequency), n, n), complex)
    for (r, c), v in entries.items():
        K[:, idx[r], idx[c]] = v
    return MatrixTable(np.asarray(frequency, float).copy(), frequency_name, dofs, K, given,
                       list(comments), source)


def _entry_of_column(name: str):
    """(row, col) of a column stem (``ux_ry`` or a planar ``hr``), or None."""
    if name in PLANAR_ENTRIES:
        return PLANAR_ENTRIES[name]
    parts = name.split("_")
    if len(parts) == 2 and parts[0] in DOFS and parts[1] in DOFS:
        return parts[0], parts[1]
    return None


def read_matrix_table(path: str | Path, *, text: str | None = None,
                      symmetry: str = "none") -> MatrixTable:
    """Read and validate a six-DOF impedance table (planar columns accepted too).

    Parameters
    ----------
    path : str or Path
        The CSV file (named in every message).
    text : str, optional
        The file's text, if already read.
    symmetry : {"none", "xz-yz"}
        ``"xz-yz"`` completes a doubly symmetric group's table from its x-z plane
        entries and torsion (module docstring).

    Returns
    -------
    MatrixTable

    Raises
    ------
    TableError
        Naming file, line and column: unknown or repeated columns (an entry named twice,
        e.g. ``zz`` and ``uz_uz``), an entry without its ``_re`` or ``_im`` part, cells
        that are not finite numbers, frequencies negative, repeated or unsorted, an
        imaginary part at zero frequency, a block with an entry missing.
    """
    path = str(path)
    if text is None:
        text = read_text(path)
    comments, header, header_line, rows = split_csv(text)
    if header is None:
        raise TableError(f"{path}: no header row found (expected e.g. "
                         "'omega,ux_ux_re,ux_ux_im,...')")
    freq_cols = [c for c in header if c in FREQUENCY_COLUMNS]
    if len(freq_cols) != 1:
        raise TableError(f"{_where(path, header_line)}: the header needs exactly one "
                         "frequency column, 'a0' (dimensionless) or 'omega' (rad/s); found "
                         f"{freq_cols or 'none'}")
    if len(set(header)) != len(header):
        dup = sorted({c for c in header if header.count(c) > 1})
        raise TableError(f"{_where(path, header_line)}: repeated column(s) {dup}")
    parts: dict[tuple[str, str], dict[str, int]] = {}
    names: dict[tuple[str, str], str] = {}
    for j, col in enumerate(header):
        if col in FREQUENCY_COLUMNS:
            continue
        stem, _, part = col.rpartition("_")
        rc = _entry_of_column(stem) if part in ("re", "im") else None
        if rc is None:
            raise TableError(
                f"{_where(path, header_line, col)}: unknown column; allowed are a0 or omega "
                f"and <row>_<col>_re, <row>_<col>_im for row, col in {', '.join(DOFS)} (or "
                "the planar zz, hh, hr, rh, rr)")
        if rc in names and names[rc] != stem:
            raise TableError(f"{_where(path, header_line, col)}: entry {_entry_name(*rc)} "
                             f"is given twice (as {names[rc]} and as {stem}); keep one")
        names[rc] = stem
        parts.setdefault(rc, {})[part] = j
    for rc, p in parts.items():
        if len(p) != 2:
            miss = names[rc] + ("_im" if "re" in p else "_re")
            raise TableError(f"{_where(path, header_line, miss)}: column missing; entry "
                             f"{_entry_name(*rc)} needs its real and imaginary part")
    if not parts:
        raise TableError(f"{_where(path, header_line)}: no impedance entries in the header")
    if not rows:
        raise TableError(f"{path}: the table has a header but no data rows")
    data = parse_rows(path, header, rows)
    fname = freq_cols[0]
    freq = data[:, header.index(fname)]
    lines = [ln for ln, _ in rows]
    check_frequencies(path, freq, lines, fname)
    entries = {rc: data[:, p["re"]] + 1j * data[:, p["im"]] for rc, p in parts.items()}
    check_static_row(path, freq, lines[0], {names[rc]: v for rc, v in entries.items()})
    return _assemble(freq, fname, entries, comments, path, where=_where(path, header_line),
                     symmetry=symmetry)


def read_impedance(path: str | Path, *, text: str | None = None, symmetry: str = "none"):
    """Read a table in either naming: the planar columns only (and no symmetry) give the
    planar :class:`~soil_fmu.tables.ImpedanceTable` of :func:`~soil_fmu.tables.read_table`
    as before; a table with six-DOF columns (or ``symmetry="xz-yz"``) a
    :class:`MatrixTable`."""
    from .tables import COMPONENTS, read_table

    path = str(path)
    if text is None:
        text = read_text(path)
    header = next((ln for ln in text.removeprefix("\ufeff").splitlines()
                   if ln.strip() and not ln.strip().startswith("#")), "")
    stems = {c.strip().rpartition("_")[0] for c in header.split(",")
             if c.strip() not in FREQUENCY_COLUMNS}
    if symmetry == "none" and stems <= set(COMPONENTS):
        return read_table(path, text=text)
    return read_matrix_table(path, text=text, symmetry=symmetry)
