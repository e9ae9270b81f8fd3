"""Benchmark: native (C) against Python FMUs, our master against plain importers.

Reproduce:  python bench/cosim_speed.py              (about 6 minutes on 2 cores)
            python bench/cosim_speed.py --quick      (no plain importers, no python rows)

All in one process, the baselines measured in the same run:

1. cost of each FMI call of one step of the default algorithm (``ecp``), native and
   Python FMUs, through :class:`cosim.fmi.Port` (the adapter's ctypes prototypes) and through the
   chunk loops' address-based calls (:mod:`cosim.master.fmu_calls`);
2. the exchange loop of the paper's 250 s run-up at h = 1 ms (250,000 steps, stratum
   vector fit) per algorithm and backend.  The Jacobi-type schemes diverge at 1 ms on this
   soil, so they are timed like for like on a platform FMU with zero unbalance (the state
   stays zero, the FMUs do the same arithmetic); ``ecp`` also on the real run-up;
3. the whole commands ``cosim simulate --mode cosim`` and ``--mode monolithic`` (fresh
   processes, the same model and step, the FMUs built by the command; best of three,
   interleaved);
4. plain importers on the native FMUs of both paper cases at the step the SSP recommends
   (Jacobi with zero-order hold: fmpy's ``simulate_ssp`` and libcosimpy, the full 250 s),
   their wall time and their error against the converged monolithic reference.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.master import platform_parameters, simulate_cosim
from cosim.reference import converged_reference
from cosim.ssp import extract_ssp, recommended_step, write_ssp
from cosim.stability import critical_step, plain_importer_step
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table
from ssi_kernel.platform import Platform
from ssi_kernel.speed import run_up

H = 1e-3
T_END = 250.0
PORTS = ["w", "u", "phi"]
COSIM = str(Path(sys.executable).with_name("cosim"))


def fit(case):
    ds = datasets.get(case)
    return fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                     **ds.conversion).model


def call_costs(soil, rotor, n_calls=20000):
    """Microseconds per call of each FMI call of an ecp step, fmpy prototypes and ours."""
    from cosim.fmi import Slave
    from cosim.master.fmu_calls import Calls
    from cosim.master.fmu_sides import FMUPlatform, FMUSoil

    out = {}
    with Slave(soil, "soil") as s, Slave(rotor, "platform") as p:
        s.initialize(0.0, {"interface_step": H})
        p.initialize(0.0, {"coupling": 1})
        S, P = FMUSoil(s, PORTS), FMUPlatform(p, PORTS)
        u, e = np.zeros(12), np.zeros(9)
        cs, cp = Calls(s), Calls(p)
        s_out, ns = cs.refs(S._out.names)
        s_in, ni = cs.refs(S._in.names)
        p_out, npo = cp.refs(P._out.names)
        buf = np.zeros(64)
        b = buf.ctypes.data
        calls = [("soil getReal (f, m, dm, pf, work)", S.outputs,
                  lambda: cs._get(cs.c, s_out, ns, b)),
                 ("soil setReal (q, v, a, j)", lambda: S.set_inputs(u),
                  lambda: cs._set(cs.c, s_in, ni, b)),
                 ("soil doStep", lambda: S.do_step(H), lambda: cs._step(cs.c, 0.0, H, 1)),
                 ("platform setReal (pf)", lambda: P.set_projection(e), None),
                 ("platform doStep", lambda: P.do_step(H), lambda: cp._step(cp.c, 0.0, H, 1)),
                 ("platform getReal (q, v, fr, pv)", P.outputs,
                  lambda: cp._get(cp.c, p_out, npo, b))]
        for name, f, g in calls:
            row = []
            for fn in (f, g):
                if fn is None:
                    row.append(float("nan"))
                    continue
                t0 = time.perf_counter()
                for _ in range(n_calls):
                    fn()
                row.append((time.perf_counter() - t0) / n_calls * 1e6)
            out[name] = row
    return out


def loop_times(model, backend, tmp, algorithms):
    pl, prof = Platform(), run_up(1.0, 180.0, T_END)
    quiet_pl = Platform(e_r=0.0)
    d = Path(tmp) / backend
    soil = build_soil_fmu(model, d / "SoilImpedance.fmu", backend=backend)
    rotor = build_rotor_fmu(model.dofs, d / "RotorPlatform.fmu",
                            platform_parameters(pl, prof), backend=backend)
    quiet = build_rotor_fmu(model.dofs, d / "quiet" / "RotorPlatform.fmu",
                            platform_parameters(quiet_pl, prof), backend=backend)
    rows = []
    for alg in algorithms:
        r = simulate_cosim(soil, quiet, quiet_pl, prof, H, algorithm=alg, output_step=0.01)
        rows.append((f"{alg} (zero unbalance)", r.seconds))
    r = simulate_cosim(soil, rotor, pl, prof, H, output_step=0.01)
    rows.append(("ecp, the real run-up", r.seconds))
    return soil, rotor, rows


def command_times(model_json, tmp, repeat: int = 3):
    """The shortest wall time of each command over ``repeat`` interleaved runs (the
    machines here are shared: single runs vary by 30 %)."""
    out = {"monolithic": float("inf"), "cosim": float("inf")}
    for _ in range(repeat):
        for mode in out:
            t0 = time.perf_counter()
            subprocess.run([COSIM, "simulate", "--soil", str(model_json), "--mode", mode,
                            "--step", str(H), "-o", str(Path(tmp) / f"{mode}.csv")],
                           check=True, capture_output=True)
            out[mode] = min(out[mode], time.perf_counter() - t0)
    return out


def plain_importers(case, tmp):
    """fmpy simulate_ssp and libcosimpy on the SSP of the native FMUs at its step."""
    from fmpy.ssp.simulation import simulate_ssp
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    model = fit(case)
    pl, prof = Platform(L=model.scaling_length), run_up()
    h_c = critical_step(model, pl, "jacobi-importer")
    h = plain_importer_step(model, pl)
    par = platform_parameters(pl, prof)
    d = Path(tmp) / f"plain_{case}"
    soil = build_soil_fmu(model, d / "SoilImpedance.fmu", backend="native", default_step=h)
    rotor = build_rotor_fmu(model.dofs, d / "RotorPlatform.fmu", par, backend="native",
                            default_step=h)
    ssp = write_ssp(d / "system.ssp", soil, rotor, model.dofs, par, T_END, step_size=h)
    assert recommended_step(ssp) == h
    ref = converged_reference(model, pl, prof, h).run
    scale = np.array([1.0, 1.0, model.scaling_length])  # ports -> w, u, phiL
    nsteps = round(T_END / h)

    def errors(q):  # q: (steps, 3) in w, u, phiL at t_1 .. t_N
        m = min(len(q), len(ref.q) - 1)
        peak = np.abs(ref.q).max(axis=0)
        hist = np.abs(q[:m] - ref.q[1:m + 1]).max(axis=0) / peak
        pk = np.abs(np.abs(q[:m]).max(axis=0) - peak) / peak
        return hist, pk

    rows = []
    t0 = time.perf_counter()
    res = simulate_ssp(str(ssp), stop_time=T_END, step_size=h)
    tf = time.perf_counter() - t0
    qf = np.column_stack([res[f"platform.{p}"] for p in PORTS]) * scale  # t_1 .. t_N
    rows.append(("fmpy simulate_ssp", tf, *errors(qf)))
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(extract_ssp(ssp, d / "ssp")),
                                      step_size=int(round(h * 1e9)))
    obs = CosimObserver.create_time_series(buffer_size=nsteps + 10)
    ex.add_observer(obs)
    idx = ex.slave_index_from_instance_name("platform")
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    for p in PORTS:
        obs.start_time_series(idx, value_reference=refs[p],
                              variable_type=CosimVariableType.REAL)
    t0 = time.perf_counter()
    ex.step(nsteps)
    tl = time.perf_counter() - t0
    ql = np.column_stack([np.asarray(obs.time_series_real_samples(
        idx, refs[p], 1, nsteps)[2]) for p in PORTS]) * scale  # t_1 .. t_N
    rows.append(("libcosimpy", tl, *errors(ql)))
    return {"h_c": h_c, "h": h, "rows": rows, "steps": nsteps}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="native rows only, no plain importers")
    args = ap.parse_args()
    model = fit("stratum")
    backends = ["native"] if args.quick else ["native", "python"]
    with tempfile.TemporaryDirectory() as tmp:
        model_json = Path(tmp) / "stratum.json"
        model.to_json(model_json)
        loops, fmus = {}, {}
        for be in backends:
            algs = ["ecp", "jacobi", "jacobi-importer"] + (
                ["gauss-seidel", "splitting"] if be == "native" else [])
            soil, rotor, rows = loop_times(model, be, tmp, algs)
            fmus[be] = (soil, rotor)
            loops[be] = dict(rows)
        print(f"1. cost per FMI call of an ecp step [us] (stratum model, {model.n_states} "
              "soil states)")
        costs = {be: call_costs(*fmus[be]) for be in backends}
        head = "".join(f"{be + ' (Port)':>16}{be + ' (addr)':>16}" for be in backends)
        print(f"   {'call':<36}{head}")
        for name in costs["native"]:
            cells = "".join(f"{costs[be][name][0]:16.2f}{costs[be][name][1]:16.2f}"
                            for be in backends)
            print(f"   {name:<36}{cells}")
        print(f"\n2. exchange loop of the 250 s run-up at h = {H * 1e3:g} ms "
              f"({round(T_END / H)} steps) [s]")
        print(f"   {'algorithm':<36}" + "".join(f"{be:>12}" for be in backends))
        for name in loops["native"]:
            print(f"   {name:<36}" + "".join(
                f"{loops[be][name]:12.2f}" if name in loops[be] else f"{'-':>12}"
                for be in backends))
        cmd = command_times(model_json, tmp)
        print("\n3. whole commands (fresh processes, FMUs built by the command) [s]")
        print(f"   cosim simulate --mode monolithic {cmd['monolithic']:8.2f}")
        print(f"   cosim simulate --mode cosim      {cmd['cosim']:8.2f}   ratio "
              f"{cmd['cosim'] / cmd['monolithic']:.2f}")
        if args.quick:
            return
        print("\n4. plain importers (Jacobi, zero-order hold) on the native FMUs at the "
              "SSP's step, 250 s run-up; errors against the converged reference (w, u, phiL)")
        for case in datasets.PAPER_CASES:
            r = plain_importers(case, tmp)
            print(f"   {case}: stable up to {r['h_c'] * 1e3:.3g} ms, SSP step "
                  f"{r['h'] * 1e3:g} ms ({r['steps']} steps)")
            for name, sec, hist, pk in r["rows"]:
                print(f"     {name:<20} {sec:7.1f} s   history error "
                      + " / ".join(f"{x:.1e}" for x in hist) + "   peak error "
                      + " / ".join(f"{x:.1e}" for x in pk))


if __name__ == "__main__":
    main()
