#!/usr/bin/env python3
"""Assemble /work/bem6/{soil}_3x3_theta10_6dof.csv from the production .nso files.

Usage: python3 make_csv.py {halfspace|stratum}
Also writes runs/{soil}_raw.csv (all six resultants of each load case) and prints the
per-frequency wall times parsed from the MultiFEBE logs.
"""
import glob
import math
import os
import re
import subprocess
import sys
from datetime import datetime

soil = sys.argv[1]
P = "/work/bem6/runs/prod"
# the half-space is taken from the default-precision runs (prefix q6): qsi 1e-3 corrupted its
# rocking/vertical response at low frequency (see CHECKS.md); the stratum from qsi 1e-3 runs.
prefix = "q6halfspace" if soil == "halfspace" else "stratum"
if len(sys.argv) > 2:
    prefix = sys.argv[2]
grid = []
for line in open("/work/shared/data/stratum_3x3_theta10.csv"):
    if line[:1].isdigit():
        grid.append(float(line.split(",")[0]))
assert len(grid) == 41

res = {}  # (case, a0) -> list of 12 floats (Fx..Mz re,im)
times = {}
for case in ("uy", "rx", "rz"):
    for nso in sorted(glob.glob(f"{P}/{prefix}_{case}_*.dat.nso")):
        out = subprocess.run([sys.executable, "/work/bem6/inputs/post.py", case, nso],
                             capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            v = line.split()
            a0 = float(v[1])
            a0g = min(grid, key=lambda g: abs(g - a0))
            assert abs(a0g - a0) < 1e-6
            res[(case, a0g)] = [float(x) for x in v[2:14]]
        # wall time per frequency: from "START assembling region 1" to "END assigning the LSE"
        log = nso[:-4] + ".log"
        st = None
        k = 0
        for line in open(log):
            m = re.match(r"\[(\d{4}-\d\d-\d\d);(\d\d:\d\d:\d\d\.\d+)\]\s+(.*)", line.strip())
            if not m:
                continue
            t = datetime.strptime(m.group(1) + " " + m.group(2), "%Y-%m-%d %H:%M:%S.%f")
            if m.group(3).startswith("START assembling region 1"):
                st = t
            elif m.group(3).startswith("END assigning the LSE solution") and st is not None:
                k += 1
                times.setdefault(case, []).append((t - st).total_seconds())
                st = None

# raw file
with open(f"/work/bem6/runs/{prefix}_raw.csv", "w") as f:
    f.write("# whole-group resultants about the cap centre for each unit cap motion (quarter model, MultiFEBE)\n")
    f.write("case,a0," + ",".join(f"{c}_{p}" for c in ("Fx", "Fy", "Fz", "Mx", "My", "Mz") for p in ("re", "im")) + "\n")
    for (case, a0), v in sorted(res.items()):
        f.write(f"{case},{a0:g}," + ",".join("%.9g" % x for x in v) + "\n")

# indices: Fx0 Fy2 Fz4 Mx6 My8 Mz10 (re), +1 im
rows = []
missing = []
for a0 in grid:
    if all((c, a0) in res for c in ("uy", "rx", "rz")):
        uy, rx, rz = res[("uy", a0)], res[("rx", a0)], res[("rz", a0)]
        rows.append((a0, uy[2], uy[3], uy[6], uy[7], rx[2], rx[3], rx[6], rx[7], rz[10], rz[11]))
    else:
        missing.append(a0)

src = "MultiFEBE 2.0.1, github.com/mmc-siani-es/MultiFEBE commit b087538cd07967fbc615a37d4fe8984cd638e141"
if soil == "halfspace":
    model = ("3x3 group, piles raked 10 deg (rows x=+-s, outward in x-z), floating piles in a homogeneous "
             "half-space, L/d = 15 (axis length)")
    mesh = "free surface quarter disk R = 40 d"
else:
    model = ("3x3 group, piles raked 10 deg (rows x=+-s, outward in x-z), soil stratum H/d = 15 on rigid "
             "bedrock, all piles reach the bedrock (tips pinned: u = 0, rotations free)")
    mesh = "free surface and bedrock (u = 0) quarter disks R = 32 d"
hdr = [
    f"# {model}; s/d = 5, Ep/Es = 1000, rho_s/rho_p = 0.7, nu_s = 0.4, xi_s = 0.05, xi_p = 0.01, nu_p = 0.25;",
    "# rigid massless cap at the surface, no cap-soil contact; Euler-Bernoulli piles (strbeam_eb, 1.0 d quadratic",
    "# elements) coupled as BEM line loads; pile density in FE = rho_p - rho_s (the continuum is not removed).",
    f"# Solver: {src}; built with gfortran 12 -O3; inputs and scripts in /work/bem6/inputs/.",
    f"# Mesh: quarter model, {mesh}, quadratic triangles 1.5 d within 8 d of the centre growing linearly to 3 d at R",
    ("# (gmsh 4.15); MultiFEBE default integration precision (qsi_relative_error = 1e-6)." if prefix.startswith("q6") else
     "# (gmsh 4.15); settings qsi_relative_error = 1e-3 (default 1e-6; at a0 = 0.5 hh changes 0.3 % Re, 0.02 % Im; at a0 = 0.001 rx_rx < 0.01 %, uy_rx 0.04 %; see CHECKS.md)."),
    "# Load cases (unit rigid-cap motions about the cap centre at the soil surface, whole-group totals):",
    "#   uy: [symmetry planes] plane_n1 (x=0) symmetry, plane_n2 (y=0) antisymmetry -> uy_uy (Fy), rx_uy (Mx per unit uy)",
    "#   rx: same planes -> uy_rx (Fy per unit rx), rx_rx (Mx); rz: both planes antisymmetry -> rz_rz (Mz)",
    "# dimensionless K/(Es d^n): n = 1 uy_uy, 2 rx_uy and uy_rx, 3 rx_rx and rz_rz; a0 = Omega d / cs;",
    "# time factor exp(i Omega t): Im > 0 is dissipation. Axes right-handed, z up; rx about +x, rz about +z.",
    "# Row = force/moment, column = unit motion (rx_uy: moment Mx per unit uy; uy_rx: force Fy per unit rx).",
]
hdr.append("# Frequencies were computed on a coarse subset of the 41-point grid for lack of time (one core, ~80-110 s per"
           " frequency per load case); do not interpolate across the stratum layer modes (a0 ~ 0.105, 0.31, 0.52).")
if missing:
    hdr.append(f"# PARTIAL: {len(rows)} of the 41 frequencies of the existing tables computed; NOT computed (rows absent): "
               + " ".join(f"{a:g}" for a in missing))
else:
    hdr.append("# all 41 frequencies of the existing tables computed.")
outfn = f"/work/bem6/{soil}_3x3_theta10_6dof.csv" if len(sys.argv) <= 2 else f"/work/bem6/runs/{prefix}_6dof.csv"
with open(outfn, "w") as f:
    f.write("\n".join(hdr) + "\n")
    f.write("a0,uy_uy_re,uy_uy_im,rx_uy_re,rx_uy_im,uy_rx_re,uy_rx_im,rx_rx_re,rx_rx_im,rz_rz_re,rz_rz_im\n")
    for r in rows:
        f.write(f"{r[0]:g}," + ",".join("%.9g" % x for x in r[1:]) + "\n")
print(f"{soil}: {len(rows)} rows, missing {len(missing)}")
for c, t in times.items():
    print(f"  wall per frequency {c}: n={len(t)} mean {sum(t)/len(t):.1f} s min {min(t):.1f} max {max(t):.1f}")
