#!/usr/bin/env python3
"""Numbers for CHECKS.md from the new 6-DOF CSVs, the existing tables and the mesh check."""
import subprocess
import sys

import numpy as np


def load(fn):
    rows, hdr = [], None
    for line in open(fn):
        if line.startswith("#") or not line.strip():
            continue
        if hdr is None:
            hdr = line.strip().split(",")
            continue
        rows.append([float(x) for x in line.split(",")])
    a = np.array(rows)
    d = {h: a[:, i] for i, h in enumerate(hdr)}
    out = {"a0": d["a0"]}
    for h in hdr[1:]:
        if h.endswith("_re"):
            k = h[:-3]
            out[k] = d[k + "_re"] + 1j * d[k + "_im"]
    return out


def at(tab, a0, key):
    i = np.argmin(abs(tab["a0"] - a0))
    assert abs(tab["a0"][i] - a0) < 1e-9
    return tab[key][i]


def c(z):
    return f"{z.real:.5g}{z.imag:+.5g}i"


for soil in ("stratum", "halfspace"):
    try:
        new = load(f"/work/bem6/{soil}_3x3_theta10_6dof.csv")
    except Exception as e:  # noqa
        print(f"## {soil}: no CSV ({e})")
        continue
    old = load(f"/work/shared/data/{soil}_3x3_theta10.csv")
    print(f"## {soil}  ({len(new['a0'])} frequencies: {' '.join('%g' % a for a in new['a0'])})\n")
    if 0.001 in list(np.round(new["a0"], 6)):
        print("Static limit a0 = 0.001 (2 x material damping = 0.10; soil 0.05 hysteretic, piles 0.01):\n")
        print("| term | K | Re > 0 | Im/Re |")
        print("|---|---|---|---|")
        for k in ("uy_uy", "rx_uy", "uy_rx", "rx_rx", "rz_rz"):
            z = at(new, 0.001, k)
            print(f"| {k} | {c(z)} | {'yes' if z.real > 0 else 'NO'} | {z.imag / z.real:.4f} |")
        for k in ("hh", "hr", "rh", "rr", "zz"):
            z = at(old, 0.001, k)
            print(f"| existing {k} | {c(z)} | {'yes' if z.real > 0 else 'NO'} | {z.imag / z.real:.4f} |")
        print()
    print("Im/Re of the diagonal terms against a0:\n")
    print("| a0 | uy_uy | rx_rx | rz_rz |")
    print("|---|---|---|---|")
    for i, a in enumerate(new["a0"]):
        print(f"| {a:g} | " + " | ".join(f"{(new[k][i].imag / new[k][i].real):.4f}" for k in ("uy_uy", "rx_rx", "rz_rz")) + " |")
    print()
    r = abs(new["rx_uy"] - new["uy_rx"]) / np.maximum(abs(new["rx_uy"]), abs(new["uy_rx"]))
    print(f"Coupling symmetry |rx_uy - uy_rx| / max(|rx_uy|,|uy_rx|): median {100 * np.median(r):.3f} %, "
          f"max {100 * r.max():.3f} % (at a0 = {new['a0'][np.argmax(r)]:g})\n")
    print("| a0 | rx_uy | uy_rx | rel. diff | existing hr | existing rh | uy_uy | existing hh | uy_uy/hh |")
    print("|---|---|---|---|---|---|---|---|---|")
    for i, a in enumerate(new["a0"]):
        hh = at(old, a, "hh")
        print(f"| {a:g} | {c(new['rx_uy'][i])} | {c(new['uy_rx'][i])} | {100 * r[i]:.3f} % | {c(at(old, a, 'hr'))} | "
              f"{c(at(old, a, 'rh'))} | {c(new['uy_uy'][i])} | {c(hh)} | {abs(new['uy_uy'][i]) / abs(hh):.3f} |")
    print()
    print("| a0 | rx_rx | existing rr | rz_rz |")
    print("|---|---|---|---|")
    for i, a in enumerate(new["a0"]):
        print(f"| {a:g} | {c(new['rx_rx'][i])} | {c(at(old, a, 'rr'))} | {c(new['rz_rz'][i])} |")
    print()
