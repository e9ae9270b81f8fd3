#!/usr/bin/env python3
"""MultiFEBE input file for the quarter model of the 3x3 group under a unit rigid-cap motion.

Usage: python3 gen_dat.py {halfspace|stratum} CASE MESH.msh OUT.dat a0_1 [a0_2 ...]
CASE: ux (hh, hr: plane_n1 antisym, plane_n2 sym), uy, rx (plane_n1 sym, plane_n2 antisym),
      rz (both antisym).
Rigid cap at z=0 about the origin: head displacement u = t + theta x r, head rotation = theta.
"""
import math
import sys

soil, case, mesh, out = sys.argv[1:5]
a0s = [float(a) for a in sys.argv[5:]]
Es, nus, rhos, xis = 1.0, 0.4, 1.0, 0.05
Ep, nup, xip = 1000.0, 0.25, 0.01
rhop = rhos / 0.7 - rhos  # reduced pile density (soil continuum is not removed)
cs = math.sqrt(Es / (2 * (1 + nus)) / rhos)
s = 5.0
heads = [(0.0, 0.0), (0.0, s), (s, 0.0), (s, s)]
tipz = -15.0
tipx = [0.0, 0.0, s + 15.0 * math.tan(math.radians(10)), s + 15.0 * math.tan(math.radians(10))]

t = {"ux": (1, 0, 0, 0, 0, 0), "uy": (0, 1, 0, 0, 0, 0), "uz": (0, 0, 1, 0, 0, 0),
     "rx": (0, 0, 0, 1, 0, 0), "ry": (0, 0, 0, 0, 1, 0), "rz": (0, 0, 0, 0, 0, 1)}[case]
sym = {"ux": ("antisymmetry", "symmetry"), "uy": ("symmetry", "antisymmetry"),
       "uz": ("symmetry", "symmetry"), "rx": ("symmetry", "antisymmetry"),
       "ry": ("antisymmetry", "symmetry"), "rz": ("antisymmetry", "antisymmetry")}[case]

L = []
w = L.append
w("[problem]\nn = 3D\ntype = mechanics\nanalysis = harmonic\n")
w("[frequencies]\nrad/s\nlist\n%d" % len(a0s))
for a in a0s:
    w("%.12g" % (a * cs))
w("")
w("[export]\nexport_nso = T\nexport_tot = F\nexport_pos = F\nexport_eso = F\n"
  "complex_notation = cartesian\nreal_format = sci_double\n")
w("[materials]\n2\n1 elastic_solid rho %.12g E %.12g nu %.12g xi %.12g" % (rhos, Es, nus, xis))
w("2 elastic_solid rho %.12g E %.12g nu %.12g xi %.12g\n" % (rhop, Ep, nup, xip))
w('[settings]\nmesh_file_mode = 2 "%s"\n' % mesh)
if "stratum" in soil:
    w("[boundaries]\n2\n1 9 ordinary\n2 10 ordinary\n")
else:
    w("[boundaries]\n1\n1 9 ordinary\n")
w("[be body loads]\n4\n1 1\n2 2\n3 3\n4 4\n")
w("[fe subregions]\n4\n1 5 0 0\n2 6 0 0\n3 7 0 0\n4 8 0 0\n")
w("[cross sections]\n1\nstrbeam_eb 4 1 2 3 4 circle 1. 0. 1. 0.\n")
w("[regions]\n2\n1 be")
w("2 1 2" if "stratum" in soil else "1 1")
w("material 1\n4 1 2 3 4\n0\n\n2 fe\n4 1 2 3 4\nmaterial 2\n")
w("[symmetry planes]\nplane_n1: %s\nplane_n2: %s\n" % sym)
e = 1e-4
groups = []
for i, (x, y) in enumerate(heads):
    groups.append("%d nodes box interior %.10g %.10g %.10g %.10g %.10g %.10g %d" % (i + 1, x - e, x + e, y - e, y + e, -e, e, 5 + i))
if "stratum" in soil:
    for i, (x, y) in enumerate(heads):
        groups.append("%d nodes box interior %.10g %.10g %.10g %.10g %.10g %.10g %d" % (
            5 + i, tipx[i] - e, tipx[i] + e, y - e, y + e, tipz - e, tipz + e, 5 + i))
w("[groups]\n%d" % len(groups))
for gline in groups:
    w(gline)
w("")
if "stratum" in soil:  # bedrock: fixed boundary
    w("[conditions over be boundaries]\nboundary 2: 0 (0.,0.)\n            0 (0.,0.)\n            0 (0.,0.)\n")
w("[conditions over nodes]")
tr, th = t[:3], t[3:]
for i, (x, y) in enumerate(heads):
    r = (x, y, 0.0)
    u = [tr[0] + th[1] * r[2] - th[2] * r[1],
         tr[1] + th[2] * r[0] - th[0] * r[2],
         tr[2] + th[0] * r[1] - th[1] * r[0]]
    vals = u + list(th)
    w("group %d: " % (i + 1) + "\n         ".join("0 (%.12g,0.)" % v for v in vals))
    w("")
if "stratum" in soil:  # pinned tips: no displacement, rotations free
    for i in range(4):
        w("group %d: " % (5 + i) + "\n         ".join(["0 (0.,0.)"] * 3 + ["1 (0.,0.)"] * 3))
        w("")
open(out, "w").write("\n".join(L) + "\n")
