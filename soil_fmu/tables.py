"""Impedance tables: the CSV contract, its validation, SI conversion and selective scaling.

CSV contract (``docs/contracts.md``)
----------------------------------
Lines starting with ``#`` are comments (kept as provenance).  The first other line is
the header, then one row per frequency.  The frequency column is either

* ``a0``    dimensionless frequency ``a0 = Omega d / cs``; values are ``K / (Es d^n)``
            with ``n = 1`` for zz and hh, 2 for hr and rh, 3 for rr (eq. 8), or
* ``omega`` circular frequency in rad/s; values in SI: N/m (zz, hh), N (hr, rh), N m (rr).

Components are given as pairs ``<c>_re, <c>_im`` for ``c`` in zz, hh, hr, rh, rr.
Time factor ``exp(i Omega t)``: ``Im K > 0`` is dissipation.

Index convention of the coupling terms (that of the BEM tables shipped here):
``hr`` is the rocking moment M_y per unit horizontal displacement u, ``rh`` the
horizontal force per unit rotation phi about y.  In matrix form acting on ``[u, phi]``::

    [f_u ]   [K_hh  K_rh] [u  ]
    [M_y ] = [K_hr  K_rr] [phi]

A table with ``hr`` but no ``rh`` means ``rh = hr`` (and vice versa).

Selective scaling (eq. 10) with length L: DOFs ``w, u, phiL = phi L`` (all m), forces
``f_w, f_u, f_phiL = M_y / L`` (all N); the scaled matrix entries are all in N/m::

    K_uu = K_hh,  K_u,phiL = K_rh / L,  K_phiL,u = K_hr / L,  K_phiL,phiL = K_rr / L^2.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ssi_kernel.errors import SSIError

COMPONENTS = ("zz", "hh", "hr", "rh", "rr")
#: exponent n of eq. (8): K = (k + i d) Es d^n
EXPONENT = {"zz": 1, "hh": 1, "hr": 2, "rh": 2, "rr": 3}
FREQUENCY_COLUMNS = ("a0", "omega")


class TableError(SSIError, ValueError):
    """A malformed impedance table.  The message names file, line and column."""


def _where(path: str, line: int | None = None, column: str | None = None) -> str:
    loc = str(path)
    if line is not None:
        loc += f", line {line}"
    if column is not None:
        loc += f", column '{column}'"
    return loc


@dataclass
class ImpedanceTable:
    """Complex dynamic stiffness components against frequency.

    Attributes
    ----------
    frequency : (nf,) float array, a0 [-] or omega [rad/s] depending on ``frequency_name``.
    frequency_name : ``"a0"`` (dimensionless data) or ``"omega"`` (SI data).
    components : dict component name -> (nf,) complex array.
    comments : header comment lines (without the leading ``#``), the provenance.
    source : where the table came from (file name or generator), for messages.
    """

    frequency: np.ndarray
    frequency_name: str
    components: dict[str, np.ndarray]
    comments: list[str] = field(default_factory=list)
    source: str = "<table>"

    @property
    def dimensionless(self) -> bool:
        return self.frequency_name == "a0"

    @property
    def dofs(self) -> list[str]:
        """The generalized DOFs this table describes, in contract order."""
        dofs = []
        if "zz" in self.components:
            dofs.append("w")
        if "hh" in self.components:
            dofs.append("u")
        if "rr" in self.components:
            dofs.append("phiL")
        return dofs

    def __len__(self) -> int:
        return len(self.frequency)

    # ------------------------------------------------------------------ conversion
    def omega(self, cs: float | None = None, diameter: float | None = None) -> np.ndarray:
        """Circular frequency in rad/s: ``Omega = a0 cs / d`` for dimensionless tables."""
        if not self.dimensionless:
            return self.frequency.copy()
        _require_conversion(self, es=1.0, diameter=diameter, cs=cs)
        return self.frequency * cs / diameter

    def to_si(
        self,
        es: float | None = None,
        diameter: float | None = None,
        cs: float | None = None,
        hysteretic_damping: float = 0.0,
    ) -> ImpedanceTable:
        """SI table (``omega`` in rad/s, N/m, N, N m).

        ``K = (k + i d) Es* d^n`` with ``Es* = Es (1 + i zeta)`` (eq. 8 and section 2),
        ``zeta = hysteretic_damping``; an SI table is returned unchanged (apart from the
        optional hysteretic factor ``1 + i zeta``).
        """
        if not (math.isfinite(hysteretic_damping) and 0.0 <= hysteretic_damping < 1.0):
            raise TableError(
                f"hysteretic damping zeta = {hysteretic_damping!r} must be in [0, 1) "
                "(Es* = Es (1 + i zeta); typical soils 0.02-0.10)"
            )
        factor = 1.0 + 1j * hysteretic_damping
        if not self.dimensionless:
            comps = {c: v * factor for c, v in self.components.items()}
            return ImpedanceTable(self.frequency.copy(), "omega", comps, list(self.comments),
                                  self.source)
        _require_conversion(self, es, diameter, cs)
        comps = {
            c: v * es * factor * diameter ** EXPONENT[c] for c, v in self.components.items()
        }
        comments = list(self.comments) + [
            f" converted to SI with Es = {es:g} Pa, d = {diameter:g} m, cs = {cs:g} m/s"
            + (f", hysteretic damping {hysteretic_damping:g}" if hysteretic_damping else "")
        ]
        return ImpedanceTable(self.frequency * cs / diameter, "omega", comps, comments,
                              self.source)

    def to_dimensionless(self, es: float, diameter: float, cs: float) -> ImpedanceTable:
        """Inverse of :meth:`to_si` (without hysteretic factor)."""
        if self.dimensionless:
            return self
        _require_conversion(self, es, diameter, cs)
        comps = {c: v / (es * diameter ** EXPONENT[c]) for c, v in self.components.items()}
        return ImpedanceTable(self.frequency * diameter / cs, "a0", comps, list(self.comments),
                              self.source)

    def symmetrized(self) -> ImpedanceTable:
        """Copy with ``hr = rh = (hr + rh) / 2`` (a reciprocal soil has a symmetric K)."""
        comps = dict(self.components)
        if "hr" in comps and "rh" in comps:
            mean = 0.5 * (comps["hr"] + comps["rh"])
            comps["hr"] = mean
            comps["rh"] = mean.copy()
        return ImpedanceTable(self.frequency.copy(), self.frequency_name, comps,
                              list(self.comments), self.source)

    def scaled_matrix(self, scaling_length: float) -> tuple[list[str], np.ndarray]:
        """Selectively scaled stiffness matrices (eq. 10) of an SI table.

        Returns ``(dofs, K)`` with ``K`` of shape ``(nf, n, n)`` in N/m acting on the
        DOFs ``w, u, phiL`` present (zz is uncoupled from the horizontal-rocking block).
        """
        if self.dimensionless:
            raise TableError(
                f"{self.source}: scaled_matrix needs an SI table; call to_si(es, d, cs) first"
            )
        if not (math.isfinite(scaling_length) and scaling_length > 0):
            raise TableError(f"scaling length L = {scaling_length!r} m must be positive")
        dofs = self.dofs
        n = len(dofs)
        nf = len(self.frequency)
        K = np.zeros((nf, n, n), dtype=complex)
        idx = {d: i for i, d in enumerate(dofs)}
        c = self.components
        L = scaling_length
        if "w" in idx:
            K[:, idx["w"], idx["w"]] = c["zz"]
        if "u" in idx:
            K[:, idx["u"], idx["u"]] = c["hh"]
        if "phiL" in idx:
            K[:, idx["phiL"], idx["phiL"]] = c["rr"] / L**2
        if "u" in idx and "phiL" in idx:
            K[:, idx["u"], idx["phiL"]] = c["rh"] / L
            K[:, idx["phiL"], idx["u"]] = c["hr"] / L
        return dofs, K

    # ------------------------------------------------------------------ output
    def to_csv(self, path: str | Path | None = None) -> str:
        """Write the table in the CSV contract; returns the text."""
        names = [c for c in COMPONENTS if c in self.components]
        return write_csv(self.comments, self.frequency_name, self.frequency, names,
                         [self.components[c] for c in names], path)


def _require_conversion(table: ImpedanceTable, es, diameter, cs) -> None:
    missing = [n for n, v in (("`es` (Es, Pa)", es), ("`diameter` (d, m)", diameter),
                              ("`cs` (cs, m/s)", cs)) if v is None]
    if missing:
        raise TableError(
            f"{table.source}: the table is dimensionless (frequency column a0); converting it "
            f"to SI needs {', '.join(missing)}. The paper's soft soil is Es = 2.5e6 Pa, "
            "d = 2 m, cs = 400 m/s."
        )
    for name, v in (("Es", es), ("d", diameter), ("cs", cs)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise TableError(f"{table.source}: {name} = {v!r} must be a positive number")


# ---------------------------------------------------------------------- CSV, both kinds
def write_csv(comments, frequency_name: str, frequency, names, columns,
              path: str | Path | None = None) -> str:
    """The CSV text of a table: ``#`` comments, the header (the frequency column and
    ``<name>_re, <name>_im`` per entry), one row per frequency (the frequency exactly,
    values to 10 digits); written atomically to ``path`` if given."""
    buf = io.StringIO()
    for line in comments:
        buf.write("#" + line.rstrip("\n") + "\n")
    header = [frequency_name] + [f"{c}_{p}" for c in names for p in ("re", "im")]
    buf.write(",".join(header) + "\n")
    for j, f in enumerate(frequency):
        row = [repr(float(f))]
        for col in columns:
            v = col[j]
            row += [f"{v.real:.10g}", f"{v.imag:.10g}"]
        buf.write(",".join(row) + "\n")
    text = buf.getvalue()
    if path is not None:
        from .files import write_text_atomic

        write_text_atomic(path, text)
    return text


def read_text(path: str) -> str:
    """The text of a table file (a UTF-8 byte order mark, Excel's "CSV UTF-8", dropped)."""
    try:
        return Path(path).read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise TableError(f"{path}: file not found") from None
    except UnicodeDecodeError:
        raise TableError(f"{path}: not a text file (expected a CSV table)") from None


def split_csv(text: str):
    """``(comments, header, header_line, rows)`` of a table's text: the ``#`` lines
    before the header, the header's cells and line number, and ``(line, cells)`` per
    data row (blank lines and later comments skipped)."""
    comments: list[str] = []
    header: list[str] | None = None
    header_line = None
    rows: list[tuple[int, list[str]]] = []
    for lineno, raw in enumerate(text.removeprefix("\ufeff").splitlines(), start=1):
        stripped = raw.strip()
        if stripped.startswith("#"):
            if header is None:
                comments.append(stripped[1:])
            continue
        if not stripped:
            continue
        cells = [c.strip() for c in next(csv.reader([stripped]))]
        if header is None:
            header, header_line = cells, lineno
        else:
            rows.append((lineno, cells))
    return comments, header, header_line, rows


def parse_rows(path: str, header: list[str], rows) -> np.ndarray:
    """The data rows as floats, every cell a finite number (else a TableError naming
    file, line and column)."""
    data = np.empty((len(rows), len(header)))
    for r, (lineno, cells) in enumerate(rows):
        if len(cells) != len(header):
            raise TableError(
                f"{_where(path, lineno)}: {len(cells)} cells but the header has {len(header)}"
            )
        for j, cell in enumerate(cells):
            try:
                v = float(cell)
            except ValueError:
                raise TableError(
                    f"{_where(path, lineno, header[j])}: '{cell}' is not a number"
                ) from None
            if not math.isfinite(v):
                raise TableError(
                    f"{_where(path, lineno, header[j])}: '{cell}' is not finite (NaN or inf); "
                    "remove the row or fill in the value"
                )
            data[r, j] = v
    return data


def check_frequencies(path: str, freq, lines, fname: str) -> None:
    """Frequencies non-negative, strictly increasing (else a TableError naming the line)."""
    for r in range(len(freq)):
        if freq[r] < 0:
            raise TableError(
                f"{_where(path, lines[r], fname)}: negative frequency {freq[r]:g}; "
                "give 0 <= frequency only (K(-Omega) = conj K(Omega) is implied)"
            )
        if r > 0 and freq[r] == freq[r - 1]:
            raise TableError(
                f"{_where(path, lines[r], fname)}: repeated frequency {freq[r]:g} "
                f"(also on line {lines[r - 1]}); keep one row per frequency"
            )
        if r > 0 and freq[r] < freq[r - 1]:
            raise TableError(
                f"{_where(path, lines[r], fname)}: frequencies not sorted ({freq[r]:g} after "
                f"{freq[r - 1]:g}); sort the rows by increasing frequency"
            )


def check_static_row(path: str, freq, line: int, entries: dict) -> None:
    """At zero frequency every entry is real (``entries``: column stem -> values)."""
    if freq[0] != 0.0:
        return
    for name, v in entries.items():
        if v[0].imag != 0.0:
            raise TableError(
                f"{_where(path, line, name + '_im')}: at zero frequency the imaginary part "
                f"is {v[0].imag:g}; a static stiffness of a causal, real model is real "
                "(hysteretic damping is undefined at 0). Drop the row or set it to 0.")


# ---------------------------------------------------------------------- reading
def read_table(path: str | Path, *, text: str | None = None) -> ImpedanceTable:
    """Read and validate an impedance table in the CSV contract.

    Raises :class:`TableError` naming file, line and column for: no header, missing or
    unknown columns, a component without its ``_re`` or ``_im`` part, non-numeric cells,
    NaN or infinite values, negative, repeated or unsorted frequencies, a zero frequency
    whose imaginary parts are not zero (a static stiffness is real), a coupling term
    without both diagonal terms, a diagonal pair hh/rr without the coupling term.
    """
    path = str(path)
    if text is None:
        text = read_text(path)
    comments, header, header_line, rows = split_csv(text)
    if header is None:
        raise TableError(f"{path}: no header row found (expected e.g. 'a0,zz_re,zz_im,...')")

    freq_cols = [c for c in header if c in FREQUENCY_COLUMNS]
    if len(freq_cols) != 1:
        raise TableError(
            f"{_where(path, header_line)}: the header needs exactly one frequency column, "
            f"'a0' (dimensionless) or 'omega' (rad/s); found {freq_cols or 'none'} in {header}"
        )
    allowed = set(FREQUENCY_COLUMNS) | {f"{c}_{p}" for c in COMPONENTS for p in ("re", "im")}
    for col in header:
        if col not in allowed:
            raise TableError(
                f"{_where(path, header_line, col)}: unknown column; allowed are a0 or omega "
                f"and <c>_re, <c>_im for c in {', '.join(COMPONENTS)}"
            )
    if len(set(header)) != len(header):
        dup = sorted({c for c in header if header.count(c) > 1})
        raise TableError(f"{_where(path, header_line)}: repeated column(s) {dup}")
    present = []
    for c in COMPONENTS:
        has_re, has_im = f"{c}_re" in header, f"{c}_im" in header
        if has_re != has_im:
            missing = f"{c}_im" if has_re else f"{c}_re"
            raise TableError(
                f"{_where(path, header_line, missing)}: column missing; component '{c}' "
                "needs both its real and imaginary part"
            )
        if has_re:
            present.append(c)
    if not present:
        raise TableError(f"{_where(path, header_line)}: no impedance components in the header")
    has_coupling = "hr" in present or "rh" in present
    if has_coupling and not ("hh" in present and "rr" in present):
        missing = [c for c in ("hh", "rr") if c not in present]
        raise TableError(
            f"{_where(path, header_line)}: the horizontal-rocking 2x2 block is incomplete: "
            f"coupling term given but {', '.join(m + '_re/' + m + '_im' for m in missing)} "
            "missing"
        )
    if "hh" in present and "rr" in present and not has_coupling:
        raise TableError(
            f"{_where(path, header_line)}: the horizontal-rocking 2x2 block is incomplete: "
            "hh and rr are given but the coupling hr_re/hr_im is missing (add it, with zeros "
            "if the coupling is negligible)"
        )
    if not rows:
        raise TableError(f"{path}: the table has a header but no data rows")

    col_index = {c: i for i, c in enumerate(header)}
    data = parse_rows(path, header, rows)
    fname = freq_cols[0]
    freq = data[:, col_index[fname]]
    lines = [ln for ln, _ in rows]
    check_frequencies(path, freq, lines, fname)
    components = {}
    for c in present:
        components[c] = data[:, col_index[f"{c}_re"]] + 1j * data[:, col_index[f"{c}_im"]]
    check_static_row(path, freq, lines[0], components)
    if "hr" in components and "rh" not in components:
        components["rh"] = components["hr"].copy()
    if "rh" in components and "hr" not in components:
        components["hr"] = components["rh"].copy()
    return ImpedanceTable(freq, fname, components, comments, source=path)
