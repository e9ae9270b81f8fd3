"""The six-DOF study: what the paper's planar formulation cannot ask.

The paper's 3x3 group in six DOFs (the built-in BEM-FEM datasets ``halfspace-6dof`` and
``stratum-6dof``) under the paper's platform with its rotor moved off the centre and its
axis turned (:func:`study_platform`), so that every DOF responds (or a user's platform
file: ``cosim run --platform FILE``).  Per case
:func:`run_study6` fits the table (the default fit; its response check on this platform),
builds the modal tables of the coupled system, the Campbell diagram of a spinning rotor
(the rotor's polar inertia :data:`CAMPBELL_POLAR`: the modes against the rotor speed, the
critical speeds), runs the monolithic run-up of eq. (21) (the spin left out, as in the
paper, so that the FMUs run it too) and, for the first case, co-simulates the six-DOF
FMUs against the converged monolithic reference.  :func:`six_dof_section` is its part of
the HTML report.
"""

from __future__ import annotations

import dataclasses
import html
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, FitResult, fit_table
from ssi_kernel.constants import PORT_OF_DOF, SCALED_ROTATIONS
from ssi_kernel.rigid_platform import RigidPlatform
from ssi_kernel.speed import SpeedProfile, run_up

from .campbell import Campbell, campbell
from .modal import ModalTable, modal_tables, write_tables_csv
from .monolithic import simulate_monolithic
from .phases import phase
from .results import ResultWriter, RunResult, physical
from .study import COSIMULATION, REFERENCE_TOL, RUN_UP

#: the six-DOF cases (built-in datasets)
CASES6 = ("halfspace-6dof", "stratum-6dof")
#: the rotor's centre [m] from B and its spin axis in the study: 1 m off the centre along
#: x, 0.5 m along y, at the paper's height; the axis turned 30 degrees about z
STUDY_ROTOR_POSITION = (1.0, 0.5, 5.0)
STUDY_ROTOR_AXIS = (-math.sin(math.radians(30.0)), math.cos(math.radians(30.0)), 0.0)
#: the rotor's polar inertia [kg m^2] of the Campbell diagram: its own inertia about its
#: axis (the paper's J_r - m_r h_r^2 = 46000 kg m^2, the whole rotor spinning)
CAMPBELL_POLAR = 46000.0
#: the co-simulation's step [s]: the planar study's, whose target is 1e-5 of the peaks
COSIM_STEP6 = 1e-3


def study_platform(polar_inertia: float = 0.0) -> RigidPlatform:
    """The paper's platform (:meth:`RigidPlatform.paper`) with the rotor at
    :data:`STUDY_ROTOR_POSITION`, its axis along :data:`STUDY_ROTOR_AXIS` and the polar
    inertia ``polar_inertia`` [kg m^2]."""
    p = RigidPlatform.paper().with_rotor(STUDY_ROTOR_POSITION, STUDY_ROTOR_AXIS)
    return dataclasses.replace(p, rotor=dataclasses.replace(p.rotor,
                                                            polar_inertia=polar_inertia))


def physical_peaks(run: RunResult, L: float) -> dict:
    """Peaks by physical DOF: ``ux, uy, uz`` [m], ``rx, ry, rz`` [rad] (``rxL / L``)."""
    return dict(physical(d, run.peaks[d], L)[:2] for d in run.dofs)


@dataclass
class Case6:
    case: str
    description: str
    fit: FitResult
    tables: list[ModalTable]
    campbell: Campbell
    run: RunResult
    peaks: dict  # physical DOF -> peak [m, rad]
    seconds: dict
    cosim: dict = field(default_factory=dict)


@dataclass
class Study6:
    cases: dict
    platform: RigidPlatform  # of the run-up and the FMUs (no spin)
    profile: SpeedProfile
    step: float
    seconds: float = 0.0
    polar_inertia: float = CAMPBELL_POLAR  # of the Campbell diagram [kg m^2]
    source: str = ""  # where the platform came from (a file), empty: the study's own


def run_study6(outdir: Path | None = None, *, step: float = 1e-3, output_step: float = 5e-3,
               cases=CASES6, profile: SpeedProfile | None = None, cosim: bool = True,
               backend: str = "auto", platform: RigidPlatform | None = None,
               source: str = "", log=print) -> Study6:
    """Fit, modes, Campbell diagram and run-up of every six-DOF case (module docstring);
    with ``cosim`` (and ``outdir``) the first case's FMUs co-simulated at
    :data:`COSIM_STEP6` against the converged reference.

    ``platform`` (default :func:`study_platform`; ``source`` names where it came from)
    is the platform of every part; its rotor's polar inertia, if any, that of the Campbell
    diagram (else :data:`CAMPBELL_POLAR`), the run-up and the FMUs taking the rotor
    without the spin, as the paper does."""
    t_start = time.perf_counter()
    given = platform or study_platform()
    polar = given.rotor.polar_inertia or CAMPBELL_POLAR
    platform = dataclasses.replace(given, rotor=dataclasses.replace(given.rotor,
                                                                    polar_inertia=0.0))
    spinning = dataclasses.replace(given, rotor=dataclasses.replace(given.rotor,
                                                                    polar_inertia=polar))
    profile = profile or run_up()
    out = {}
    for case in cases:
        ds = datasets.get(case)
        t0 = time.perf_counter()
        opts = FitOptions(platform=platform, operating_speed=float(profile.max_speed()))
        with phase(f"{case}: fit"):
            fit = fit_table(ds.load(), opts, **ds.conversion)
        t1 = time.perf_counter()
        model = fit.model
        L = model.scaling_length
        sp = platform.scaled(L)
        with phase(f"{case}: modal tables and Campbell diagram"):
            tables = modal_tables(model, sp)
            cb = campbell(model, spinning.scaled(L), np.linspace(0.0, 200.0, 201))
        t2 = time.perf_counter()
        writer = (ResultWriter(Path(outdir) / f"{case}_monolithic.csv", model.dofs,
                               scaling_length=L) if outdir is not None else None)
        with phase(f"{case}: {RUN_UP}"):
            run = simulate_monolithic(model, sp, profile, step, output_step=output_step,
                                      writer=writer)  # the solver enters the writer
        t3 = time.perf_counter()
        c = Case6(case, ds.description, fit, tables, cb, run, physical_peaks(run, L),
                  {"fit": t1 - t0, "modes": t2 - t1, "monolithic": t3 - t2})
        out[case] = c
        with phase(f"{case}: response check"):
            check = fit.response_check()
        log(f"  {case:<15} fit {t1 - t0:5.1f} s, run-up {t3 - t2:5.2f} s: "
            + ", ".join(f"{d} {v:.3e}" for d, v in c.peaks.items())
            + "; response check " + " ".join(f"{d} {v['peak_deviation']:+.1%}"
                                              for d, v in check.items()))
    study = Study6(out, platform, profile, step, polar_inertia=polar, source=source)
    if cosim and outdir is not None and out:
        _cosimulate6(next(iter(out.values())), platform, profile, Path(outdir), log,
                     backend)
    study.seconds = time.perf_counter() - t_start
    return study


def _cosimulate6(c: Case6, platform, profile, outdir: Path, log, backend: str) -> None:
    """The six-DOF FMUs of ``c``'s model (``backend``, both) under
    ``outdir/fmus/<case>/``, co-simulated with the default algorithm at
    :data:`COSIM_STEP6`, against the converged reference on the same grid."""
    from .fmubuild import build_pair, resolve_backend
    from .master import DEFAULT_ALGORITHM, simulate_cosim
    from .reference import converged_reference, history_errors

    model = c.fit.model
    L = model.scaling_length
    sp = platform.scaled(L)
    h = COSIM_STEP6
    d = outdir / "fmus" / c.case
    backend, _ = resolve_backend(backend)
    with phase(f"{c.case}: FMUs"):
        soil, rotor, _ = build_pair(model, sp, profile, d, backend)
    with phase(f"{c.case}: {COSIMULATION}"), \
            ResultWriter(outdir / f"{c.case}_cosim.csv", model.dofs, scaling_length=L) as w:
        r = simulate_cosim(soil, rotor, sp, profile, h, output_step=h, writer=w)
    with phase(f"{c.case}: converged reference"):
        ref = converged_reference(model, sp, profile, h, tol=REFERENCE_TOL)
    errors = history_errors(r.run, ref.run)
    c.cosim = {"algorithm": DEFAULT_ALGORITHM, "step": h, "seconds": r.seconds,
               "us_per_step": r.seconds / round(profile.t_end / h) * 1e6,
               "peak_errors": {PORT_OF_DOF[k]: v[0] for k, v in errors.items()},
               "history_errors": {PORT_OF_DOF[k]: v[1] for k, v in errors.items()},
               "reference_step": ref.step,
               "reference_error": max(ref.error.values()),
               "energy_residual_J": r.energy_residual, "rotor_work_J": r.rotor_work,
               "backend": backend, "fmus": str(d)}
    log(f"  {c.case:<15} co-simulation ({DEFAULT_ALGORITHM}, h = {h:g} s) {r.seconds:5.1f} s: "
        "history errors " + ", ".join(f"{k} {v:.1e}" for k, v in
                                      c.cosim["history_errors"].items()))


# ---------------------------------------------------------------------------- report
def _figure_envelopes(c: Case6, path: Path) -> None:
    from .report import _plt

    plt = _plt()
    run, L = c.run, c.fit.model.scaling_length
    fig, axes = plt.subplots(2, 1, figsize=(8.5, 5.6), sharex=True)
    e = run.envelope
    for d in run.dofs:
        rot = d in SCALED_ROTATIONS
        ax = axes[1 if rot else 0]
        ax.plot(e["omega_r"], e["env"][:, run.dofs.index(d)] / (L if rot else 1.0),
                label=PORT_OF_DOF[d], lw=1.1)
    axes[0].set_ylabel("translation envelope [m]")
    axes[1].set_ylabel("rotation envelope [rad]")
    axes[1].set_xlabel("rotor speed omega_r [rad/s] (run-up, eq. 21)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=3)
    fig.suptitle(f"{c.case}: max |q| per 0.5 s window, every DOF")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _figure_spectra(c: Case6, path: Path) -> None:
    """Amplitude spectra of the run-up per DOF (semi-log), translations and rotations."""
    from .report import _plt
    from .spectra import amplitude_spectrum

    plt = _plt()
    run, L = c.run, c.fit.model.scaling_length
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.6))
    for d in run.dofs:
        rot = d in SCALED_ROTATIONS
        f, a = amplitude_spectrum(run.t, run.column(d) / (L if rot else 1.0))
        w = 2 * np.pi * f  # rad/s, as every other axis of the report
        m = (w > 0) & (w <= 250)
        axes[1 if rot else 0].semilogy(w[m], a[m], lw=0.7, label=PORT_OF_DOF[d])
    axes[0].set_ylabel("amplitude [m]")
    axes[1].set_ylabel("amplitude [rad]")
    for ax in axes:
        ax.set_xlabel("Omega [rad/s]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, ncol=3)
    fig.suptitle(f"{c.case}: amplitude spectra of the run-up, every DOF (semi-log)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def six_dof_section(study: Study6, outdir: Path) -> str:
    """Write the six-DOF figures, models, modal and Campbell CSVs into ``outdir`` and return
    the report's HTML section."""
    from .report import _img, _markdown_table_html, _response_table

    outdir = Path(outdir)
    rot = study.platform.rotor
    turned = math.degrees(math.atan2(-rot.axis[0], rot.axis[1]))
    where = (f"under the platform of {html.escape(study.source)} (rotor's centre at "
             if study.source else "under the paper's platform with the rotor's centre at ")
    h = ["<h2 id='six-dof'>Six degrees of freedom: the rotor off the centre, its axis "
         "turned</h2>",
         "<p>The paper's group in six DOFs (the BEM-FEM datasets with the y pair and torsion) "
         f"{where}{list(rot.body.centre)} m "
         f"from the cap centre and its spin axis along [{rot.axis[0]:.3f}, {rot.axis[1]:.3f}, 0] "
         f"(turned {turned:.3g} degrees about z){')' if study.source else ''}, so that every "
         "DOF responds; the default fit (order "
         "auto, relative weighting), its response check on this platform, the modes, the "
         f"Campbell diagram of the rotor spinning with J_p = {study.polar_inertia:g} kg m^2 "
         "(its own inertia about its axis), and the run-up of eq. (21) without the spin, as "
         f"in the paper ({html.escape(study.profile.describe())}, exact recursion at "
         f"h = {study.step:g} s). Rotations in rad.</p>"]
    dofs = ["ux", "uy", "uz", "rx", "ry", "rz"]
    h.append("<table><tr><th>case</th>" + "".join(f"<th>{d}</th>" for d in dofs)
             + "<th>critical speeds with spin [rad/s]</th></tr>")
    for case, c in study.cases.items():
        crit = ", ".join(f"{w:.1f}" for w, _ in c.campbell.critical) or "none"
        h.append(f"<tr><td class=l>{html.escape(case)}</td>"
                 + "".join(f"<td>{c.peaks[d]:.3e}</td>" for d in dofs)
                 + f"<td class=l>{crit}</td></tr>")
    h.append("</table>")
    for case, c in study.cases.items():
        c.fit.model.to_json(outdir / f"{case}_model.json")
        write_tables_csv(c.tables, outdir / f"{case}_modal.csv")
        c.campbell.to_csv(outdir / f"campbell_{case}.csv")
        fig_c = outdir / f"campbell_{case}.png"
        c.campbell.plot(fig_c, f"{case}: modes against the rotor speed (J_p = "
                        f"{study.polar_inertia:g} kg m^2)")
        fig_e = outdir / f"envelope_{case}.png"
        _figure_envelopes(c, fig_e)
        fig_s = outdir / f"spectra_{case}.png"
        _figure_spectra(c, fig_s)
        h.append(f"<h3>{html.escape(case)}: {html.escape(c.description)}</h3>")
        h.append(_img(fig_e) + _img(fig_s) + _img(fig_c))
        h.append("<p>Response check of the fit (the steady-state unbalance response of this "
                 "platform from the model against the table's):</p>"
                 + _response_table(c.fit.response_check()))
        if c.cosim:
            cs = c.cosim
            h.append(f"<p>Co-simulation of the six-DOF FMUs ({html.escape(cs['backend'])}), "
                     f"{cs['algorithm']} at h = {cs['step']:g} s, {cs['seconds']:.1f} s "
                     f"({cs['us_per_step']:.0f} us per step), against the converged monolithic "
                     f"reference (h_ref = {cs['reference_step']:.3g} s, its own error "
                     f"{cs['reference_error']:.1e}): largest history error over the run, "
                     "relative to each DOF's peak: "
                     + ", ".join(f"{k} {v:.1e}" for k, v in cs["history_errors"].items())
                     + f"; interface energy residual {cs['energy_residual_J']:.2e} J of "
                     f"{cs['rotor_work_J']:.3g} J rotor work.</p>")
        for t in c.tables:
            h.append(_markdown_table_html(t.markdown()))
    return "\n".join(h)


def steady_peaks(c: Case6, source: str = "table") -> dict:
    """The steady-state unbalance response's peaks up to the run-up's top speed (the
    response check's), straight from the table (``source="table"``) or from the fitted
    model (``"model"``), by physical DOF [m, rad]."""
    L = c.fit.model.scaling_length
    return dict(physical(d, v.get("operating", v)[f"peak_{source}"], L)[:2]
                for d, v in c.fit.response_check().items())


def summary6(study: Study6) -> dict:
    """The six-DOF study's numbers for ``summary_6dof.json``."""
    return {case: {"peaks_m_rad": c.peaks,
                   "steady_state_from_table_peaks_m_rad": steady_peaks(c, "table"),
                   "steady_state_from_model_peaks_m_rad": steady_peaks(c, "model"),
                   "critical_speeds_rad_s": [w for w, _ in c.campbell.critical],
                   "response_check": {d: v["peak_deviation"]
                                      for d, v in c.fit.response_check().items()},
                   "cosim": {k: v for k, v in c.cosim.items() if k != "fmus"},
                   "seconds": c.seconds,
                   "platform": {"file": study.source or None, **study.platform.to_dict()},
                   "campbell_polar_inertia_kg_m2": study.polar_inertia}
            for case, c in study.cases.items()}
