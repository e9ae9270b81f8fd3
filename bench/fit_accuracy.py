"""Benchmark: fits of the built-in impedance tables at equal numbers of states.

Reproduce:  python bench/fit_accuracy.py                   (every built-in table, M = 5..14)
            python bench/fit_accuracy.py --case halfspace --orders 7 9
            python bench/fit_accuracy.py --markdown fit_table.md   (the README's table)

For each built-in table (selectively scaled, symmetrized) and order M:

* ``pade``  the paper's Q^-1 P least squares (M states per DOF), as described: unstable
            modes deflated; ``pade+refit`` with C, D0, D1 refitted after deflation;
* ``vf``    vector fitting with M common poles (nested fits from several starts),
            passivity enforced, the default of ``cosim fit``: relative weighting, K(0)
            and D1 kept near the table's; ``vf-response`` weighted by the response
            sensitivity of the paper's platform (``cosim run``'s); ``vf-uniform`` each
            entry weighted by its RMS only;
* ``aaa``   scipy's AAA (``scipy.interpolate.AAA``, degree M, M poles) for each scalar
            entry on its own (zz, hh, rr: M states each; no common poles, no stability
            or passivity control), fitted on the positive frequencies only: a rational
            function with complex coefficients, which no real time-domain model is;
* ``aaa-real`` the same fitted on +-i Omega with the conjugate data.  Its support points
            are not chosen in conjugate pairs, so it is not a real rational function
            either (``r(-i Omega)`` differs from ``conj r(i Omega)`` by 0.7-1.5 % of |K| on
            the half-space zz at M = 7-12, its poles are not conjugate-symmetric) and it
            has unstable poles: a bound no realizable model has to reach;
* ``vf-free`` our vector fitting with AAA's freedom: each of zz, hh, rr alone, M poles,
            unstable poles allowed (not reflected; no refinement): the algorithm compared
            with AAA at equal freedom, and the gap between it and ``vf`` the price of a
            stable (causal) model on tables that are not causal;
* ``skrf``  scikit-rf's ``VectorFitting`` (if installed: ``pip install scikit-rf``) on
            each block as Z-parameters with M poles (M // 2 pairs, M % 2 real), constant
            and proportional terms: common poles per block like ours, no passivity
            enforcement (its passivity test is for S-parameters).

Printed per method and order: the worst relative RMS error over all entries and over the
diagonal entries zz, hh, rr only (AAA fits only those), the worst local relative error
``|dK| / sqrt(|K_ii| |K_jj|)`` over every entry and frequency (coupling terms included),
the worst deviation of K(0) from the table's (per entry, of its own size; a coupling
term of at least 1 % of sqrt(K_ii K_jj)), the number of unstable poles of the raw fit
(Q^-1 P and AAA, before any repair), whether the delivered model is stable and passive,
and the fitting time (the baseline for the time ratio is the paper's fit measured in the
same run); per table also the default of ``cosim fit`` (order auto) and the ratio of the
vf error to AAA's.  ``--markdown`` writes two tables: the worst diagonal error by order,
and K(0) and the all-entries errors of the fits at the paper's orders and of the default.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from scipy.interpolate import AAA

from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table, worst_error
from soil_fmu.pade import fit_pade
from soil_fmu.passivity import check_passivity
from soil_fmu.vectfit import fit_vector


def rel_rms(model_K, K):
    return float(np.sqrt(np.sum(np.abs(model_K - K) ** 2) / np.sum(np.abs(K) ** 2)))


def static_deviation(res) -> float:
    """The worst deviation of the model's K(0) from the table's lowest row (the built-in
    tables' is near static), per entry of its own size (a coupling term: of at least
    1 % of sqrt(K_ii K_jj))."""
    out = 0.0
    for b in res.blocks:
        K0 = b.K_data[int(np.argmin(b.omega))].real
        d = np.sqrt(np.abs(np.outer(np.diag(K0), np.diag(K0))))
        own = np.maximum(np.abs(K0), 0.01 * d * (1 - np.eye(len(K0))))
        out = max(out, float(np.abs((b.model.static_stiffness() - K0) / own).max()))
    return out


def fit_row(label, res, dt, raw=0, note=""):
    """The printed and tabulated figures of one fit of the whole table."""
    diag = ("zz", "hh", "phiL_phiL")
    worst = max(e["rel_rms"] for b in res.blocks for e in b.errors.values())
    wdiag = max((e["rel_rms"] for b in res.blocks for k, e in b.errors.items() if k in diag),
                default=float("nan"))
    local = max(worst_error(b.errors, "local_max") for b in res.blocks)
    local_rms = max(worst_error(b.errors, "local_rms") for b in res.blocks)
    passive = all(check_passivity(b.model, b.omega).passive for b in res.blocks) \
        if label.startswith("pade") else all(b.passivity["passive"] for b in res.blocks)
    return (label, worst, wdiag, raw, res.model.is_stable(), passive, dt, note,
            {"local_max": local, "local_rms": local_rms, "static": static_deviation(res)})


def skrf_row(om, blocks, M):
    """scikit-rf's vector fitting of both blocks (Z-parameters), worst diagonal error."""
    try:
        import logging

        import skrf
        from skrf.vectorFitting import VectorFitting
    except ImportError:
        return ("skrf", float("nan"), float("nan"), "-", False, False, 0.0, "not installed",
                {})
    logging.getLogger("skrf").setLevel(logging.ERROR)
    t0 = time.perf_counter()
    errs, worst_all, unstable = [], [], 0
    f = om / (2 * np.pi)
    for Kb in blocks.values():
        ntw = skrf.Network(frequency=skrf.Frequency.from_f(f, unit="hz"),
                           s=np.zeros_like(Kb))
        ntw.z = Kb
        vf = VectorFitting(ntw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            vf.vector_fit(n_poles_real=M % 2, n_poles_cmplx=M // 2, parameter_type="z",
                          fit_constant=True, fit_proportional=True)
        n = Kb.shape[1]
        for i in range(n):
            for j in range(n):
                e = rel_rms(vf.get_model_response(i, j, f), Kb[:, i, j])
                worst_all.append(e)
                if i == j:
                    errs.append(e)
        unstable += int(np.sum(vf.poles.real >= 0))
    return ("skrf", max(worst_all), max(errs), unstable, unstable == 0, False,
            time.perf_counter() - t0, "scikit-rf VectorFitting, no passivity enforcement", {})


METHODS = ("pade", "pade+refit", "vf", "vf-response", "vf-uniform", "skrf", "vf-free",
           "aaa-real", "aaa")
LABELS = {"pade": "Q⁻¹P as described", "pade+refit": "Q⁻¹P + refit",
          "vf": "vf (default: relative, K(0), D1 kept)", "vf-response": "vf response-weighted",
          "vf-uniform": "vf uniform",
          "skrf": "scikit-rf (not passive)",
          "vf-free": "vf per entry, unstable poles allowed",
          "aaa-real": "AAA on ±iΩ, per entry",
          "aaa": "AAA one-sided, per entry"}


def case_rows(name, orders, verbose=True):
    """Every method at every order on the built-in table ``name``: {(method, M): row}."""
    ds = datasets.get(name)
    table = ds.load()
    si = table.symmetrized().to_si(**ds.conversion)
    dofs, K = si.scaled_matrix(5.0)
    om = si.frequency
    blocks = {"w": K[:, :1, :1], "u,phiL": K[:, 1:, 1:]}
    if verbose:
        print(f"{name}: {len(om)} frequencies {om.min():.3g}..{om.max():.3g} rad/s; errors: "
              "worst relative RMS over the entries of both blocks")
        print(f"{'M':>3} {'method':<11} {'worst, all':>10} {'worst, diag':>11} "
              f"{'raw unstable':>12} {'stable':>6} {'passive':>7} {'time [ms]':>9} "
              f"{'t/t_pade':>8}")
    out = {}
    for M in orders:
        rows = []
        # the paper's method, as described and with refit (whole pipeline, both blocks)
        for label, refit in (("pade", False), ("pade+refit", True)):
            t0 = time.perf_counter()
            try:
                res = fit_table(table, FitOptions(method="pade", order=M,
                                                  refit_after_deflation=refit,
                                                  allow_unstable=True), **ds.conversion)
            except Exception as exc:  # the bench reports failures instead of stopping
                rows.append((label, float("nan"), float("nan"), "-", False, False,
                             time.perf_counter() - t0, str(exc)[:40], {}))
                continue
            dt = time.perf_counter() - t0
            raw = 0
            for b in res.blocks:
                raw_fit = fit_pade(b.omega, b.K_data, M).to_model(b.dofs, 5.0)
                raw += int(np.sum(raw_fit.poles().real >= 0))
            rows.append(fit_row(label, res, dt, raw))
        for label, weighting in (("vf", "relative"), ("vf-response", "response"),
                                 ("vf-uniform", "uniform")):
            t0 = time.perf_counter()
            res = fit_table(table, FitOptions(method="vf", order=M, weighting=weighting),
                            **ds.conversion)
            rows.append(fit_row(label, res, time.perf_counter() - t0))
        # AAA per scalar entry: zz, hh, rr; one-sided (complex coefficients) and on
        # +-i Omega with conjugate data (a real rational function)
        for label, both in (("aaa", False), ("aaa-real", True)):
            t0 = time.perf_counter()
            errs, unstable = [], 0
            for Kb, idx in ((blocks["w"], (0, 0)), (blocks["u,phiL"], (0, 0)),
                            (blocks["u,phiL"], (1, 1))):
                y = Kb[:, idx[0], idx[1]]
                z, yy = 1j * om, y
                if both:
                    z, yy = np.concatenate([z, -z]), np.concatenate([y, np.conj(y)])
                with warnings.catch_warnings():  # AAA warns when it stops at max_terms
                    warnings.simplefilter("ignore", RuntimeWarning)
                    r = AAA(z, yy, max_terms=M + 1, clean_up=False)
                errs.append(rel_rms(r(1j * om), y))
                unstable += int(np.sum(r.poles().real >= 0))
            dt = time.perf_counter() - t0
            rows.append((label, float("nan"), max(errs), unstable, unstable == 0, False, dt,
                         "per entry, complex coefficients" if not both else
                         "per entry, on +-i Omega", {}))
        # our vector fitting with AAA's freedom: each scalar entry alone, unstable poles
        # allowed (not reflected): the algorithm against AAA at equal freedom
        t0 = time.perf_counter()
        errs, unstable = [], 0
        for Kb, i in ((blocks["w"], 0), (blocks["u,phiL"], 0), (blocks["u,phiL"], 1)):
            f = fit_vector(om, Kb[:, i, i], M, stable=False)
            errs.append(rel_rms(f.evaluate(om)[:, 0, 0], Kb[:, i, i]))
            unstable += int(sum(1 if p.imag == 0 else 2 for p in f.poles if p.real >= 0))
        rows.append(("vf-free", float("nan"), max(errs), unstable, unstable == 0, False,
                     time.perf_counter() - t0, "per entry, unstable poles allowed", {}))
        rows.append(skrf_row(om, blocks, M))
        t_pade = rows[0][6]
        for row in rows:
            label, worst, wdiag, raw, stable, passive, dt, note, extra = row
            out[(label, M)] = row
            if verbose:
                w_all = "n/a" if np.isnan(worst) else f"{worst:.3%}"
                more = (f" local max {extra['local_max']:.2%}, K(0) {extra['static']:.2%}"
                        if extra else "")
                print(f"{M:>3} {label:<11} {w_all:>10} {wdiag:>11.3%} {raw!s:>12} "
                      f"{'yes' if stable else 'NO':>6} {'yes' if passive else 'no':>7} "
                      f"{dt * 1e3:>9.1f} {dt / t_pade:>8.1f} {note}{more}", flush=True)
    return out


def auto_row(name):
    """The default of ``cosim fit`` (order auto, relative weighting, K(0) and D1 kept):
    its :func:`fit_row` and orders."""
    ds = datasets.get(name)
    t0 = time.perf_counter()
    res = fit_table(ds.load(), FitOptions(), **ds.conversion)
    return fit_row("vf-auto", res, time.perf_counter() - t0), [b.order for b in res.blocks]


def paper_rows(name):
    """The fits at the paper's orders (``cosim run``'s; 7 for the other tables): every
    method's :func:`fit_row`."""
    ds = datasets.get(name)
    order = ds.paper_order or 7
    out = {}
    for label, opts in (("pade+refit", FitOptions(method="pade", order=order,
                                                   refit_after_deflation=True,
                                                   allow_unstable=True)),
                        ("vf", FitOptions(order=order)),
                        ("vf-response", FitOptions(order=order, weighting="response")),
                        ("vf-uniform", FitOptions(order=order, weighting="uniform")),
                        ("vf-free-limits", FitOptions(order=order, weighting="response",
                                                      limits=False))):
        t0 = time.perf_counter()
        out[label] = fit_row(label, fit_table(ds.load(), opts, **ds.conversion),
                             time.perf_counter() - t0)
    return out


def markdown(results, autos, orders, papers=None) -> str:
    """Two tables: a row per table and method, a column per order, the worst diagonal
    error (AAA: with its number of unstable poles); and with ``papers`` the K(0)
    deviation and the all-entries errors of the fits at the paper's orders and of the
    default."""
    head = "| table | method | " + " | ".join(f"M = {M}" for M in orders) + " |"
    lines = [head, "|" + "---|" * (len(orders) + 2)]
    for name, rows in results.items():
        for method in METHODS:
            cells = []
            for M in orders:
                r = rows.get((method, M))
                if r is None or np.isnan(r[2]):
                    cells.append("–")
                    continue
                cell = f"{r[2]:.2%}".replace("%", " %")
                if method in ("aaa-real", "aaa", "vf-free") and r[3]:
                    cell += f" ({r[3]} u)"
                if method in ("vf", "vf-uniform") and not r[5]:
                    cell += " NP"
                if method in ("pade", "pade+refit") and not r[4]:
                    cell += " US"
                cells.append(cell)
            lines.append(f"| {name} | {LABELS[method]} | " + " | ".join(cells) + " |")
        if name in autos:
            row, o = autos[name]
            lines.append(f"| {name} | **vf, order auto (default)** | M = {o[0]} / {o[-1]}: "
                         f"{row[2]:.2%}".replace("%", " %") + f"{'' if row[5] else ' NP'}, "
                         f"{row[6]:.1f} s" + " |" * len(orders))
    if not papers:
        return "\n".join(lines) + "\n"

    def pct(x):
        return f"{x:.2%}".replace("%", " %")
    lines += ["", "| table | fit | K(0), worst entry | worst local error, RMS / max "
              "(every entry) | worst relative RMS, all entries / diagonal | passive | time |",
              "|---|---|---|---|---|---|---|"]
    names = {"pade+refit": "Q⁻¹P + refit, paper's orders",
             "vf": "vf default weighting, paper's orders",
             "vf-response": "vf response-weighted, paper's orders (cosim run)",
             "vf-uniform": "vf uniform, paper's orders",
             "vf-free-limits": "vf response-weighted, K(0) and D1 free (before)",
             "vf-auto": "**vf, order auto (default of cosim fit)**"}
    for name, rows in papers.items():
        all_rows = dict(rows)
        if name in autos:
            all_rows["vf-auto"] = autos[name][0]
        for key, r in all_rows.items():
            ex = r[8]
            lines.append(f"| {name} | {names[key]} | {pct(ex['static'])} | "
                         f"{pct(ex['local_rms'])} / {pct(ex['local_max'])} | "
                         f"{pct(r[1])} / {pct(r[2])} | {'yes' if r[5] else 'no'} | "
                         f"{r[6]:.1f} s |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="all", choices=["all"] + datasets.names("planar"),
                    help="a built-in table, or all of them")
    ap.add_argument("--orders", type=int, nargs="+", default=list(range(5, 15)))
    ap.add_argument("--markdown", metavar="FILE", default=None,
                    help="also write the worst diagonal errors as one Markdown table")
    args = ap.parse_args()
    names = datasets.names("planar") if args.case == "all" else [args.case]
    results, autos, papers = {}, {}, {}
    for name in names:
        results[name] = case_rows(name, args.orders)
        autos[name] = auto_row(name)
        papers[name] = paper_rows(name)
        row, o = autos[name]
        print(f"{name}: order auto (the default of cosim fit): M = {o}, worst diagonal "
              f"{row[2]:.3%}, worst local error {row[8]['local_rms']:.2%} RMS / "
              f"{row[8]['local_max']:.2%} max, K(0) {row[8]['static']:.3%}, "
              f"{'passive' if row[5] else 'NOT passive'}, {row[6]:.1f} s", flush=True)
        for key, r in papers[name].items():
            print(f"   paper's orders, {key}: K(0) {r[8]['static']:.3%}, worst local "
                  f"{r[8]['local_rms']:.2%} RMS / {r[8]['local_max']:.2%} max, worst "
                  f"relative RMS {r[1]:.2%}", flush=True)
        for M in args.orders:
            r = {k: results[name][(k, M)][2] for k in ("vf", "vf-uniform", "vf-free",
                                                       "aaa-real")}
            print(f"   M = {M}: worst diagonal error over AAA's on +-i Omega: vf "
                  f"{r['vf'] / r['aaa-real']:.2f}, vf uniform "
                  f"{r['vf-uniform'] / r['aaa-real']:.2f}, vf with unstable poles allowed "
                  f"{r['vf-free'] / r['aaa-real']:.2f}", flush=True)
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as fh:
            fh.write(f"<!-- python bench/fit_accuracy.py --markdown {args.markdown} "
                     f"({time.strftime('%Y-%m-%d')}) -->\n")
            fh.write(markdown(results, autos, args.orders, papers))
        print(f"wrote {args.markdown}")


if __name__ == "__main__":
    main()
