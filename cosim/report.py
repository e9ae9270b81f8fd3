"""Figures, CSV/JSON and a self-contained HTML report of the study (:mod:`cosim.study`)."""

from __future__ import annotations

import base64
import html
import json
import platform as _platform
import re
from pathlib import Path

import numpy as np

from soil_fmu.files import write_text_atomic
from soil_fmu.fitreport import format_report, plot_fit
from soil_fmu.passivity import passivity_problem
from ssi_kernel.constants import PAPER_PLATFORM

from .modal import write_tables_csv
from .spectra import amplitude_spectrum, envelope, plot_response_check
from .study import METHOD_LABELS, PAPER_NOTES, PAPER_PEAKS, StudyResult

DOF_LABEL = {"w": "w [m]", "u": "u [m]", "phiL": "phi L [m]"}
COLORS = {"pade": "tab:blue", "vf": "tab:red", "cosim": "tab:green"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(method: str, cm, short: bool = False) -> str:
    """The fit's name for a legend, flagged when its model is not passive."""
    name = method if short else METHOD_LABELS.get(method, method)
    return name + (" (NOT passive)" if passivity_problem(cm.fit.model) else "")


def run_envelope(run, dof: str):
    """``(t, omega_r, max |q|)`` per 0.5 s window of ``run`` for ``dof``, over every step
    of the solver (:class:`cosim.results.WindowMax`; from the output rows only for a run
    without it)."""
    if run.envelope is not None:
        e = run.envelope
        return e["t"], e["omega_r"], e["env"][:, run.dofs.index(dof)]
    return envelope(run.t, run.column(dof), run.omega_r, window=0.5)


def figure_histories(study: StudyResult, case: str, path: Path) -> None:
    """Time histories of the run-up as envelopes (max of |q| over every step in 0.5 s
    windows) of each fit, lines not blocks, so that both models stay visible over 250 s."""

    plt = _plt()
    res = study.cases[case]
    dofs = res.steady_dofs
    fig, axes = plt.subplots(len(dofs), 1, figsize=(10, 2.6 * len(dofs)), sharex=True)
    styles = ("-", "--", ":")
    for ax, d in zip(np.atleast_1d(axes), dofs):
        for k, (method, cm) in enumerate(res.methods.items()):
            r = cm.run
            tm, _, env = run_envelope(r, d)
            ax.plot(tm, env, styles[k % 3], lw=1.2, color=COLORS.get(method),
                    label=f"{_label(method, cm)} (peak {r.peaks[d]:.3g} m)")
        ax.set_ylabel(f"envelope of |{d}| [m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    fig.suptitle(f"{case}: {study.profile.describe()} (envelope over 0.5 s windows)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_spectra(study: StudyResult, case: str, path: Path) -> None:
    plt = _plt()
    res = study.cases[case]
    dofs = res.steady_dofs
    fig, axes = plt.subplots(1, len(dofs), figsize=(4.2 * len(dofs), 3.4))
    for ax, d in zip(np.atleast_1d(axes), dofs):
        for method, cm in res.methods.items():
            f, a = amplitude_spectrum(cm.run.t, cm.run.column(d))
            w = 2 * np.pi * f  # rad/s, like every other axis of the report
            m = (w > 0) & (w <= 250)
            ax.semilogy(w[m], a[m], lw=0.7, color=COLORS.get(method),
                        label=_label(method, cm, short=True))
        ax.set(xlabel="Omega [rad/s]", ylabel=f"amplitude of {DOF_LABEL[d]}", title=d)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(f"{case}: amplitude spectra of the run-up (semi-log, like Figs. 8-13)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_envelope(study: StudyResult, case: str, path: Path) -> None:
    plt = _plt()
    res = study.cases[case]
    dofs = res.steady_dofs
    wmax = study.profile.max_speed()
    fig, axes = plt.subplots(1, len(dofs), figsize=(4.4 * len(dofs), 3.6))
    for i, (ax, d) in enumerate(zip(np.atleast_1d(axes), dofs)):
        m = res.steady_omega <= wmax * 1.05
        ax.plot(res.steady_omega[m], res.steady_amp[m, i], "k-", lw=1.4,
                label="steady state from the table")
        md = res.steady_omega_data <= wmax * 1.05
        ax.plot(res.steady_omega_data[md], res.steady_amp_data[md, i], "ko", ms=3)
        for method, cm in res.methods.items():
            r = cm.run
            tm, om, env = run_envelope(r, d)
            rising = np.concatenate([[True], np.diff(om) > 1e-9])
            ax.plot(om[rising], env[rising], color=COLORS.get(method), lw=1.0,
                    label=f"run-up envelope, {_label(method, cm, short=True)}")
            ax.plot(res.steady_omega[m], cm.steady_model[m, i], "--", color=COLORS.get(method),
                    lw=0.8, label=f"steady state, {method} model")
            light = sorted({abs(r_.beta) for t in cm.tables for r_ in t.rows
                            if r_.flag and 0 < abs(r_.beta) <= study.profile.max_speed()})
            for k, b in enumerate(light):  # lightly damped (or unstable) modes, flagged
                ax.axvline(b, color=COLORS.get(method), ls=":", lw=1.0,
                           label=f"{method}: mode with nu < 1 %" if k == 0 else None)
        ax.set(xlabel="rotor speed omega_r [rad/s]", ylabel=f"|{d}| [m]", title=d)
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(fontsize=6.5)
    fig.suptitle(f"{case}: run-up envelope against the steady-state response", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_compare(study: StudyResult, path: Path, method: str = "vf") -> None:
    plt = _plt()
    cases = list(study.cases)
    dofs = study.cases[cases[0]].steady_dofs
    fig, axes = plt.subplots(1, len(dofs), figsize=(4.4 * len(dofs), 3.6))
    styles = {"halfspace": "tab:purple", "stratum": "tab:orange"}
    for ax, d in zip(np.atleast_1d(axes), dofs):
        for case in cases:
            cm = study.cases[case].methods.get(method)
            if cm is None:
                continue
            r = cm.run
            tm, om, env = run_envelope(r, d)
            ax.plot(tm, env, color=styles.get(case), lw=1.0,
                    label=f"{case} (peak {r.peaks[d]:.2e} m)")
        ax.set(xlabel="t [s]", ylabel=f"envelope of |{d}| [m]", title=d)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"half-space against stratum on bedrock ({METHOD_LABELS.get(method)})",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_cosim(study: StudyResult, path: Path) -> None:
    """Co-simulation against the monolithic run (overlay near the peak) and its error
    against the converged reference over the whole run."""
    plt = _plt()
    cases = [c for c in study.cases if study.cases[c].methods[study.cosim_method].cosim]
    dofs = study.cases[cases[0]].steady_dofs
    fig, axes = plt.subplots(2 * len(cases), len(dofs), figsize=(4.4 * len(dofs),
                                                                 5.0 * len(cases)),
                             squeeze=False)
    for ci, case in enumerate(cases):
        cm = study.cases[case].methods[study.cosim_method]
        ref, co = cm.run, cm.cosim["run"]
        n = min(len(ref.t), len(co.t))
        for j, d in enumerate(dofs):
            ax = axes[2 * ci, j]
            tp = ref.peak_times[d]
            m = (ref.t[:n] > tp - 0.3) & (ref.t[:n] < tp + 0.3)
            ax.plot(ref.t[:n][m], ref.column(d)[:n][m], "k-", lw=1.2, label="monolithic")
            ax.plot(co.t[:n][m], co.column(d)[:n][m], "--", color=COLORS["cosim"], lw=1.2,
                    label=f"co-simulation ({cm.cosim['algorithm']})")
            ax.set_title(f"{case}: {d} near its peak", pad=14)  # above the exponent label
            ax.set(xlabel="t [s]", ylabel=DOF_LABEL[d])
            ax.grid(alpha=0.3)
            if j == 0:
                ax.legend(fontsize=7)
            ax = axes[2 * ci + 1, j]
            rq = cm.cosim["reference_q"][:, j]
            k = min(len(rq), len(co.t))
            err = np.abs(co.column(d)[:k] - rq[:k]) / cm.cosim["reference_peaks"][d]
            ax.semilogy(co.t[:k], np.maximum(err, 1e-16), color=COLORS["cosim"], lw=0.5)
            ax.set(title=f"{case}: error of {d}", xlabel="t [s]",
                   ylabel="|cosim - converged ref| / peak")
            ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _cosim_section(study: StudyResult, outdir: Path) -> str:
    from .stability import plot_stability

    if not study.cosim_method:
        return ""
    fig = outdir / "cosim_vs_monolithic.png"
    figure_cosim(study, fig)
    stab = outdir / "stability_map.png"
    plot_stability(study.stability, stab)
    refs = [res.methods[study.cosim_method].cosim for res in study.cases.values()]
    refs = [c for c in refs if c]
    h_ref = max((c["reference_step"] for c in refs), default=0.0)
    e_ref = max((c["reference_error"] for c in refs), default=0.0)
    h = [f"<h2>Co-simulation of the FMUs ({html.escape(METHOD_LABELS[study.cosim_method])} "
         "soil models)</h2>",
         "<p>The soil FMU and the rotor-platform FMU (under <code>fmus/</code>, with their SSP) "
         "coupled by the fmpy master with fixed steps, default algorithm (energy-conserving "
         "projection), against a converged reference on the same communication points: "
         f"the monolithic solution at a step of {h_ref * 1e3:.3g} ms (against the same at "
         f"{2 * h_ref * 1e3:.3g} ms its own error is at most {e_ref:.1e} of the peaks), which "
         "shares nothing with the co-simulation's discretization "
         "(<code>cosim.reference</code>).  "
         + _fmu_note(study) + "</p>",
         "<table><tr><th>case</th><th>algorithm</th><th>h [ms]</th><th>peak w</th>"
         "<th>peak u</th><th>peak phi L</th><th>rel. peak error w / u / phi L</th>"
         "<th>max history error / peak</th><th>wall [s]</th><th>us/step</th>"
         "<th>interface energy residual / rotor work</th></tr>"]
    for case, res in study.cases.items():
        c = res.methods[study.cosim_method].cosim
        if not c:
            continue
        h.append(f"<tr><td class=l>{case}</td><td class=l>{c['algorithm']}</td>"
                 f"<td>{c['step'] * 1e3:g}</td>"
                 + "".join(f"<td>{c['peaks'][d]:.3e}</td>" for d in ("w", "u", "phiL"))
                 + "<td>" + " / ".join(f"{c['peak_errors'][d]:.1e}" for d in ("w", "u", "phiL"))
                 + "</td><td>" + " / ".join(f"{c['history_errors'][d]:.1e}"
                                            for d in ("w", "u", "phiL"))
                 + f"</td><td>{c['seconds']:.1f}</td><td>{c['us_per_step']:.1f}</td>"
                 f"<td>{c['energy_residual_J'] / c['rotor_work_J']:.1e}</td></tr>")
    h.append("</table>" + _img(fig))
    h.append("<h3>Stability of the coupling algorithms</h3><p>Spectral radius of the one-step "
             "map of each algorithm against the communication step (below 1: stable), from "
             "the model matrices (<code>cosim stability</code>).</p>" + _img(stab))
    return "\n".join(h)


def _fmu_note(study) -> str:
    """Which FMUs ran, and the step plain importers get in the SSP."""
    kinds, steps = set(), []
    for case, res in study.cases.items():
        c = res.methods[study.cosim_method].cosim
        if c:
            kinds.add(c.get("backend", "auto"))
            if c.get("plain_importer_step"):
                steps.append(f"{c['plain_importer_step'] * 1e3:g} ms ({case})")
    if not kinds:
        return ""
    names = {"native": "native FMUs (C; Model Exchange and Co-Simulation, ports w, u [m], "
             "phi [rad]; the importing tool needs no Python)",
             "python": "Python FMUs (pythonfmu; the importer must embed Python with numpy)"}
    text = "They are " + " and ".join(names.get(k, k) for k in sorted(kinds)) + "."
    if steps:
        text += (" A plain Jacobi importer (fmpy simulate_ssp, libcosim) is given the step "
                 + ", ".join(steps) + " in the SSP and the FMUs' default experiment: the "
                 "largest round step at which its steady peaks over the run's speeds are "
                 "within 1 % of the exact ones (cosim.accuracy).")
    return html.escape(text)


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img src="data:image/png;base64,{data}" alt="{html.escape(path.name)}">'


def summary_dict(study: StudyResult) -> dict:
    wmax = study.profile.max_speed()
    out = {"profile": study.profile.describe(), "step_s": study.step,
           "output_step_s": study.output_step, "wall_time_s": study.seconds,
           "platform": {k: getattr(study.platform, k) for k in
                        PAPER_PLATFORM},
           "cases": {}}
    for case, res in study.cases.items():
        c = {"description": res.description, "paper_peaks_m": PAPER_PEAKS.get(case),
             "steady_state_from_table_peaks_m": res.steady_peaks(wmax), "methods": {}}
        for method, cm in res.methods.items():
            r = cm.run
            problem = passivity_problem(cm.fit.model)
            c["methods"][method] = {
                "label": METHOD_LABELS.get(method, method)
                + (" - NOT passive" if problem else ""),
                "passivity_problem": problem,
                "peaks_m": r.peaks,
                "peak_times_s": r.peak_times,
                "peak_speeds_rad_s": {d: float(study.profile.speed(t))
                                      for d, t in r.peak_times.items()},
                "fit_blocks": cm.fit.model.metadata["blocks"],
                "response_check": cm.response,
                "modal": [{"block": t.name, "rows": [
                    {"j": row.index, "alpha": row.alpha, "beta": row.beta,
                     "abs_lambda": row.abs_lambda, "nu": row.nu,
                     "significant": row.significant, "deflated": row.deflated}
                    for row in t.rows]} for t in cm.tables],
                "seconds": cm.seconds,
                "cosim": ({k: v for k, v in cm.cosim.items() if k not in ("run", "reference_q")}
                          if cm.cosim else None),
            }
        out["cases"][case] = c
    return out


def write_report(study: StudyResult, outdir: Path, extra_sections: list[str] | None = None
                 ) -> Path:
    """Write figures, models, modal CSVs, summary.json and report.html into ``outdir``."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    figs = {}
    for case, res in study.cases.items():
        for method, cm in res.methods.items():
            cm.fit.model.to_json(outdir / f"{case}_{method}_model.json")
            write_tables_csv(cm.tables, outdir / f"{case}_{method}_modal.csv")
            p = outdir / f"fit_{case}_{method}.png"
            flag = " - NOT passive" if passivity_problem(cm.fit.model) else ""
            plot_fit(cm.fit, p, title=f"{case}: {METHOD_LABELS.get(method)}{flag} (data "
                     "lines, model dots)")
            figs[(case, method, "fit")] = p
            p = outdir / f"response_{case}_{method}.png"
            plot_response_check(res.table_si, cm.fit.model, study.platform, p,
                                f"{case}, {METHOD_LABELS.get(method)}: steady-state unbalance "
                                "response, model against table", check=cm.response)
            figs[(case, method, "response")] = p
        for kind, fn in (("histories", figure_histories), ("spectra", figure_spectra),
                         ("envelope", figure_envelope)):
            p = outdir / f"{kind}_{case}.png"
            fn(study, case, p)
            figs[(case, kind)] = p
    compare = outdir / "compare_halfspace_stratum.png"
    if len(study.cases) > 1:
        figure_compare(study, compare)
    summary = summary_dict(study)
    write_text_atomic(outdir / "summary.json", json.dumps(summary, indent=1, default=str))

    h = []
    h.append("<!doctype html><html><head><meta charset='utf-8'><title>Rotor platform on pile "
             "groups: run-up study</title><style>body{font-family:sans-serif;max-width:1250px;"
             "margin:auto;padding:1em;color:#222}table{border-collapse:collapse;margin:.5em 0}"
             "td,th{border:1px solid #bbb;padding:3px 7px;font-size:13px;text-align:right}"
             "th{background:#eee}td.l{text-align:left}img{max-width:100%}pre{background:#f6f6f6;"
             "padding:.6em;font-size:12px;white-space:pre-wrap;overflow-wrap:anywhere}"
             "h2{border-bottom:2px solid #ccc}"
             "</style></head><body>")
    h.append("<h1>Rotor platform on pile groups running through resonance</h1>")
    h.append(f"<p>Cazzani &amp; Ruge (2013) study on the built-in BEM-FEM tables: "
             f"{html.escape(study.profile.describe())}; monolithic reference, exact modal "
             f"integration, step {study.step:g} s; wall time {study.seconds:.1f} s."
             + (" Beside it, after the co-simulation: <a href='#six-dof'>six degrees of "
                "freedom</a>, the rotor off the centre and turned (wall time "
                f"{study.six_dof.seconds:.1f} s)." if getattr(study, "six_dof", None) else "")
             + "</p>")
    # summary table
    h.append("<h2>Peaks during the run-up</h2><table><tr><th>case</th><th>source</th>"
             "<th>w [m]</th><th>u [m]</th><th>phi L [m]</th><th class=l>where</th></tr>")
    for case, c in summary["cases"].items():
        pp = c["paper_peaks_m"] or {}
        h.append(f"<tr><td class=l>{case}</td><td class=l>paper (run-up)</td>"
                 + "".join(f"<td>{pp.get(d, float('nan')):.2e}</td>" for d in ("w", "u", "phiL"))
                 + f"<td class=l>{html.escape(PAPER_NOTES.get(case, ''))}</td></tr>")
        sp = c["steady_state_from_table_peaks_m"]
        h.append(f"<tr><td class=l>{case}</td><td class=l>steady state from the table</td>"
                 + "".join(f"<td>{sp.get(d, float('nan')):.2e}</td>" for d in ("w", "u", "phiL"))
                 + "<td class=l>no fit, no transient</td></tr>")
        for m in c["methods"].values():
            where = ", ".join(f"{d} at {m['peak_speeds_rad_s'][d]:.1f} rad/s"
                              for d in m["peaks_m"])
            h.append(f"<tr><td class=l>{case}</td><td class=l>run-up, "
                     f"{html.escape(m['label'])}</td>"
                     + "".join(f"<td>{m['peaks_m'].get(d, float('nan')):.2e}</td>"
                               for d in ("w", "u", "phiL"))
                     + f"<td class=l>{where}</td></tr>")
    h.append("</table>")
    h.append(_conclusions(study, summary))
    h.append(_inputs_table(study))
    if len(study.cases) > 1:
        h.append("<h2>Half-space against stratum on bedrock</h2>" + _img(compare))
    h.append(_cosim_section(study, outdir))
    for extra in extra_sections or []:
        h.append(extra)
    for case, res in study.cases.items():
        h.append(f"<h2>{case}: {html.escape(res.description)}</h2>")
        h.append("<h3>Run-up and steady state</h3>" + _img(figs[(case, "envelope")]))
        h.append(_img(figs[(case, "histories")]))
        h.append(_img(figs[(case, "spectra")]))
        for method, cm in res.methods.items():
            h.append(f"<h3>{html.escape(METHOD_LABELS.get(method, method))}</h3>")
            h.append("<pre>" + html.escape(format_report(cm.fit)) + "</pre>")
            h.append(_img(figs[(case, method, "fit")]))
            h.append(_response_table(summary["cases"][case]["methods"][method]
                                     ["response_check"]))
            h.append(_img(figs[(case, method, "response")]))
            for t in cm.tables:
                h.append(_markdown_table_html(t.markdown()))
    h.append("<h2>Files</h2><p>Models (<code>*_model.json</code>), modal tables "
             "(<code>*_modal.csv</code>), time histories (<code>*_monolithic.csv</code>, "
             f"<code>*_cosim.csv</code>; output step {study.output_step:g} s), the FMUs and "
             "SSPs (<code>fmus/</code>) and <code>summary.json</code> in this folder. "
             f"Python {_platform.python_version()}.</p></body></html>")
    page = outdir / "report.html"
    write_text_atomic(page, "\n".join(h))
    return page


def _response_table(check: dict) -> str:
    """The response check of a fit (:meth:`soil_fmu.fitting.FitResult.response_check`) as
    a table."""
    rows = "".join(
        f"<tr><td class=l>{d}</td><td>{c['peak_table']:.4e} m at {c['omega_table']:.1f}</td>"
        f"<td>{c['peak_model']:.4e} m at {c['omega_model']:.1f}</td>"
        f"<td>{c['peak_deviation']:+.2%}</td><td>{c['curve_deviation']:.2%}</td></tr>"
        for d, c in check.items())
    band = next(iter(check.values()))["band"] if check else (0, 0)
    return ("<p>Response check: the platform's steady-state unbalance response over the "
            f"table's band ({band[0]:.4g}-{band[1]:.4g} rad/s), straight from the table (no "
            "fit; cubic splines of K between its rows) and from the model, both peaks "
            "refined.</p><table>"
            "<tr><th>DOF</th><th>peak from the table [rad/s]</th><th>peak from the model "
            "[rad/s]</th><th>peak deviation</th><th>largest deviation of the curve (of the "
            "peak)</th></tr>" + rows + "</table>")


def _inputs_table(study: StudyResult) -> str:
    """The study's inputs: soil conversion, fits, platform, run-up, steps."""
    from soil_fmu import datasets

    rows = []
    for case in study.cases:
        ds = datasets.get(case)
        conv = ds.conversion
        orders = ", ".join(f"{k}: {v}" for k, v in (ds.paper_order or {}).items())
        rows.append((f"soil, {case}", f"{ds.description}; Es = {conv['es']:.3g} Pa, "
                     f"d = {conv['diameter']:g} m, cs = {conv['cs']:g} m/s; fit orders "
                     f"{orders or 'default'}"))
    pl = study.platform
    rows.append(("rotor", f"m_r = {pl.m_r:g} kg, J_r = {pl.J_r:g} kg m², e_r = "
                 f"{pl.e_r * 1e3:.4g} mm, h_r = {pl.h_r:g} m"))
    rows.append(("slab", f"m_f = {pl.m_f:g} kg, J_f = {pl.J_f:g} kg m², h_f = {pl.h_f:g} m; "
                 f"scaling length L = {pl.L:g} m"))
    rows.append(("speed", study.profile.describe()))
    rows.append(("steps", f"monolithic {study.step:g} s, rows every {study.output_step:g} s"))
    return ("<h2>Inputs</h2><table>" + "".join(
        f"<tr><td class=l>{html.escape(a)}</td><td class=l>{html.escape(b)}</td></tr>"
        for a, b in rows) + "</table>")


def _conclusions(study: StudyResult, summary: dict) -> str:
    """The paper's question answered with the measured numbers, and the deviations."""
    cases = summary["cases"]
    if not {"halfspace", "stratum"} <= set(cases):
        return ""

    def vf(case):
        m = cases[case]["methods"]
        return m.get("vf") or next(iter(m.values()))

    hs, st = vf("halfspace"), vf("stratum")
    pk_h, pk_s = hs["peaks_m"], st["peaks_m"]
    sp_h, sp_s = hs["peak_speeds_rad_s"], st["peak_speeds_rad_s"]
    w_max = study.profile.max_speed()

    def passage(speed, case, dof):
        if speed >= 0.99 * w_max:
            return "grows to the operating speed"
        cm = study.cases[case].methods.get("vf") or next(iter(study.cases[case].methods.values()))
        block = next((t for t in cm.tables if dof in t.dofs), None)
        modes = [r for r in (block.rows if block else []) if r.beta > 0]
        mode = min(modes, key=lambda r: abs(r.abs_lambda - speed), default=None)
        if mode is None or abs(mode.abs_lambda - speed) > 0.2 * speed:
            return f"peaks at omega_r = {speed:.0f} rad/s"
        return (f"passes the mode at {mode.abs_lambda:.1f} rad/s (|lambda|, nu = "
                f"{mode.nu:.1%} in the modal table), peaking at omega_r = {speed:.0f} rad/s "
                "(a run-up passes a resonance late)")

    dev, dev_table = [], []
    for case, m in (("halfspace", hs), ("stratum", st)):
        paper = cases[case]["paper_peaks_m"] or {}
        table = cases[case]["steady_state_from_table_peaks_m"]
        for d in ("w", "u", "phiL"):
            if d in paper and d in m["peaks_m"]:
                dev.append(f"{case} {d} {m['peaks_m'][d] / paper[d] - 1:+.0%}")
                dev_table.append(f"{table[d] / paper[d] - 1:+.0%}")
    rock = "smaller" if pk_s["phiL"] < pk_h["phiL"] else "larger"
    return (
        "<h2>Conclusions</h2><p>"
        "<b>Does the layer on bedrock change the run-up?</b> In the vertical motion: on the "
        f"half-space w {passage(sp_h['w'], 'halfspace', 'w')} and peaks at {pk_h['w']:.2e} m; "
        f"on the stratum it {passage(sp_s['w'], 'stratum', 'w')} and peaks at "
        f"{pk_s['w']:.2e} m, {pk_s['w'] / pk_h['w']:.0%} of the half-space's.  Horizontally "
        f"u {passage(sp_h['u'], 'halfspace', 'u')} ({pk_h['u']:.2e} m) on the half-space and "
        f"{passage(sp_s['u'], 'stratum', 'u')} ({pk_s['u']:.2e} m) on the stratum; the "
        f"rocking is {rock} on "
        f"the stratum (phi L {pk_s['phiL']:.2e} m against {pk_h['phiL']:.2e} m).  The "
        "modal tables below give the modes behind each passage.</p>"
        "<p><b>Against the paper</b> (run-up peaks of the vector-fitted models): "
        + ", ".join(dev) + "; the steady state computed straight from the tables, without "
        "any fit, deviates by " + ", ".join(dev_table) + " in the same order.  The "
        "deviations come from the data, not from the fit or the integration: the tables "
        "here were computed with an open BEM-FEM code for the paper's configuration, not "
        "with the paper's own data, so agreement is in kind and magnitude.</p>")


def _markdown_table_html(md: str) -> str:
    """The modal table's markdown as HTML (header line, pipe rows, trailing notes)."""
    out = []
    in_table = False
    for line in md.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if set("".join(cells)) <= set("-:"):
                continue
            tag = "th" if not in_table else "td"
            if not in_table:
                out.append("<table>")
                in_table = True
            out.append("<tr>" + "".join(f"<{tag}>{html.escape(c)}</{tag}>" for c in cells)
                       + "</tr>")
        else:
            if in_table:
                out.append("</table>")
                in_table = False
            if line.strip():
                text = html.escape(line.strip().replace("\\*", "*"))
                out.append("<p>" + re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", text) + "</p>")
    if in_table:
        out.append("</table>")
    return "\n".join(out)
