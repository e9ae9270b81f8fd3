"""The paper's study: half-space against stratum on bedrock, fit, modes, run-up.

For each built-in paper case (:data:`soil_fmu.datasets.PAPER_CASES`) and each fit method
(the paper's ``Q^-1 P`` at the paper's orders, deflated and refitted; vector fitting at
the same orders, weighted by the paper's platform's response sensitivity — the study is
that platform's, and at the paper's orders this weighting puts the fit's accuracy where
its response looks; ``cosim fit`` defaults to the platform-independent relative
weighting), :func:`run_study` fits the table, builds the modal tables of the coupled
system, runs the monolithic run-up of eq. (21) and computes the steady-state response
straight from the table.  :mod:`cosim.report` turns the result into figures, CSV/JSON and
one self-contained HTML page.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, FitResult, fit_table
from ssi_kernel.platform import Platform
from ssi_kernel.speed import SpeedProfile, run_up

from .modal import ModalTable, modal_tables
from .monolithic import simulate_monolithic
from .phases import phase
from .results import ResultWriter, RunResult
from .spectra import steady_state_from_model, steady_state_from_table
from .stability import stability_map

#: the paper's run-up peaks [m] and where they occur (its section 6; docs/theory.md)
PAPER_PEAKS = {
    "halfspace": {"w": 4.0e-4, "u": 3.6e-4, "phiL": 4.5e-5},
    "stratum": {"w": 1.0e-4, "u": 4.6e-4, "phiL": 2.3e-5},
}
PAPER_NOTES = {
    "halfspace": "w: resonance near 163 rad/s (nu 8.7 %, M = 8); u: near 151 rad/s (nu 13 %)",
    "stratum": "w: no resonance; u: near 152 and 164 rad/s",
}
#: the names of the phases that are the study's simulations (cosim.phases; the rest is
#: fitting, analysis and reporting: bench/run_cost.py)
RUN_UP = "monolithic run-up"
COSIMULATION = "co-simulation"
#: the rotor force's representation error of the studies' converged references
#: (cosim.reference): their estimated errors are then 1.3e-10 of the peaks (the half-space,
#: 2026-12-25), 1e-4 of the co-simulation's at 1 ms, at a third of the cost of the default
#: 1e-10 (3e-12)
REFERENCE_TOL = 1e-8
#: the vector fits of the study are weighted by the study platform's response sensitivity
STUDY_WEIGHTING = "response"
METHOD_LABELS = {
    "pade": "Q^-1 P (paper), deflated + C/D refit",
    "vf": "vector fitting, passive, weighted by the platform's response",
}


@dataclass
class CaseMethod:
    case: str
    method: str
    fit: FitResult
    tables: list[ModalTable]
    run: RunResult
    steady_model: np.ndarray
    seconds: dict
    response: dict  # the response check of the fit (FitResult.response_check)
    cosim: dict = field(default_factory=dict)  # filled by the co-simulation part


@dataclass
class CaseResult:
    case: str
    description: str
    table_si: object
    steady_omega: np.ndarray
    steady_dofs: list[str]
    steady_amp: np.ndarray
    steady_omega_data: np.ndarray
    steady_amp_data: np.ndarray
    methods: dict[str, CaseMethod]

    def steady_peaks(self, omega_max: float) -> dict:
        m = self.steady_omega <= omega_max + 1e-9
        return {d: float(self.steady_amp[m, i].max()) for i, d in enumerate(self.steady_dofs)}


@dataclass
class StudyResult:
    cases: dict[str, CaseResult]
    platform: Platform
    profile: SpeedProfile
    step: float
    output_step: float
    seconds: float
    cosim_method: str | None = None  # which fit was co-simulated
    stability: dict = field(default_factory=dict)  # case -> StabilityMap
    six_dof: object = None  # cosim.study6.Study6, when run beside


def run_study(outdir: Path | None = None, *, step: float = 1e-3, output_step: float = 5e-3,
              methods=("pade", "vf"), cases=datasets.PAPER_CASES, platform: Platform | None =
              None, profile: SpeedProfile | None = None, cosim: str | None = "vf",
              log=print, backend: str = "auto") -> StudyResult:
    """Fit, modal tables and monolithic run-up for every case and method; with ``cosim``
    (a method name), also the FMUs of that fit (``backend``: native, python or auto),
    their co-simulation with the default algorithm at the same step, and the stability
    map of every algorithm."""
    t_start = time.perf_counter()
    platform = platform or Platform()
    profile = profile or run_up()
    out = {}
    for case in cases:
        ds = datasets.get(case)
        table = ds.load()
        si = table.to_si(**ds.conversion)
        om, dofs, amp, om_d, amp_d = steady_state_from_table(si, platform)
        res = CaseResult(case, ds.description, si, om, dofs, amp, om_d, amp_d, {})
        for method in methods:
            t0 = time.perf_counter()
            opts = FitOptions(method=method, order=ds.paper_order, scaling_length=platform.L,
                              refit_after_deflation=(method == "pade"), platform=platform,
                              weighting=STUDY_WEIGHTING,
                              operating_speed=float(profile.max_speed()))
            with phase(f"{case} {method}: fit"):
                fit = fit_table(table, opts, **ds.conversion)
            t1 = time.perf_counter()
            with phase(f"{case} {method}: modal tables"):
                tables = modal_tables(fit.model, platform)
            t2 = time.perf_counter()
            writer = None
            if outdir is not None:
                writer = ResultWriter(Path(outdir) / f"{case}_{method}_monolithic.csv",
                                      fit.model.dofs)
            with phase(f"{case} {method}: {RUN_UP}"):
                run = simulate_monolithic(fit.model, platform, profile, step,
                                          output_step=output_step, writer=writer)
            t3 = time.perf_counter()
            with phase(f"{case} {method}: steady state and response check"):
                steady = steady_state_from_model(fit.model, platform, om)
                check = fit.response_check()
            res.methods[method] = CaseMethod(case, method, fit, tables, run, steady,
                                             {"fit": t1 - t0, "modal": t2 - t1,
                                              "monolithic": t3 - t2}, check)
            log(f"  {case:<10} {method:<5} fit {t1 - t0:5.2f} s, run-up {t3 - t2:5.2f} s: "
                + ", ".join(f"{d} {run.peaks[d]:.3e} m" for d in run.dofs)
                + "; steady-state peaks against the table's "
                + " ".join(f"{d} {c['peak_deviation']:+.2%}" for d, c in check.items()))
        out[case] = res
    study = StudyResult(out, platform, profile, step, output_step, 0.0)
    if cosim is not None and outdir is not None:
        study.cosim_method = cosim
        for case, res in out.items():
            _cosimulate(res.methods[cosim], platform, profile, step, output_step,
                        Path(outdir), log, backend)
            with phase(f"{case}: stability map"):
                study.stability[case] = stability_map(res.methods[cosim].fit.model, platform)
    study.seconds = time.perf_counter() - t_start
    return study


def _cosimulate(cm: CaseMethod, platform, profile, step, output_step, outdir: Path, log,
                backend: str = "auto"):
    """FMUs of the fit under ``outdir/fmus/<case>/`` (``backend``: native, python or
    auto), co-simulation, errors."""
    from .accuracy import accurate_step
    from .fmubuild import build_pair, resolve_backend
    from .master import DEFAULT_ALGORITHM, simulate_cosim
    from .reference import converged_reference

    model = cm.fit.model
    d = outdir / "fmus" / cm.case
    backend, _ = resolve_backend(backend)
    with phase(f"{cm.case}: FMUs (accuracy analysis, build)"):
        h_plain = accurate_step(model, platform, profile).h or None
        soil, rotor, _ = build_pair(model, platform, profile, d, backend, h_plain)
    with phase(f"{cm.case}: {COSIMULATION}"), \
            ResultWriter(outdir / f"{cm.case}_{cm.method}_cosim.csv", model.dofs) as w:
        r = simulate_cosim(soil, rotor, platform, profile, step, output_step=output_step,
                           writer=w)
    # against the converged reference on the co-simulation's grid (cosim.reference)
    with phase(f"{cm.case}: converged reference"):
        reference = converged_reference(model, platform, profile, step, tol=REFERENCE_TOL)
    ref = reference.run
    every = round(output_step / step)
    errors, hist = {}, {}
    for i, d_ in enumerate(model.dofs):
        peak = float(np.abs(ref.q[:, i]).max())
        errors[d_] = abs(r.run.peaks[d_] - peak) / peak
        rows = ref.q[::every, i]
        n_out = min(len(rows), len(r.run.t))
        hist[d_] = float(np.abs(r.run.q[:n_out, i] - rows[:n_out]).max() / peak)
    cm.cosim = {"algorithm": DEFAULT_ALGORITHM, "step": step, "run": r.run,
                "peaks": r.run.peaks, "peak_errors": errors, "history_errors": hist,
                "seconds": r.seconds, "us_per_step": r.seconds / round(profile.t_end / step)
                * 1e6, "energy_residual_J": r.energy_residual, "rotor_work_J": r.rotor_work,
                "fmus": str(d), "backend": backend, "plain_importer_step": h_plain,
                "reference_step": reference.step,
                "reference_error": max(reference.error.values()),
                "reference_q": ref.q[::every], "reference_peaks":
                {d_: float(np.abs(ref.q[:, i]).max()) for i, d_ in enumerate(model.dofs)}}
    log(f"  {cm.case:<10} co-simulation ({DEFAULT_ALGORITHM}, h = {step:g} s) "
        f"{r.seconds:5.1f} s: peak errors " + ", ".join(f"{k} {v:.1e}" for k, v in
                                                        errors.items()))

