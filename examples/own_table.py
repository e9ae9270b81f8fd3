"""A user's own impedance table -> fit -> FMUs -> run-up -> peaks, through the Python API.

The table is written by this script from a closed form (a pile group idealized as a
spring, a dashpot and a relaxing spring per block, with the horizontal-rocking coupling):

    K(i W) = K0 + i W C0 + i W tau K1 / (1 + i W tau),

symmetric positive semi-definite K0, C0, K1, so K is passive and exactly rational of order
1 per DOF.  The default fit recovers it (the fit report shows the errors), the FMUs are
built, and the co-simulated run-up's peaks are compared with the steady-state peaks of
the closed form itself (the run-up passes its resonance slowly, so they agree to about a
percent).

    python examples/own_table.py OUT_DIR
"""

import argparse
from pathlib import Path

import numpy as np

from cosim import api
from ssi_kernel.platform import Platform

TAU = 0.02  # relaxation time [s]
K0 = {"zz": 3.0e8, "hh": 1.5e8, "hr": -2.2e8, "rr": 3.0e9}  # N/m, N, N m/rad
C0 = {"zz": 2.0e6, "hh": 1.2e6, "hr": -1.0e6, "rr": 8.0e6}  # N s/m, N s, N m s/rad
K1 = {"zz": 8.0e7, "hh": 4.0e7, "hr": -5.0e7, "rr": 6.0e8}  # soft: resonances in the run-up


def closed_form(omega):
    """K(i W) per component, for W [rad/s]."""
    s = 1j * np.asarray(omega, float)
    return {c: K0[c] + s * C0[c] + s * TAU * K1[c] / (1 + s * TAU) for c in K0}


def write_table(path, omega):
    K = closed_form(omega)
    cols = ["omega"] + [f"{c}_{p}" for c in ("zz", "hh", "hr", "rh", "rr") for p in ("re", "im")]
    rows = []
    for i, w in enumerate(omega):
        vals = [w]
        for c in ("zz", "hh", "hr", "rh", "rr"):
            k = K["hr" if c == "rh" else c][i]
            vals += [k.real, k.imag]
        rows.append(",".join(repr(float(v)) for v in vals))
    Path(path).write_text("# a closed-form impedance (examples/own_table.py), SI units\n"
                          + ",".join(cols) + "\n" + "\n".join(rows) + "\n")


def steady_peaks(platform, dofs, omega):
    """Peaks of the steady unbalance response |(K(i W) - W^2 J)^-1 F(W)| of the closed
    form, in the model's DOFs (phiL = L phi: K scaled by T = diag(1, 1, L))."""
    L = platform.L
    J = platform.mass_matrix(dofs)
    K = closed_form(omega)
    amp = []
    for i, w in enumerate(omega):
        Km = np.array([[K["zz"][i], 0, 0], [0, K["hh"][i], K["hr"][i] / L],
                       [0, K["hr"][i] / L, K["rr"][i] / L ** 2]])
        amp.append(np.abs(np.linalg.solve(Km - w ** 2 * J, platform.harmonic_force(w, dofs))))
    return np.array(amp).max(axis=0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="output folder")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    write_table(out / "my_table.csv", np.linspace(2.0, 250.0, 60))
    fit = api.fit(out / "my_table.csv")  # default: vector fitting, order auto, passive
    fit.save(out / "my_model.json")
    print(fit.report())
    fmus = api.build_fmus(fit.model, out / "fmus")
    print(f"FMUs in {out / 'fmus'}: declared step {fmus.declared.h * 1e3:g} ms for plain "
          f"importers, stable up to {fmus.critical_step * 1e3:.3g} ms")
    sim = api.simulate(fit.model, mode="cosim", output=out / "run_up.csv")  # the paper's
    exact = steady_peaks(Platform(L=fit.model.scaling_length), fit.model.dofs,
                         np.linspace(1.0, 180.0, 4000))
    for d, e in zip(fit.model.dofs, exact):
        print(f"{d:>4}: run-up peak {sim.peaks[d]:.4e} m, closed-form steady peak {e:.4e} m "
              f"({sim.peaks[d] / e - 1:+.2%})")


if __name__ == "__main__":
    main()
