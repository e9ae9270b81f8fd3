"""Benchmark: the FMUs in third-party hosts at the declared step, against the converged
reference.

Reproduce:  python bench/hosts.py                       (both paper tables, every host
                                                         found; about 1 h, fmpy dominates)
            python bench/hosts.py --cases stratum --hosts libcosim omsimulator
            python bench/hosts.py --stop-time 20        (a shorter run, for a quick look)
            python bench/hosts.py --cases halfspace-6dof --hosts omsimulator fmusim cosim
                                                        (six DOFs: the six-DOF study's
                                                         platform, cosim.study6)

For each built-in paper table (``--cases``; the six-DOF tables ``halfspace-6dof``,
``stratum-6dof`` on the six-DOF study's platform, the rotor off the centre and turned) the
default fit is built into native FMUs and an SSP exactly as ``cosim build-fmus`` does; the
step declared there (``cosim.accuracy.accurate_step``: peaks within 1 %) is what every
host runs:

* ``fmpy``: ``fmpy.ssp.simulation.simulate_ssp`` on the SSP (Jacobi, zero-order hold);
* ``libcosim``: ``libcosimpy`` on the unpacked SSP (libcosim's fixed-step Jacobi);
* ``omsimulator``: OMSimulator on the SSP (its fixed-step master ``oms-ma`` from the SSP's
  annotation), through a Lua script that records the platform only, every output step;
* ``omsimulator-extrapolated``: the same with ``--inputExtrapolation=true`` (a predictor
  step, rollback, and the step again with the inputs' first derivatives, which the soil
  takes as its motion's rate terms), at the *stable* step (10 times the declared one);
* ``fmusim``: the Reference FMUs' ``fmusim`` cannot couple two FMUs nor read an SSP: it
  runs the platform FMU alone (no soil) at constant speed, in co-simulation at the
  declared step and in model exchange (its CVODE), against the closed form
  ``q = Re(J^-1 F (1 + i W t - e^(i W t))) / W^2`` (six DOFs: J the 6 x 6 mass matrix);
* ``cosim``: our own master, the energy-conserving coupling at 1 ms, for comparison.

Per host and DOF: the peak error ``| max|q| - max|q_ref| | / max|q_ref|`` and the history
error ``max |q - q_ref| / max|q_ref|`` on the 1 ms output grid, and the wall time.  The
reference is ``cosim.reference.converged_reference`` (the monolithic exact recursion at a
step where the rotor force's representation is converged to 1e-10), which shares nothing
with the coupling.  Hosts are looked up on the PATH and in ``$SSI_HOSTS`` (``fmusim``,
``OMSimulator``; e.g. ``/work/hosts/fmusim:/work/hosts/omsimulator/bin``).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

import numpy as np

from cosim.accuracy import accurate_step
from cosim.fmubuild import build_rotor_fmu, build_soil_fmu, soil_scales
from cosim.master import platform_parameters, simulate_cosim
from cosim.reference import converged_reference
from cosim.ssp import extract_ssp, write_ssp
from cosim.study6 import CASES6, study_platform
from soil_fmu import datasets
from soil_fmu.fitting import fit_table
from ssi_kernel.constants import PORT_OF_DOF, SCALED_ROTATIONS
from ssi_kernel.platform import Platform
from ssi_kernel.speed import SpeedProfile, run_up

OUTPUT_STEP = 1e-3
HOSTS = ("fmpy", "libcosim", "omsimulator", "omsimulator-extrapolated", "fmusim", "cosim")


def find_host(name: str) -> str | None:
    extra = os.environ.get("SSI_HOSTS", "")
    return shutil.which(name, path=os.pathsep.join(filter(None, [extra,
                                                                  os.environ.get("PATH")])))


def host_version(exe: str) -> str:
    res = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=60)
    return (res.stdout or res.stderr).strip().splitlines()[0]


def errors(t, q, ref, grid: float = OUTPUT_STEP) -> dict:
    """Peak and history errors per DOF of ``q`` (rows at times ``t``) against the
    reference run on the grid ``k grid``: each row is compared with the reference's row at
    its own time, and its peak with the reference's over the same rows (a host whose rows
    are not on the output grid, as OMSimulator's, is compared on the step grid; a host that
    records every step, as fmpy does, on the rows that fall on the grid)."""
    t = np.asarray(t)
    k = np.rint(t / grid).astype(int)
    keep = (k >= 0) & (k < len(ref.t)) & (np.abs(t - k * grid) < 1e-3 * grid)
    points = min(len(t), round((t.max() - t.min()) / grid) + 1)  # grid points in its span
    if keep.sum() < 0.9 * points:
        raise RuntimeError(f"only {keep.sum()} of {len(t)} rows on the reference's grid")
    out = {}
    for i, d in enumerate(ref.dofs):
        r = ref.q[k[keep], i]
        peak = np.abs(r).max()
        out[PORT_OF_DOF[d]] = (float(abs(np.abs(q[keep, i]).max() - peak) / peak),
                               float(np.abs(q[keep, i] - r).max() / peak))
    return out


def to_ports(q, model):
    """Physical ports (phi, rx .. rz [rad]) -> the model's DOFs (phiL = L phi, rxL ...)."""
    s = np.array([model.scaling_length if d in SCALED_ROTATIONS else 1.0
                  for d in model.dofs])
    return np.asarray(q) * s


def run_fmpy(ssp, h, t_end, model):
    from fmpy.ssp.simulation import simulate_ssp

    res = simulate_ssp(str(ssp), stop_time=t_end, step_size=h)
    ports = [PORT_OF_DOF[d] for d in model.dofs]
    # a row at t holds the values after the step from t (fmpy records after stepping)
    q = np.column_stack([res[f"platform.{p}"] for p in ports])
    return res["time"] + h, to_ports(q, model)


def run_libcosim(ssp, h, t_end, model, workdir):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(extract_ssp(ssp, workdir / "lc")),
                                      step_size=int(round(h * 1e9)))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    idx = ex.slave_index_from_instance_name("platform")
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    vr = [refs[PORT_OF_DOF[d]] for d in model.dofs]
    m = round(OUTPUT_STEP / h)
    rows, times = [], []
    for k in range(1, round(t_end / OUTPUT_STEP) + 1):
        ex.step(m)
        rows.append(obs.last_real_values(idx, vr))
        times.append(k * OUTPUT_STEP)
    return np.array(times), to_ports(np.array(rows), model)


LUA = """model, status = oms_importFile("{ssp}")
oms_setTempDirectory("{tmp}")
oms_setStopTime(model, {t_end!r})
oms_setResultFile(model, "{csv}")
oms_setLoggingInterval(model, {out!r})
oms_removeSignalsFromResults(model, ".*")
oms_addSignalsToResults(model, ".*platform\\\\.({ports})$")
oms_instantiate(model)
oms_initialize(model)
oms_simulate(model)
oms_terminate(model)
oms_delete(model)
"""


def run_omsimulator(exe, ssp, t_end, model, workdir, extrapolate=False):
    ports = [PORT_OF_DOF[d] for d in model.dofs]
    out = workdir / "oms.csv"
    script = workdir / "run.lua"
    opt = 'oms_setCommandLineOption("--inputExtrapolation=true")\n' if extrapolate else ""
    script.write_text(opt + LUA.format(ssp=ssp, tmp=workdir, t_end=float(t_end), csv=out,
                                       out=OUTPUT_STEP, ports="|".join(ports)))
    out.unlink(missing_ok=True)
    res = subprocess.run([exe, str(script)], capture_output=True, text=True, cwd=workdir)
    if res.returncode != 0 or not out.exists():
        raise RuntimeError(f"OMSimulator failed: {res.stdout[-2000:]} {res.stderr[-2000:]}")
    with open(out, newline="") as f:
        reader = csv.reader(f)
        head = next(reader)
        cols = [next(i for i, c in enumerate(head) if c.endswith(f".platform.{p}"))
                for p in ports]
        last = {}
        for row in reader:  # two rows per point (before and after the exchange): the last
            last[float(row[0])] = [float(row[c]) for c in cols]
    t = np.array(sorted(last))
    return t, to_ports(np.array([last[x] for x in t]), model)


def run_fmusim(exe, rotor_fmu, h, platform, model, workdir):
    """The platform alone at constant speed W (no soil force) in fmusim, CS and ME,
    against the closed form; returns {interface: (error, seconds)}."""
    import dataclasses

    W, T = 50.0, 2.0
    # the FMU's ports are physical: the platform with L = 1
    pl1 = (platform.platform.scaled(1.0) if hasattr(platform, "platform")
           else dataclasses.replace(platform, L=1.0))
    J = pl1.mass_matrix(model.dofs)
    a = np.linalg.solve(J, pl1.harmonic_force(np.array([W]), model.dofs)[0])
    ports = [PORT_OF_DOF[d] for d in model.dofs]
    out = {}
    for iface in ("cs", "me"):
        csv_path = workdir / f"fmusim_{iface}.csv"
        cmd = [exe, "--interface-type", iface, "--output-interval", repr(h), "--stop-time",
               repr(T), "--start-value", "profile", "2", "--start-value", "omega0", repr(W),
               "--output-file", str(csv_path)]
        if iface == "me":
            cmd += ["--solver", "cvode"]
        t0 = time.perf_counter()
        res = subprocess.run(cmd + [str(rotor_fmu)], capture_output=True, text=True)
        secs = time.perf_counter() - t0
        if res.returncode != 0:
            out[iface] = (f"failed: {(res.stdout + res.stderr).strip()[-300:]}", secs)
            continue
        data = np.genfromtxt(csv_path, delimiter=",", names=True)
        t = data["time"]
        got = np.column_stack([data[p] for p in ports])
        exact = ((a[None] * (1 + 1j * W * t[:, None] - np.exp(1j * W * t[:, None])))
                 / W ** 2).real
        out[iface] = (float((np.abs(got - exact).max(axis=0) / np.abs(exact).max(axis=0))
                            .max()), secs)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["stratum", "halfspace"],
                    choices=datasets.PAPER_CASES + CASES6)
    ap.add_argument("--hosts", nargs="+", default=list(HOSTS), choices=HOSTS)
    ap.add_argument("--stop-time", type=float, default=None,
                    help="end of the run [s] (default: the paper's run-up, 250 s)")
    ap.add_argument("--json", default=None, help="also write the results here")
    args = ap.parse_args()

    results = {"date": date.today().isoformat(), "cases": {}}
    print(f"# hosts at the declared step, {results['date']}\n")
    versions = {}
    for case in args.cases:
        ds = datasets.get(case)
        model = fit_table(ds.load(), **ds.conversion).model
        pl = (study_platform().scaled(model.scaling_length) if case in CASES6
              else Platform(L=model.scaling_length))
        ports = [PORT_OF_DOF[d] for d in model.dofs]
        prof = run_up()
        t_end = args.stop_time or prof.t_end
        if args.stop_time:
            prof = SpeedProfile(prof.t, prof.omega, t_end)
        declared = accurate_step(model, pl, run_up())
        h = declared.h
        ref = converged_reference(model, pl, prof, OUTPUT_STEP).run
        fine = {}  # the reference on a host's step grid, when its rows are not on ours
        print(f"## {case}: default fit, declared step {h * 1e3:g} ms "
              f"({t_end / h:,.0f} steps for {t_end:g} s; stable step "
              f"{declared.h_stable * 1e3:g} ms); predicted peak errors "
              + ", ".join(f"{PORT_OF_DOF[d]} {100 * e:.2g} %"
                          for d, e in zip(declared.errors.dofs, declared.errors.error)))
        print(f"\n| host | step | wall time [s] | peak error {', '.join(ports)} | history "
              f"error {', '.join(ports)} |\n|---|---|---|---|---|")
        rows = {}
        with tempfile.TemporaryDirectory(prefix="hosts_") as tmp:
            tmp = Path(tmp)
            par = platform_parameters(pl, prof)
            soil = build_soil_fmu(model, tmp / "SoilImpedance.fmu", backend="native",
                                  default_step=h, scales=soil_scales(model, pl, prof))
            rotor = build_rotor_fmu(model.dofs, tmp / "RotorPlatform.fmu", par,
                                    backend="native", default_step=h)
            ssp = write_ssp(tmp / "system.ssp", soil, rotor, model.dofs, par, t_end,
                            step_size=h)
            for host in args.hosts:
                t0 = time.perf_counter()
                try:
                    if host == "fmpy":
                        import fmpy
                        versions[host] = f"fmpy {fmpy.__version__}"
                        t, q = run_fmpy(ssp, h, t_end, model)
                    elif host == "libcosim":
                        try:
                            import importlib.metadata as md
                            versions[host] = f"libcosimpy {md.version('libcosimpy')}"
                        except Exception:
                            print("| libcosim | - | - | not installed | |")
                            continue
                        t, q = run_libcosim(ssp, h, t_end, model, tmp)
                    elif host in ("omsimulator", "omsimulator-extrapolated"):
                        exe = find_host("OMSimulator")
                        if exe is None:
                            print("| OMSimulator | - | - | not found | |")
                            continue
                        extra = host.endswith("extrapolated")
                        versions[host] = host_version(exe) + (" --inputExtrapolation"
                                                              if extra else "")
                        path = ssp if not extra else write_ssp(
                            tmp / "stable.ssp", soil, rotor, model.dofs, par, t_end,
                            step_size=declared.h_stable)
                        t, q = run_omsimulator(exe, path, t_end, model, tmp, extra)
                    elif host == "fmusim":
                        exe = find_host("fmusim")
                        if exe is None:
                            print("| fmusim | - | - | not found | |")
                            continue
                        versions[host] = host_version(exe)
                        fs = run_fmusim(exe, rotor, h, pl, model, tmp)
                        rows[host] = {k: {"error": v[0], "seconds": v[1]} for k, v in fs.items()}
                        for k, (err, secs) in fs.items():
                            text = f"{err:.1e}" if isinstance(err, float) else err
                            print(f"| fmusim {k.upper()} (platform alone, closed form) | "
                                  f"{h * 1e3:g} ms | {secs:.1f} | history {text} | |")
                        continue
                    else:  # our master, energy-conserving coupling at 1 ms
                        versions[host] = "cosim master (ecp)"
                        r = simulate_cosim(soil, rotor, pl, prof, 1e-3, algorithm="ecp",
                                           output_step=OUTPUT_STEP).run
                        t, q = r.t, r.q
                except Exception as exc:  # a host failing is a result, not a crash
                    print(f"| {host} | {h * 1e3:g} ms | {time.perf_counter() - t0:.1f} | "
                          f"failed: {str(exc)[:200]} | |")
                    rows[host] = {"failed": str(exc)}
                    continue
                secs = time.perf_counter() - t0
                step = {"cosim": 1e-3, "omsimulator-extrapolated": declared.h_stable}.get(
                    host, h)
                # OMSimulator logs at the first step past each interval: its own step grid
                if host.startswith("omsim"):
                    if step not in fine:
                        fine[step] = converged_reference(model, pl, prof, step).run
                    e = errors(t, q, fine[step], step)
                else:
                    e = errors(t, q, ref)
                rows[host] = {"step": step, "seconds": secs, "errors": e}
                print(f"| {versions[host]} | {step * 1e3:g} ms | {secs:.1f} | "
                      + ", ".join(f"{100 * v[0]:.2g} %" for v in e.values()) + " | "
                      + ", ".join(f"{100 * v[1]:.2g} %" for v in e.values()) + " |",
                      flush=True)
        results["cases"][case] = {"declared_step": h, "stable_step": declared.h_stable,
                                  "predicted": dict(zip([PORT_OF_DOF[d] for d in model.dofs],
                                                        declared.errors.error.tolist())),
                                  "t_end": t_end, "hosts": rows}
        print()
    results["versions"] = versions
    print("hosts: " + "; ".join(f"{k}: {v}" for k, v in versions.items()))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
