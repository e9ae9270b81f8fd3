"""Benchmark: wall time of the paper's 250 s run-up at h = 1 ms (250,000 exchanges).

Reproduce:  python bench/cosim_speed.py
            python bench/cosim_speed.py --baseline-t-end 250   (full runs of the baselines)

Same FMUs (stratum case, vector-fitted soil model) and the same step for: our master with
each algorithm, fmpy's ``simulate_ssp`` and libcosimpy on the SSP of the two FMUs (both
Jacobi with zero-order hold), and the monolithic reference.  At h = 1 ms the Jacobi-type
schemes diverge on this soil (``cosim stability``); to time them like for like, every
co-simulation row runs a platform FMU built with zero unbalance (the coupled state stays
exactly zero, the FMUs do the same arithmetic), and the default algorithm is timed a second
time on the real run-up; ``iterative``, whose cost is its iteration count, only on the
real run-up.  fmpy and libcosim run ``--baseline-t-end`` seconds of simulated
time (projected to 250 s).  Printed: wall time, microseconds per exchange, the projected
time of the full 250,000 steps, and the speed-up over fmpy's ``simulate_ssp``, the baseline
measured in the same run.  ``--profile`` splits one step of the default algorithm into
its FMI calls: where the time goes.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.master import ALGORITHMS, CosimDiverged, platform_parameters, simulate_cosim
from cosim.monolithic import simulate_monolithic
from cosim.ssp import extract_ssp, write_ssp
from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table
from ssi_kernel.platform import Platform
from ssi_kernel.speed import run_up

H = 1e-3
T_END = 250.0


def time_fmpy(ssp, t_end):
    from fmpy.ssp.simulation import simulate_ssp

    t0 = time.perf_counter()
    simulate_ssp(str(ssp), stop_time=t_end, step_size=H)
    return time.perf_counter() - t0


def time_libcosim(ssp, tmp, t_end):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(extract_ssp(ssp, Path(tmp) / "ssp")),
                                      step_size=int(round(H * 1e9)))
    t0 = time.perf_counter()
    ex.step(int(round(t_end / H)))
    return time.perf_counter() - t0


def profile_calls(soil, rotor, model):
    """Cost of each FMI call of one ECP step, measured separately."""
    from cosim.fmi import Slave
    from cosim.master.fmu_sides import FMUPlatform, FMUSoil

    n = model.n_dofs
    with Slave(soil, "soil") as s, Slave(rotor, "platform") as p:
        s.initialize(0.0, {"interface_step": H})
        p.initialize(0.0, {"coupling": 1})
        S, P = FMUSoil(s, model.dofs), FMUPlatform(p, model.dofs)
        u, e = np.zeros(4 * n), np.zeros(3 * n)
        calls = [("soil getReal (f, m, dm, pf)", S.outputs), ("soil setReal (q, v, a, j)",
                                                             lambda: S.set_inputs(u)),
                 ("soil doStep", lambda: S.do_step(H)),
                 ("platform setReal (pf)", lambda: P.set_projection(e)),
                 ("platform doStep", lambda: P.do_step(H)),
                 ("platform getReal (q, v, fr, pv)", P.outputs)]
        print("\ncost of the FMI calls of one step of the default algorithm (20,000 calls each):")
        total = 0.0
        for name, f in calls:
            t0 = time.perf_counter()
            for _ in range(20000):
                f()
            us = (time.perf_counter() - t0) / 20000 * 1e6
            total += us
            print(f"  {name:<34} {us:6.2f} us")
        print(f"  {'sum':<34} {total:6.2f} us")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-t-end", type=float, default=20.0,
                    help="simulated seconds for fmpy and libcosim (projected to 250 s)")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    ds = datasets.get("stratum")
    model = fit_table(ds.load(), FitOptions(method="vf", order=ds.paper_order),
                      **ds.conversion).model
    pl = Platform()
    prof = run_up(1.0, 180.0, T_END)
    nsteps = round(T_END / H)
    with tempfile.TemporaryDirectory() as tmp:
        soil = build_soil_fmu(model, Path(tmp) / "SoilImpedance.fmu")
        rotor = build_rotor_fmu(model.dofs, Path(tmp) / "RotorPlatform.fmu",
                                platform_parameters(pl, prof))
        quiet_pl = Platform(e_r=0.0)
        quiet = build_rotor_fmu(model.dofs, Path(tmp) / "quiet" / "RotorPlatform.fmu",
                                platform_parameters(quiet_pl, prof))
        ssp = write_ssp(Path(tmp) / "system.ssp", soil, quiet, model.dofs,
                        platform_parameters(quiet_pl, prof), T_END)
        rows = []
        tb = time_fmpy(ssp, args.baseline_t_end)
        steps_b = round(args.baseline_t_end / H)
        fmpy_us = tb / steps_b * 1e6
        rows.append(("fmpy simulate_ssp (Jacobi, ZOH)", tb, steps_b))
        tl = time_libcosim(ssp, tmp, args.baseline_t_end)
        rows.append(("libcosimpy (Jacobi, ZOH)", tl, steps_b))
        for alg in ALGORITHMS:
            if alg == "iterative":
                # its cost depends on the iteration count, which at rest is one evaluation
                # per step: timed on the real run-up (stable at this step)
                try:
                    r = simulate_cosim(soil, rotor, pl, prof, H, algorithm=alg)
                    rows.append((f"ours: {alg}, real run-up", r.seconds, nsteps))
                except CosimDiverged as exc:
                    rows.append((f"ours: {alg}, real run-up (diverged)", float("nan"),
                                 round(exc.time / H)))
                continue
            r = simulate_cosim(soil, quiet, quiet_pl, prof, H, algorithm=alg)
            rows.append((f"ours: {alg}", r.seconds, nsteps))
        try:
            r = simulate_cosim(soil, rotor, pl, prof, H)
            rows.append(("ours: ecp, real run-up", r.seconds, nsteps))
        except CosimDiverged as exc:
            rows.append(("ours: ecp, real run-up (diverged)", float("nan"),
                         round(exc.time / H)))
        t0 = time.perf_counter()
        simulate_monolithic(model, pl, prof, H)
        rows.append(("monolithic reference", time.perf_counter() - t0, nsteps))
        print(f"250 s run-up at h = {H * 1e3:g} ms ({nsteps} exchanges), stratum model, "
              f"{model.n_states} soil states")
        print(f"{'':<34} {'wall [s]':>9} {'steps':>8} {'us/step':>8} {'250 s [s]':>9} "
              f"{'vs fmpy':>8}")
        for name, sec, steps in rows:
            if np.isnan(sec):
                print(f"{name:<34} {'-':>9} {steps:>8} {'-':>8} {'-':>9} {'-':>8}")
                continue
            us = sec / steps * 1e6
            print(f"{name:<34} {sec:9.2f} {steps:>8} {us:8.1f} {us * nsteps / 1e6:9.1f} "
                  f"{fmpy_us / us:8.1f}x")
        if args.profile:
            profile_calls(soil, rotor, model)


if __name__ == "__main__":
    main()
