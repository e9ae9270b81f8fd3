"""Fit report like the paper's section 2 (text) and Figs. 3-6 (data lines, model dots)."""

from __future__ import annotations

import numpy as np

from ssi_kernel.constants import DOF6_ORDER, PORT_OF_DOF, SCALED_ROTATIONS

from .fitting import BETWEEN_FACTOR, BETWEEN_FLOOR, FitResult, between_rows, entry_name
from .limits import DASHPOT_FACTOR


def _fmt_c(z) -> str:
    z = complex(z)
    return f"{z.real:.6g}{z.imag:+.6g}i"


#: the band "around the first mode": this factor below and above its frequency
AROUND = 1.25


def first_mode(check: dict, dofs) -> float | None:
    """The frequency [rad/s] of the platform's first resonance on the block ``dofs``: the
    lowest of its DOFs' response peaks from the table (``check``, the response check),
    or None if every peak sits at an end of the band (no resonance in it)."""
    peaks = [check[d] for d in dofs if d in check]
    inner = [c["omega_table"] for c in peaks
             if c["band"][0] < c["omega_table"] < c["band"][1]]
    return min(inner) if inner else None


def band_errors(blk, omega1: float | None) -> list[tuple[str, float, float]]:
    """The worst local relative error (RMS and max over the band's frequencies, worst
    entry) below the first mode (``Omega < omega1 / AROUND``), around it and above it;
    the whole band if there is no mode.  Returns ``[(band, rms, max), ...]``."""
    om = blk.omega
    Km = blk.model.frequency_response(om)
    n = len(blk.dofs)
    d = np.abs(np.diagonal(blk.K_data, axis1=1, axis2=2))
    with np.errstate(all="ignore"):  # a table near the float range: refused elsewhere
        scale = np.sqrt(d[:, :, None]) * np.sqrt(d[:, None, :])
        local = np.abs(Km - blk.K_data) / np.maximum(scale, 1e-300)  # (nf, n, n)
    if omega1 is None:
        planar = blk.dofs[0] not in DOF6_ORDER
        bands = [("the whole band" + (" (no resonance of the platform in it)" if planar
                                      else ""), np.ones(len(om), bool))]
    else:
        lo, hi = omega1 / AROUND, omega1 * AROUND
        bands = [(f"below the first mode ({om.min():.4g}-{lo:.4g} rad/s)", om < lo),
                 (f"around it ({lo:.4g}-{hi:.4g} rad/s)", (om >= lo) & (om <= hi)),
                 (f"above it ({hi:.4g}-{om.max():.4g} rad/s)", om > hi)]
    out = []
    for name, sel in bands:
        if not sel.any():
            continue
        e = local[sel].reshape(int(sel.sum()), n * n)
        out.append((name, float(np.sqrt(np.mean(e ** 2, axis=0)).max()), float(e.max())))
    return out


def loss_lines(blk) -> list[str]:
    """The block's loss factors ``Im K / Re K`` (table / model) per diagonal entry at the
    lowest rows and at 0.1 and 1 Hz, and from which frequency the model holds the table's
    within 10 % (:func:`soil_fmu.losses.loss_factors`), as report lines."""
    from .losses import KEEP_TOLERANCE, loss_factors

    lf = loss_factors(blk.omega, blk.K_data, blk.model, blk.dofs)
    pts = lf["points"]
    lines = ["  loss factor Im K / Re K, table / model (the table's interpolated in log "
             "Omega; below its lowest row Im K = H0 + Omega C through the two lowest rows, "
             "material damping and radiation, Re K the lowest row's):"]
    lines.append("    " + f"{'entry':<10}" + "".join(f"{p['label'].split(' (')[0]:>22}"
                                                       for p in pts))
    top = float(np.max(blk.omega))
    given_up = []
    for d, e in lf["entries"].items():
        cells = "".join(f"{t:>12.3g} / {m:<7.3g}" for t, m in zip(e["table"], e["model"]))
        lines.append(f"    {entry_name(d, d):<10}{cells}")
        kf = e["kept_from"]
        given_up.append(f"{entry_name(d, d)} from {kf:.4g} rad/s ({kf / (2 * np.pi):.3g} Hz)"
                        if kf < top else f"{entry_name(d, d)} nowhere up to the top row")
    if blk.relaxation is None:
        lines.append(f"    the model holds the table's loss factor within {KEEP_TOLERANCE:.0%} "
                     f"up to the top row: {'; '.join(given_up)}; below that it gives the "
                     "damping up (a causal model's Im K vanishes as Omega -> 0; "
                     "--keep-damping-from F holds it from F Hz by relaxation terms)")
        return lines
    r = blk.relaxation
    lines.append(f"    the model holds the table's loss factor within {KEEP_TOLERANCE:.0%} "
                 f"up to the top row: {'; '.join(given_up)} (asked: from "
                 f"{r['omega_f'] / (2 * np.pi):g} Hz, by {len(r['relaxation_rad_s'])} "
                 f"relaxation terms, {r['states']} states)")
    lines.append("  Re K against the table's (the drift causality demands of the held loss; "
                 f"equal at {r['omega_f'] / (2 * np.pi):g} Hz), per entry at 0 (K(0)) / the "
                 "lowest row / the top row: " + "; ".join(
                     f"{entry_name(d, d)} {z - 1:+.1%} / {lo - 1:+.1%} / {hi - 1:+.1%}"
                     for d, z, lo, hi in zip(r["dofs"], r["drift"]["zero"],
                                             r["drift"]["lowest_row"],
                                             r["drift"]["top_row"])))
    return lines


#: a response check's peak off the table's by more than this ends the report with a warning
RESPONSE_WARNING = 0.03


def response_warnings(result: FitResult, check: dict) -> list[str]:
    """A closing warning per DOF whose response-check peak is more than
    :data:`RESPONSE_WARNING` off the table's: the interval between the rows around the
    peaks and the likely cause (rows that do not resolve it, the fit's error there, or the
    band's end)."""
    out = []
    for d, c in check.items():
        dev = c["peak_deviation"]
        if not abs(dev) > RESPONSE_WARNING:
            continue
        blk = next((b for b in result.blocks if d in b.dofs), None)
        if blk is None:
            continue
        om = np.sort(blk.omega)
        w0, w1 = sorted((c["omega_table"], c["omega_model"]))
        lo = float(om[om <= w0].max()) if np.any(om <= w0) else float(om[0])
        hi = float(om[om >= w1].min()) if np.any(om >= w1) else float(om[-1])
        gaps = [g for g in between_rows(blk) if g["omega"][1] > lo and g["omega"][0] < hi]
        if c["omega_table"] >= om[-1] * (1 - 1e-6) or c["omega_model"] >= om[-1] * (1 - 1e-6):
            cause = ("a peak at the band's top: the resonance lies at or above the table's "
                     "last row, where neither the table nor the model is checked")
        elif gaps:
            cause = ("the table's rows do not resolve this interval (" + "; ".join(
                f"{g['entry']} {g['why']} by {g['deviation']:.1%} in {g['omega'][0]:.4g}-"
                f"{g['omega'][1]:.4g} rad/s" for g in gaps) + "): the table's splines and "
                "the model disagree between the rows, and rows there would decide which is "
                "right")
        else:
            cause = ("the model's error there (the peak depends on Im K at first order at "
                     "a resonance): a higher order, or --weighting response for this "
                     "platform")
        out.append(f"WARNING: response check: the {d} peak of the model is {dev:+.1%} off the "
                   f"table's in {lo:.4g}-{hi:.4g} rad/s (table's peak at "
                   f"{c['omega_table']:.4g}, model's at {c['omega_model']:.4g} rad/s); likely "
                   f"cause: {cause}")
    return ([""] + out) if out else []


def family_lines(result: FitResult, pname: str) -> list[str]:
    """The family check (:mod:`soil_fmu.family`) as report lines: the worst peak inside
    the band, and per member the peaks of each DOF."""
    from .family import FACTORS, worst

    rows = result.family_check()
    if not rows:
        return []
    w = worst(rows)
    lines = ["", f"family check: {pname} with its masses and inertias x "
             + ", ".join(f"{f:g}" for f in FACTORS) + " (resonances swept across the "
             "band), steady peaks model against table: "
             + (f"worst {w['peak_deviation']:+.2%} ({w['dof']}, x{w['factor']:g}, table's "
                f"peak at {w['omega']:.4g} rad/s)" if w else "no peak inside the band")
             + "; per member, DOF peak deviation at the table's peak [rad/s] ('top': at "
             "the band's top, the resonance above the table, not counted):"]
    for f in FACTORS:
        mine = [r for r in rows if r["factor"] == f]
        lines.append(f"  x{f:<5g}" + "; ".join(
            f"{r['dof']} {r['peak_deviation']:+.2%} at {r['omega']:.4g}"
            + (" (top)" if r["edge"] else "") for r in mine))
    return lines


def plot_family(result: FitResult, path) -> bool:
    """The family check's figure: per DOF the peak deviation [%] against the frequency
    of the table's peak [rad/s] (open markers: at the band's top).  False (nothing
    written) for a six-DOF model."""
    rows = result.family_check()
    if not rows:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for k, d in enumerate(dict.fromkeys(r["dof"] for r in rows)):
        mine = [r for r in rows if r["dof"] == d]
        color = f"C{k}"
        for edge in (False, True):
            sel = [r for r in mine if r["edge"] == edge]
            if sel:
                ax.plot([r["omega"] for r in sel], [100 * r["peak_deviation"] for r in sel],
                        "o", color=color, mfc="none" if edge else color,
                        label=d if not edge else None)
        for r in mine:
            ax.annotate(f"x{r['factor']:g}", (r["omega"], 100 * r["peak_deviation"]),
                        fontsize=6, xytext=(3, 3), textcoords="offset points")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("frequency of the table's peak [rad/s]")
    ax.set_ylabel("peak, model / table - 1 [%]")
    ax.set_title("family check: masses and inertias x 1/4 .. 4 (open: at the band's top)",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def band_lines(result: FitResult) -> list[str]:
    """The model's band and what it does above it (:mod:`soil_fmu.band`)."""
    from .band import EXTRAPOLATION_RULE, beyond_band, model_band

    band = model_band(result.model)
    if band is None:
        return []
    lines = [f"band: fitted on {band[0]:.4g}-{band[1]:.4g} rad/s (the table's rows; written "
             f"into the model and its FMU); {EXTRAPOLATION_RULE}. Above the top row, per "
             "diagonal entry, Re K against its value at the top row and Im K / Omega "
             "against D1 (the asymptote's damping):"]
    rows = beyond_band(result.model)
    by_entry = {}
    for r in rows:
        by_entry.setdefault(r["entry"], []).append(r)
    for d, rs in by_entry.items():
        lines.append(f"  {d:<5} " + "; ".join(
            f"x{r['factor']:g} ({r['omega']:.4g} rad/s): Re {r['re_ratio']:.3g}, "
            f"Im/(Omega D1) {r['damping_ratio']:.3g}" for r in rs))
    speed = result.options.operating_speed
    if speed is not None and speed > band[1] * (1 + 1e-9):
        lines.append(f"WARNING: the operating speed {speed:.4g} rad/s is above the band "
                     f"({band[1]:.4g} rad/s): the response check above {band[1]:.4g} rad/s "
                     "compares the model's extrapolation with the table's end value")
    return lines


def _fmt_matrix_dev(lim: dict, dofs) -> list[str]:
    """The table's and the model's entries of K(0) or D1 and the relative deviation (of
    the entry's own size; a coupling term: of at least 1 % of sqrt(K_ii K_jj))."""
    lines = []
    tab, mod, dev = (np.asarray(lim[k]) for k in ("table", "model", "deviation"))
    unc = np.asarray(lim["uncertainty"]) if "uncertainty" in lim else None
    for i, a in enumerate(dofs):
        for j, b in enumerate(dofs):
            if j < i:
                continue
            lines.append(f"    {entry_name(a, b):<10} table {tab[i, j]:12.5g}"
                         + (f" +- {unc[i, j]:.2g}" if unc is not None else "")
                         + f"  model {mod[i, j]:12.5g}  {dev[i, j]:+.3%}")
    return lines


def format_response_check(check: dict, platform_name: str) -> list[str]:
    """The response check as report lines: per DOF the peaks over the band and, apart,
    over the operating range."""
    if not check:
        return []
    any_c = next(iter(check.values()))
    lines = [f"response check: the steady-state unbalance response of {platform_name}, "
             f"model against table (K between the table's rows: cubic splines of Re and Im), "
             f"peaks refined, band {any_c['band'][0]:.4g}-{any_c['band'][1]:.4g} rad/s:"]
    for d, c in check.items():
        lines.append(f"  {d:<5} peak {c['peak_model']:.4e} m at {c['omega_model']:.2f} rad/s "
                     f"against {c['peak_table']:.4e} m at {c['omega_table']:.2f} rad/s: "
                     f"{c['peak_deviation']:+.2%}; largest deviation of the curve "
                     f"{c['curve_deviation']:.2%} of the peak")
        op = c.get("operating")
        if op:
            lines.append(f"        operating range {op['range'][0]:.4g}-{op['range'][1]:.4g} "
                         f"rad/s: peak {op['peak_model']:.4e} m at {op['omega_model']:.2f} "
                         f"against {op['peak_table']:.4e} m at {op['omega_table']:.2f}: "
                         f"{op['peak_deviation']:+.2%}")
    return lines


def platform_name(opts, six_dof: bool = False) -> str:
    """"the paper's platform", or the given one with the parameters that differ; with
    ``six_dof`` the six-DOF check platform or "the given platform"."""
    from dataclasses import asdict

    from ssi_kernel.platform import Platform
    from ssi_kernel.rigid_platform import RigidPlatform

    if six_dof:
        if isinstance(opts.platform, RigidPlatform):
            return "the given platform (the platform file)"
        return ("the check platform (the paper's, its rotor 1 m off the centre along x, "
                "axis turned 30 degrees about z: every DOF responds; --platform FILE gives "
                "yours)")
    mine = opts.response_platform()
    paper = Platform(L=mine.L)
    if mine == paper:
        return "the paper's platform"
    diff = ", ".join(f"{k} = {v:g}" for k, v in asdict(mine).items()
                     if v != getattr(paper, k))
    return f"the given platform ({diff})"


def format_report(result: FitResult) -> str:
    """The fit report: per block the errors of every entry (the paper's measures, the
    relative RMS and the local relative error), the table's static stiffness and
    high-frequency damping against the model's, the errors per band around the
    platform's first mode, passivity, notes; then the response check."""
    unit = result.error_unit[1]
    opts = result.options
    weighting = ""
    if opts.method == "vf":
        weighting = {"relative": "weighting relative (every value against the local size "
                     "of its entry; independent of any platform)",
                     "response": "weighting by the response sensitivity of the platform "
                     "(--weighting response)",
                     "uniform": "weighting uniform (each entry by its RMS)"}[opts.weighting]
        weighting = "; " + weighting + (
            "; K(0) kept within the uncertainty of the table's per entry, D1 "
            f"within a factor {DASHPOT_FACTOR:g} of its high-frequency damping"
            if opts.limits else "; K(0) and D1 fitted freely (--free-limits)")
    six = result.model.dofs[0] in DOF6_ORDER
    sym = (("symmetrized (K + K^T)/2" if opts.symmetrize else "K as given") if six else
           ("symmetrized hr/rh" if opts.symmetrize else "hr, rh as given"))
    lines = [f"fit of {result.table.source}: method {opts.method}, "
             f"scaling length L = {opts.scaling_length:g} m, {sym}{weighting}"]
    if six:
        lines.append("six DOFs (rotations scaled by L: rxL = rx L, moments over L); the "
                     "blocks are those the table couples; the response check takes the "
                     "whole model at once (the platform's mass and rotor couple the blocks)")
    check = result.response_check()
    pname = platform_name(opts, six)
    for b in result.blocks:
        lines.append("")
        lines.append(f"block {b.dofs}: order M = {b.order}, {b.model.n_states} internal states, "
                     f"max Re(pole) = {b.model.max_real_pole():.4g} 1/s"
                     + (f", LS condition {b.condition:.2e}" if b.condition else ""))
        lines.append(f"  errors in {unit} (max abs / discrete L2, real and imaginary part), "
                     "relative RMS, and local relative error |dK| / sqrt(|K_ii| |K_jj|) "
                     "(RMS / max over the frequencies)")
        lines.append(f"  {'entry':<10} {'Re max':>10} {'Re L2':>10} {'Im max':>10} {'Im L2':>10}"
                     f" {'rel RMS':>9} {'local RMS':>10} {'local max':>10}")
        for name, e in b.errors.items():
            lines.append(f"  {name:<10} {e['re_max_abs']:10.4g} {e['re_l2']:10.4g} "
                         f"{e['im_max_abs']:10.4g} {e['im_l2']:10.4g} {e['rel_rms']:9.3%} "
                         f"{e['local_rms']:10.3%} {e['local_max']:10.3%}")
        worst = max(b.errors.items(), key=lambda kv: kv[1]["local_max"])
        lines.append(f"  worst local relative error over every entry: {worst[1]['local_max']:.2%}"
                     f" ({worst[0]})")
        lim = b.limits
        if lim:
            kept = lim["honoured"]
            lines.append("  static stiffness K(0) [N/m, scaled], "
                         + ("kept within the table's uncertainty (+-, relative) per entry"
                            if kept else
                            "not constrained") + f"; the table's from {lim['static']['how']}:")
            lines += _fmt_matrix_dev(lim["static"], b.dofs)
            lines.append("  high-frequency damping D1 [N s/m, scaled], "
                         + (f"kept within a factor {DASHPOT_FACTOR:g}" if kept else
                            "not constrained") + f"; the table's: {lim['dashpot']['how']}:")
            lines += _fmt_matrix_dev(lim["dashpot"], b.dofs)
        omega1 = first_mode(check, b.dofs)
        lines.append("  local relative error by band" + (
            f" (the first mode of {pname} on this block: {omega1:.4g} rad/s, from the "
            "table's response)" if omega1 else "") + ", worst entry, RMS / max:")
        for name, rms, mx in band_errors(b, omega1):
            lines.append(f"    {name}: {rms:.2%} / {mx:.2%}")
        lines += loss_lines(b)
        gaps = between_rows(b)
        if gaps:
            lines.append(
                "  between the rows, the table does not resolve what happens in "
                + "; ".join(f"{g['omega'][0]:.4g}-{g['omega'][1]:.4g} rad/s ({g['entry']}: "
                            + (f"model and interpolation differ by {g['deviation']:.1%}"
                               if g["why"].startswith("model") else
                               f"the table jumps by {g['deviation']:.1%} of the entry")
                            + ")" for g in gaps)
                + f" (the model against the table's cubic splines: more than "
                f"{BETWEEN_FACTOR:g}x the error at the rows and {BETWEEN_FLOOR:.0%}; or a "
                "change of the table over one interval far larger than over its neighbours): "
                "a cut-off or resonance between the rows, or the steep rise above a "
                "near-static row. Where exactly is not in the data; rows in those intervals "
                "would decide")
        if b.deflated:
            lines.append(f"  deflated {len(b.deflated)} unstable eigenvalue(s) (spectral shift, "
                         "eigenvectors kept):")
            for o, s in b.deflated:
                lines.append(f"    * {_fmt_c(o)}  ->  {_fmt_c(s)} 1/s")
            worst_before = max(e["rel_rms"] for e in b.errors_before_deflation.values())
            if b.errors_after_deflation is not None:
                worst_defl = max(e["rel_rms"] for e in b.errors_after_deflation.values())
                worst_refit = max(e["rel_rms"] for e in b.errors.values())
                lines.append(f"  worst relative RMS error before / after deflation / after "
                             f"refit: {worst_before:.3%} / {worst_defl:.3%} / {worst_refit:.3%}")
            else:
                worst_after = max(e["rel_rms"] for e in b.errors.values())
                lines.append(f"  worst relative RMS error before / after deflation: "
                             f"{worst_before:.3%} / {worst_after:.3%}")
        if b.passivity is not None:
            p = b.passivity
            state = ("passive (Hamiltonian test, no frequency grid)" if p["passive"]
                     else "NOT passive")
            lines.append(f"  passivity: {state}; on the check's grid margin {p['margin']:.3e} "
                         "(min eig of (K-K^H)/2i over the local max|K(i Omega)|, worst at "
                         f"{p['worst_omega']:.4g} rad/s), grid "
                         f"{p['grid_rad_s'][0]:.3g}..{p['grid_rad_s'][1]:.3g} rad/s")
            if not p["passive"] and p["violations_rad_s"]:
                bands = ", ".join(f"{a:.4g}-{c:.4g}" for a, c in p["violations_rad_s"][:5])
                lines.append(f"    violated at {bands} rad/s")
        for n in b.notes:
            lines.append(f"  note: {n}")
    resp = format_response_check(check, pname)
    if resp:
        lines.append("")
        lines += resp
        missing = [d for d in ("w", "u", "phiL") if d not in result.model.dofs]
        if not six and missing:
            lines.append(f"  the model has no {', '.join(missing)} (the table has no "
                         + ", ".join({"w": "zz", "u": "hh", "phiL": "rr"}[d] for d in missing)
                         + "): the check holds the platform in "
                         + ("it" if len(missing) == 1 else "them") + " (locked)")
    lines += family_lines(result, pname)
    band = band_lines(result)
    if band:
        lines.append("")
        lines += band
    lines += response_warnings(result, check)
    return "\n".join(lines)


def plot_fit(result: FitResult, path, title: str | None = None) -> None:
    """One panel per entry: the table's rows as dots, the model as lines on a dense grid
    from 0 to 1.5 times the top row, the range beyond the band shaded (real blue,
    imaginary red)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = []
    for b in result.blocks:
        # both coupling terms where the data or the model are not symmetric (the paper's
        # Fig. 6: symmetric data, generally unsymmetric Q^-1 P)
        D = b.model.frequency_response(b.omega[-1:])[0]
        symmetric = (result.options.symmetrize and np.allclose(D, D.T, rtol=1e-9,
                                                                atol=1e-9 * np.abs(D).max()))
        for i, a in enumerate(b.dofs):
            for j, c in enumerate(b.dofs):
                if symmetric and j < i:
                    continue
                panels.append((b, i, j, entry_name(a, c)))
    ncol = min(3, len(panels))
    nrow = int(np.ceil(len(panels) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(5 * ncol, 3.6 * nrow), squeeze=False)
    unit_val, unit_name = result.error_unit
    conv, L = result.conversion, result.options.scaling_length
    paper_names = {("w", "w"): "zz", ("u", "u"): "hh", ("u", "phiL"): "rh",
                   ("phiL", "u"): "hr", ("phiL", "phiL"): "rr"}
    for a in DOF6_ORDER:  # six DOFs: the table's names, rotations unscaled
        for c in DOF6_ORDER:
            paper_names[(a, c)] = f"{PORT_OF_DOF[a]}_{PORT_OF_DOF[c]}"
    for ax, (b, i, j, name) in zip(axes.ravel(), panels):
        om = b.omega
        hi = float(om.max())
        dense = np.concatenate([np.linspace(0.0, hi, 400), np.linspace(hi, 1.5 * hi, 101)[1:]])
        Kd = b.K_data[:, i, j]
        Km = b.model.frequency_response(dense)[:, i, j]
        if conv:  # the paper's axes: a0 = Omega d / cs and K / (Es d^n), unscaled entries
            k = (b.dofs[i] in SCALED_ROTATIONS) + (b.dofs[j] in SCALED_ROTATIONS)
            scale = L ** k / (conv["es"] * conv["diameter"] ** (1 + k))
            x, xlabel = om * conv["diameter"] / conv["cs"], "a0 = Omega d / cs"
            xd, xhi = dense * conv["diameter"] / conv["cs"], hi * conv["diameter"] / conv["cs"]
            ylabel = f"K / (Es d^{1 + k})"
            name = paper_names.get((b.dofs[i], b.dofs[j]), name)
        else:
            scale = 1.0 / unit_val
            x, xlabel = om, "Omega [rad/s]"
            xd, xhi = dense, hi
            ylabel = f"K / ({unit_name})" if unit_name != "N/m" else "K [N/m]"
        Kd, Km = Kd * scale, Km * scale
        ax.plot(x, Kd.real, "bo", ms=3.5, label="Re table")
        ax.plot(x, Kd.imag, "ro", ms=3.5, label="Im table")
        ax.plot(xd, Km.real, "b-", lw=1.2, label=f"Re {b.method}")
        ax.plot(xd, Km.imag, "r-", lw=1.2, label=f"Im {b.method}")
        ax.axvspan(xhi, xd[-1], color="0.9", zorder=0, label="beyond the band")
        ax.set_title(f"K_{name} (M = {b.order})")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes.ravel()[0].legend(fontsize=7)
    for ax in axes.ravel()[len(panels):]:
        ax.axis("off")
    fig.suptitle(title or f"{result.table.source}: table (dots) and model (lines, from 0 to "
                 "1.5 x the top row; shaded: beyond the band)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
