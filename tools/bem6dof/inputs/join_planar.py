#!/usr/bin/env python3
"""Join the six-DOF BEM-FEM entries (make_csv.py's /work/bem6/{soil}_3x3_theta10_6dof.csv:
uy_uy, rx_uy, uy_rx, rx_rx, rz_rz) with the shipped planar table's entries at the same
frequencies into the built-in six-DOF dataset soil_fmu/data/{soil}_3x3_theta10_6dof.csv.

Usage: python3 join_planar.py {halfspace|stratum} [SIX_CSV] [OUT_CSV]

Planar columns: zz -> uz_uz, hh -> ux_ux, rr -> ry_ry; the coupling columns by what the
re-run of 2026-12-17 found them to hold (stratum, a0 = 0.5): hr = the force per unit
rotation -> ux_ry, rh = the moment per unit displacement -> ry_ux (soil_fmu/data/README.md).
"""
import sys
from pathlib import Path

soil = sys.argv[1]
root = Path(__file__).resolve().parents[3]
six_csv = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(f"/work/bem6/{soil}_3x3_theta10_6dof.csv")
out = Path(sys.argv[3]) if len(sys.argv) > 3 else root / "soil_fmu" / "data" / f"{soil}_3x3_theta10_6dof.csv"
planar = root / "soil_fmu" / "data" / f"{soil}_3x3_theta10.csv"


def read(path):
    comments, rows, header = [], {}, None
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            comments.append(line)
        elif header is None:
            header = line.split(",")
        elif line.strip():
            v = line.split(",")
            rows[round(float(v[0]), 6)] = dict(zip(header, v))
    return comments, header, rows


c6, h6, r6 = read(six_csv)
cp, hp, rp = read(planar)
missing = [a for a in r6 if a not in rp]
assert not missing, f"six-DOF frequencies not in the planar table: {missing}"
cols = [("uz_uz", "zz"), ("ux_ux", "hh"), ("ry_ux", "rh"), ("ux_ry", "hr"), ("ry_ry", "rr"),
        ("uy_uy", None), ("rx_uy", None), ("uy_rx", None), ("rx_rx", None), ("rz_rz", None)]
header = ["a0"] + [f"{c}_{p}" for c, _ in cols for p in ("re", "im")]
lines = [
    f"# Six-DOF BEM-FEM impedance of the paper's 3x3 group, piles raked 10 deg ({soil}); "
    "K/(Es d^n) against a0 = Omega d / cs,",
    "# n = 1 force per translation, 2 force per rotation and moment per translation, 3 moment "
    "per rotation; time factor exp(i Omega t).",
    "# Row = force/moment, column = unit motion (ry_ux: moment My per unit ux); axes right-handed, "
    "z up, moments about the cap centre at the surface.",
    f"# uz_uz, ux_ux, ry_ry: the planar table {planar.name} (columns zz, hh, rr); ux_ry = its hr and "
    "ry_ux = its rh column,",
    "#   the quantities a re-run found them to hold (soil_fmu/data/README.md; the symmetrized fit "
    "does not depend on it).",
    "# uy_uy, rx_uy, uy_rx, rx_rx, rz_rz: computed 2026-12-17 with the same solver, mesh and "
    "settings (MultiFEBE 2.0.1, commit b087538),",
    "#   quarter model with antisymmetry on y = 0 (the y pair) and on both planes (torsion); "
    f"{len(r6)} frequencies (a0 = 0.001 and 0.05 .. 1 by 0.05),",
    "#   every other row of the planar table's 41 (one core, 70-110 s per frequency and load "
    "case); how, and the checks: soil_fmu/data/README.md.",
]
if soil == "stratum":
    lines.append("#   Stratum: integration precision qsi_relative_error = 1e-3 (<= 0.3 % against the "
                 "default, checked); half-space: the default.")
lines.append(",".join(header))
for a0 in sorted(r6):
    vals = [r6[a0]["a0"]]
    for c, p in cols:
        src, name = (rp[a0], p) if p else (r6[a0], c)
        vals += [src[f"{name}_re"].strip(), src[f"{name}_im"].strip()]
    lines.append(",".join(vals))
out.write_text("\n".join(lines) + "\n")
print(f"wrote {out}: {len(r6)} rows")
