"""FMU figures: harmonic response of the soil FMU against K(i Omega), and the cost of a step.

Reproduce:  python bench/fmu_checks.py

1. The soil FMU (stratum, vector-fitted model) is driven through fmpy's low-level API by
   q = Re(Q e^{i Omega t}), Q = [1e-4, 2e-4, -5e-5] m, at h = 1 ms (the inputs carry the
   exact cubic Hermite data of the sinusoid) for 3 s.  The force's harmonic part over the
   last 0.5 s (the model's transient removed in closed form) is compared with K(i Omega) Q.
2. The cost of one exchange (setReal + doStep + getReal) of each FMU, against a trivial
   pythonfmu FMU (one input, one output, an empty step) measured in the same run: the
   floor that pythonfmu and fmpy's ctypes calls set.
"""

from __future__ import annotations

import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

from cosim.fmi import Slave
from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.harmonic import closed_form_force, drive_soil_fmu, harmonic_amplitude
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table

DOFS = ["w", "u", "phiL"]


def harmonic(soil, model, W, h=1e-3, T=3.0):
    Q = np.array([1e-4, 2e-4, -5e-5])
    with Slave(soil, "soil") as s:
        s.initialize(0.0, {"interface_step": h})
        t, F = drive_soil_fmu(s, DOFS, Q, W, h, round(T / h))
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


def main():
    ds = datasets.get("stratum")
    model = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                      **ds.conversion).model
    with tempfile.TemporaryDirectory() as tmp:
        soil = build_soil_fmu(model, Path(tmp) / "SoilImpedance.fmu")
        rotor = build_rotor_fmu(DOFS, Path(tmp) / "RotorPlatform.fmu")
        print("harmonic response of the soil FMU (stratum model), h = 1 ms, Q = "
              "[1e-4, 2e-4, -5e-5] m")
        print(f"{'Omega':>6} {'dof':>5} {'expected K Q [N]':>26} {'measured [N]':>26} "
              f"{'rel. error':>10}")
        for W in (40.0, 120.0, 180.0):
            exp, got = harmonic(soil, model, W)
            for i, d in enumerate(DOFS):
                err = abs(got[i] - exp[i]) / np.abs(exp).max()
                print(f"{W:6.0f} {d:>5} {exp[i].real:12.5g}{exp[i].imag:+12.5g}i "
                      f"{got[i].real:12.5g}{got[i].imag:+12.5g}i {err:10.1e}")
        from pythonfmu import FmuBuilder

        script = Path(tmp) / "trivial_bench_slave.py"
        script.write_text(TRIVIAL)
        triv = FmuBuilder.build_FMU(script, dest=Path(tmp) / "triv")
        print("\ncost of one exchange (setReal + doStep + getReal), 20,000 exchanges:")
        with Slave(triv, "t") as s:
            s.initialize()
            base = cost(s, ["x"], ["y"])
        print(f"  trivial pythonfmu FMU (baseline)          {base:6.2f} us")
        with Slave(soil, "soil") as s:
            s.initialize()
            us = cost(s, DOFS + [f"{p}_{d}" for p in ("v", "a", "j") for d in DOFS],
                      [f"{p}_{d}" for p in ("f", "m", "dm", "pf0", "pf1", "pf2") for d in DOFS])
        print(f"  soil FMU (12 inputs, 18 outputs, {model.n_states} states) {us:6.2f} us "
              f"({us / base:.1f}x baseline)")
        with Slave(rotor, "platform") as s:
            s.initialize(0.0, {"coupling": 1})
            us = cost(s, [f"pf{k}_{d}" for k in range(3) for d in DOFS],
                      DOFS + [f"{p}_{d}" for p in ("v", "fr", "pv0", "pv1", "pv2")
                              for d in DOFS])
        print(f"  platform FMU (9 inputs, 18 outputs)       {us:6.2f} us ({us / base:.1f}x "
              "baseline)")


if __name__ == "__main__":
    main()
