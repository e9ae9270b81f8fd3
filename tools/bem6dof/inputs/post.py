#!/usr/bin/env python3
"""Whole-group cap reactions from a MultiFEBE .nso of the quarter model.

Usage: python3 post.py CASE FILE.nso  -> prints: omega a0 Fx Fy Fz Mx My Mz (re im each)
Pile-head nodes: FE nodes (region class 2) at z=0. Each quarter pile is reflected across
the symmetry planes not containing it (sym/antisym multipliers as in MultiFEBE), and the
whole-group force and moment about the origin (cap centre at the surface) are summed.
"""
import math
import sys

import numpy as np

case, fn = sys.argv[1], sys.argv[2]
sym = {"ux": ("a", "s"), "uy": ("s", "a"), "uz": ("s", "s"), "rx": ("s", "a"),
       "ry": ("a", "s"), "rz": ("a", "a")}[case]
cs = math.sqrt(1.0 / 2.8)


def refl(k, kind):
    """multipliers (position, translation, rotation) for the plane with normal e_k."""
    m = np.ones(3); m[k] = -1.0
    t = m.copy()
    r = -m
    if kind == "a":
        t, r = -t, -r
    return m, t, r


data = {}
for line in open(fn):
    if line.startswith("#") or not line.strip():
        continue
    c = line.split()
    if int(c[3]) != 2:
        continue
    v = [float(x) for x in c[9:]]
    xyz = np.array(v[0:3])
    if abs(xyz[2]) > 1e-6:
        continue
    ndof = int(c[6])
    if ndof != 6:
        continue
    q = np.array(v[3:3 + 24])
    u = q[0:12:2] + 1j * q[1:12:2]
    f = q[12:24:2] + 1j * q[13:24:2]
    key = (int(c[0]), float(c[1]))
    data.setdefault(key, {})[int(c[8])] = (xyz, u, f)

for (k, om), nodes in sorted(data.items()):
    F = np.zeros(3, complex)
    M = np.zeros(3, complex)
    for nid, (xyz, u, f) in nodes.items():
        imgs = [(np.ones(3), np.ones(3), np.ones(3))]
        for kk, kind in ((0, sym[0]), (1, sym[1])):
            if abs(xyz[kk]) < 1e-6:
                continue
            m, t, r = refl(kk, kind)
            imgs = imgs + [(a * m, b * t, c * r) for (a, b, c) in imgs]
        for (m, t, r) in imgs:
            x = xyz * m
            ff = f[:3] * t
            mm = f[3:] * r
            F += ff
            M += np.cross(x, ff) + mm
    a0 = om / cs
    out = [om, a0]
    for z in list(F) + list(M):
        out += [z.real, z.imag]
    print(" ".join("%.10g" % v for v in out), "npiles_heads=%d" % len(nodes))
