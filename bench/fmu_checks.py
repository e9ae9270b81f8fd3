"""FMU figures: the soil FMU's response against K(i Omega) (co-simulation and model
exchange), and the cost of a step, for the native and the Python FMUs.

Reproduce:  python bench/fmu_checks.py      (about 1 minute)

1. Co-simulation: the soil FMU (stratum, vector-fitted model) is driven through fmpy's
   low-level API by q = Re(Q e^{i Omega t}), Q = [1e-4, 2e-4, -5e-5] m (w, u, phiL; the
   FMU's port phi = phiL / L), at h = 1 ms (the inputs carry the cubic Hermite data of the
   sinusoid) for 3 s.  The force's harmonic part over the last 0.5 s (the model's
   transient removed in closed form) is compared with K(i Omega) Q.
2. Model exchange (native FMU): fmpy's CVode (a) with the inputs evaluated at every
   right-hand side (``cosim.harmonic.drive_me_fmu``), against the closed form over 1 s;
   (b) through ``fmpy.simulate_fmu``, which sets the inputs at its output points only:
   output points every 5 us, Omega = 20 rad/s, 0.3 s.
3. The cost of one exchange (setReal + doStep + getReal) of each FMU, against a trivial
   pythonfmu FMU (one input, one output, an empty step) measured in the same run.
"""

from __future__ import annotations

import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

from cosim.fmi import Slave
from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.harmonic import (
    closed_form_force,
    drive_me_fmu,
    drive_soil_fmu,
    harmonic_amplitude,
)
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table

DOFS = ["w", "u", "phi"]  # the FMUs' ports
Q_SCALED = np.array([1e-4, 2e-4, -5e-5])  # w, u, phiL [m]


def port_scale(model):
    return np.array([model.scaling_length if d == "phiL" else 1.0 for d in model.dofs])


def harmonic(soil, model, W, h=1e-3, T=3.0):
    Q, ts = Q_SCALED, port_scale(model)
    with Slave(soil, "soil") as s:
        s.initialize(0.0, {"interface_step": h})
        t, F = drive_soil_fmu(s, DOFS, Q / ts, W, h, round(T / h))
    F = F / ts
    _, transient = closed_form_force(model, Q, W, t)
    return model.frequency_response([W])[0] @ Q, harmonic_amplitude(t, F, transient, W, T - 0.5)


def cost(slave, inp_names, out_names, n=20000, h=1e-3):
    inp, out = slave.port(inp_names), slave.port(out_names)
    vals = np.zeros(len(inp_names))
    t0 = time.perf_counter()
    for _ in range(n):
        inp.set(vals)
        slave.do_step(h)
        out.get()
    return (time.perf_counter() - t0) / n * 1e6


TRIVIAL = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real

    class Trivial(Fmi2Slave):
        def __init__(self, **kw):
            super().__init__(**kw)
            self.x = 0.0
            self.y = 0.0
            self.register_variable(Real("x", causality=Fmi2Causality.input, start=0.0))
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, t, h):
            return True
''')


def model_exchange(soil, model):
    """(a) CVode with the inputs at every right-hand side, (b) fmpy.simulate_fmu."""
    from fmpy import simulate_fmu

    Q, ts = Q_SCALED, port_scale(model)
    Qp = Q / ts
    out = [f"f_{d}" for d in DOFS]
    names = DOFS + [f"v_{d}" for d in DOFS]
    W = 60.0
    t = np.arange(0.0, 1.0 + 1e-9, 1e-3)

    def inputs(tk):
        z = Qp * np.exp(1j * W * tk)
        return np.concatenate([z.real, (1j * W * z).real])

    t0 = time.perf_counter()
    F = drive_me_fmu(soil, inputs, names, out, t, 1e-10) / ts
    sec_a = time.perf_counter() - t0
    exact, _ = closed_form_force(model, Q, W, t)
    err_a = np.abs(F - exact).max() / np.abs(exact).max()
    W, T, dt = 20.0, 0.3, 5e-6
    tt = np.arange(0.0, T + dt / 2, dt)
    z = np.exp(1j * W * tt)
    cols = [(Qp[i] * z).real for i in range(3)] + [(1j * W * Qp[i] * z).real for i in range(3)]
    sig = np.array(list(zip(tt, *cols)), dtype=[("time", float)] + [(n, float) for n in names])
    t0 = time.perf_counter()
    res = simulate_fmu(str(soil), fmi_type="ModelExchange", solver="CVode", stop_time=T,
                       input=sig, output=out, output_interval=dt, relative_tolerance=1e-12)
    sec_b = time.perf_counter() - t0
    F = np.column_stack([res[o] for o in out]) / ts
    exact, _ = closed_form_force(model, Q, W, res["time"])
    err_b = np.abs(F - exact).max() / np.abs(exact).max()
    return (err_a, sec_a), (err_b, sec_b)


def main():
    ds = datasets.get("stratum")
    model = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                      **ds.conversion).model
    with tempfile.TemporaryDirectory() as tmp:
        fmus = {}
        for be in ("native", "python"):
            fmus[be] = (build_soil_fmu(model, Path(tmp) / be / "SoilImpedance.fmu", backend=be),
                        build_rotor_fmu(DOFS, Path(tmp) / be / "RotorPlatform.fmu", backend=be))
        print("1. co-simulation: harmonic response of the soil FMU (stratum model), h = 1 ms, "
              "Q = [1e-4, 2e-4, -5e-5] m (w, u, phiL)")
        print(f"{'backend':>8} {'Omega':>6} {'dof':>5} {'expected K Q [N]':>26} "
              f"{'measured [N]':>26} {'rel. error':>10}")
        for be, (soil, _) in fmus.items():
            for W in (40.0, 120.0, 180.0):
                exp, got = harmonic(soil, model, W)
                for i, d in enumerate(model.dofs):
                    err = abs(got[i] - exp[i]) / np.abs(exp).max()
                    print(f"{be:>8} {W:6.0f} {d:>5} {exp[i].real:12.5g}{exp[i].imag:+12.5g}i "
                          f"{got[i].real:12.5g}{got[i].imag:+12.5g}i {err:10.1e}")
        (ea, sa), (eb, sb) = model_exchange(fmus["native"][0], model)
        print("\n2. model exchange (native soil FMU, fmpy's CVode), largest relative error "
              "of the force against the closed form:")
        print(f"   inputs at every right-hand side, 60 rad/s, 1 s, rtol 1e-10: {ea:.1e} "
              f"({sa:.1f} s)")
        print(f"   fmpy.simulate_fmu (inputs held between output points), 20 rad/s, output "
              f"every 5 us, 0.3 s, rtol 1e-12: {eb:.1e} ({sb:.1f} s)")
        from pythonfmu import FmuBuilder

        script = Path(tmp) / "trivial_bench_slave.py"
        script.write_text(TRIVIAL)
        triv = FmuBuilder.build_FMU(script, dest=Path(tmp) / "triv")
        print("\n3. cost of one exchange (setReal + doStep + getReal, fmpy's prototypes), "
              "20,000 exchanges:")
        with Slave(triv, "t") as s:
            s.initialize()
            base = cost(s, ["x"], ["y"])
        print(f"  trivial pythonfmu FMU (baseline)                 {base:6.2f} us")
        for be, (soil, rotor) in fmus.items():
            with Slave(soil, "soil") as s:
                s.initialize()
                us = cost(s, DOFS + [f"{p}_{d}" for p in ("v", "a", "j") for d in DOFS],
                          [f"{p}_{d}" for p in ("f", "m", "dm", "pf0", "pf1", "pf2")
                           for d in DOFS])
            print(f"  {be:<6} soil FMU (12 in, 18 out, {model.n_states} states) {us:6.2f} us "
                  f"({us / base:.2f}x baseline)")
            with Slave(rotor, "platform") as s:
                s.initialize(0.0, {"coupling": 1})
                us = cost(s, [f"pf{k}_{d}" for k in range(3) for d in DOFS],
                          DOFS + [f"{p}_{d}" for p in ("v", "fr", "pv0", "pv1", "pv2")
                                  for d in DOFS])
            print(f"  {be:<6} platform FMU (9 in, 18 out)          {us:6.2f} us "
                  f"({us / base:.2f}x baseline)")


if __name__ == "__main__":
    main()
