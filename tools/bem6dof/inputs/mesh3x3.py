#!/usr/bin/env python3
"""Quarter-model mesh (x>=0, y>=0) of the 3x3 pile group, rows at x=+-s raked outward.

Usage: python3 mesh3x3.py {halfspace|stratum} OUT.msh [h_near h_far] [ms_pile]

Physical groups (= MultiFEBE parts):
  1..4  line loads of piles P1..P4 (BE body loads)
  5..8  beam finite elements of piles P1..P4 (FE subregions)
  9     free surface (z=0), quarter disk of radius R
  10    bedrock surface (z=-H), quarter disk of radius R (stratum only)
Piles in the quarter: P1 (0,0) vertical; P2 (0,s) vertical; P3 (s,0) raked; P4 (s,s) raked.
"""
import math
import sys

import gmsh

soil = sys.argv[1]
out = sys.argv[2]
h_near = float(sys.argv[3]) if len(sys.argv) > 3 else 1.5
h_far = float(sys.argv[4]) if len(sys.argv) > 4 else 3.0
ms_pile = float(sys.argv[5]) if len(sys.argv) > 5 else 1.0

D = 1.0
s = 5.0 * D
L = 15.0 * D
theta = math.radians(10.0)
r_near = 8.0 * D
if soil == "halfspace":
    R = 40.0 * D
    H = None
elif soil == "stratum":
    R = 32.0 * D
    H = 15.0 * D
else:
    raise SystemExit("soil must be halfspace or stratum")

# pile heads and tips
heads = [(0.0, 0.0), (0.0, s), (s, 0.0), (s, s)]
raked = [False, False, True, True]
tips = []
for (x, y), rk in zip(heads, raked):
    if H is None:  # half-space: axis length L
        if rk:
            tips.append((x + L * math.sin(theta), y, -L * math.cos(theta)))
        else:
            tips.append((x, y, -L))
    else:  # stratum: all piles reach the bedrock at z=-H
        if rk:
            tips.append((x + H * math.tan(theta), y, -H))
        else:
            tips.append((x, y, -H))

gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.add("g3x3")
g = gmsh.model.geo

# piles: two coincident lines each (line load and beam), each with own points
ll_lines, fe_lines = [], []
for (x, y), t in zip(heads, tips):
    length = math.dist((x, y, 0.0), t)
    n = max(2, int(round(length / ms_pile)) + 1)
    for store in (ll_lines, fe_lines):
        p1 = g.addPoint(x, y, 0.0, ms_pile)
        p2 = g.addPoint(t[0], t[1], t[2], ms_pile)
        ln = g.addLine(p1, p2)
        g.mesh.setTransfiniteCurve(ln, n)
        store.append(ln)


def quarter_disk(z, pts_on_x, pts_on_y, pts_inside, reverse):
    """Quarter disk at height z. pts_on_x: x coords of points on the y=0 edge,
    pts_on_y: y coords on the x=0 edge, pts_inside: (x,y) interior points."""
    o = g.addPoint(0.0, 0.0, z, h_near)
    a = g.addPoint(R, 0.0, z, h_far)
    b = g.addPoint(0.0, R, z, h_far)
    # edge along x (y=0): o -> ... -> a
    chain = [o] + [g.addPoint(x, 0.0, z, h_near) for x in sorted(pts_on_x) if x > 1e-9] + [a]
    ex = [g.addLine(chain[i], chain[i + 1]) for i in range(len(chain) - 1)]
    arc = g.addCircleArc(a, o, b)
    chain = [b] + [g.addPoint(0.0, y, z, h_near) for y in sorted(pts_on_y, reverse=True) if y > 1e-9] + [o]
    ey = [g.addLine(chain[i], chain[i + 1]) for i in range(len(chain) - 1)]
    loop = ex + [arc] + ey
    if reverse:
        loop = [-c for c in reversed(loop)]
    cl = g.addCurveLoop(loop)
    srf = g.addPlaneSurface([cl])
    inside = [g.addPoint(x, y, z, h_near) for (x, y) in pts_inside]
    return srf, inside


fs, fs_in = quarter_disk(0.0, [s], [s], [(s, s)], reverse=False)  # normal +z (outward)
surfs = [fs]
emb = [(fs, fs_in)]
if H is not None:
    tx = [t[0] for t in tips if abs(t[1]) < 1e-9]
    ty = [t[1] for t in tips if abs(t[0]) < 1e-9]
    tin = [(t[0], t[1]) for t in tips if abs(t[0]) > 1e-9 and abs(t[1]) > 1e-9]
    br, br_in = quarter_disk(-H, tx, ty, tin, reverse=True)  # normal -z (outward)
    surfs.append(br)
    emb.append((br, br_in))
g.synchronize()
for srf, pts in emb:
    gmsh.model.mesh.embed(0, pts, 2, srf)

# size field: h_near within r_near of the centre, linear growth to h_far at R
f = gmsh.model.mesh.field.add("MathEval")
gmsh.model.mesh.field.setString(
    f, "F", f"{h_near}+({h_far}-{h_near})*max(0,(sqrt(x*x+y*y)-{r_near}))/({R}-{r_near})")
gmsh.model.mesh.field.setAsBackgroundMesh(f)
gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)

for i, ln in enumerate(ll_lines):
    gmsh.model.addPhysicalGroup(1, [ln], tag=1 + i, name=f"line-load_{i + 1}")
for i, ln in enumerate(fe_lines):
    gmsh.model.addPhysicalGroup(1, [ln], tag=5 + i, name=f"pile_{i + 1}")
gmsh.model.addPhysicalGroup(2, [fs], tag=9, name="free-surface")
if H is not None:
    gmsh.model.addPhysicalGroup(2, [surfs[1]], tag=10, name="bedrock")

gmsh.model.mesh.generate(2)
gmsh.model.mesh.setOrder(2)
gmsh.option.setNumber("Mesh.MshFileVersion", 2.2)
gmsh.option.setNumber("Mesh.SaveAll", 0)
gmsh.write(out)
# report
for dim, tag in gmsh.model.getPhysicalGroups():
    ents = gmsh.model.getEntitiesForPhysicalGroup(dim, tag)
    ne = sum(len(gmsh.model.mesh.getElements(dim, e)[1][0]) for e in ents)
    print(f"physical {dim} {tag} {gmsh.model.getPhysicalName(dim, tag)}: {ne} elements")
print("tips", tips)
gmsh.finalize()
