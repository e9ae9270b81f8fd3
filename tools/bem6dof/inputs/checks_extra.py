#!/usr/bin/env python3
"""Extra check numbers (validation, precision, mesh, ry/label check) from the run outputs."""
import subprocess, sys
P = "/work/bem6/runs"
def post(case, fn):
    out = subprocess.run([sys.executable, "/work/bem6/inputs/post.py", case, fn], capture_output=True, text=True, check=True).stdout
    res = []
    for l in out.splitlines():
        v = [float(x) for x in l.split()[:14]]
        res.append((v[1], [complex(v[2 + 2 * k], v[3 + 2 * k]) for k in range(6)]))
    return res
def c(z): return f"{z.real:.5g}{z.imag:+.5g}i"
def d(a, b):  # change of b relative to a
    return f"Re {100*(b.real-a.real)/abs(a.real):+.2f} %, Im {100*(b.imag-a.imag)/abs(a.imag):+.2f} %, |K| {100*(abs(b)-abs(a))/abs(a):+.2f} %"
F = dict(Fx=0, Fy=1, Fz=2, Mx=3, My=4, Mz=5)
print("### Mesh sensitivity (half-space, uy load case, a0 = 0.5, qsi 1e-3 in both; surface mesh 1.5/3 d -> 1.0/2.0 d, 613 -> 1368 quadratic triangles; piles unchanged)\n")
a = post("uy", f"{P}/prod/halfspace_uy_M.dat.nso")[0][1]; b = post("uy", f"{P}/prod/halfspacefine_uy_M.dat.nso")[0][1]
print(f"- uy_uy: {c(a[1])} -> {c(b[1])}: {d(a[1], b[1])}")
print(f"- rx_uy: {c(a[3])} -> {c(b[3])}: {d(a[3], b[3])}\n")
print("### Integration precision (qsi_relative_error 1e-3 used for the stratum production vs default 1e-6)\n")
a = post("ux", f"{P}/val/hh_a05.dat.nso")[0][1]; b = post("ux", f"{P}/val/hh_a05_q3.dat.nso")[0][1]
print(f"- stratum ux, a0 = 0.5: hh {c(a[0])} (1e-6) -> {c(b[0])} (1e-3): {d(a[0], b[0])}; My/ux {c(a[4])} -> {c(b[4])}: {d(a[4], b[4])}")
a = post("rx", f"{P}/prod/q6stratum_rx_T2.dat.nso")[0][1]; b = post("rx", f"{P}/prod/stratum_rx_A.dat.nso")[0][1]
print(f"- stratum rx, a0 = 0.001: rx_rx {c(a[3])} -> {c(b[3])}: {d(a[3], b[3])}; uy_rx {c(a[1])} -> {c(b[1])}: {d(a[1], b[1])}")
a = post("rx", f"{P}/prod/q6halfspace_rx_T.dat.nso")[0][1]; b = post("rx", f"{P}/prod/halfspace_rx_A.dat.nso")[0][1]
print(f"- HALF-SPACE rx, a0 = 0.001: rx_rx {c(a[3])} -> {c(b[3])}: {d(a[3], b[3])}; uy_rx {c(a[1])} -> {c(b[1])}: {d(a[1], b[1])}  <- unacceptable (Im < 0)")
a = post("uy", f"{P}/prod/q6halfspace_uy_F0001.dat.nso")[0][1]; b = post("uy", f"{P}/prod/halfspace_uy_A.dat.nso")[0][1]
print(f"- HALF-SPACE uy, a0 = 0.001: uy_uy {c(a[1])} -> {c(b[1])}: {d(a[1], b[1])}; rx_uy {c(a[3])} -> {c(b[3])}: {d(a[3], b[3])}")
a = post("rz", f"{P}/prod/q6halfspace_rz_F0001.dat.nso")[0][1]; b = post("rz", f"{P}/prod/halfspace_rz_A.dat.nso")[0][1]
print(f"- HALF-SPACE rz, a0 = 0.001: rz_rz {c(a[5])} -> {c(b[5])}: {d(a[5], b[5])}\n")
print("### Existing-table labels: ry load case (stratum, a0 = 0.5, qsi 1e-3) and ux case (a0 = 0.5, default)\n")
r = post("ry", f"{P}/prod/stratum_ry_V.dat.nso")[0][1]; u = post("ux", f"{P}/val/hh_a05.dat.nso")[0][1]
print(f"- Fx per unit ry = {c(r[0])}; table hr(0.5) = 183.548311-18.6353318i, table rh(0.5) = 178.084423-26.8305954i")
print(f"- My per unit ux = {c(u[4])} (matches table rh); My per unit ry = {c(r[4])} (table rr 8170.55277+2099.26769i)")
print(f"- Fx per unit ux = {c(u[0])} (table hh 10.7267654+75.2054767i)")
