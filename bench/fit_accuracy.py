"""Benchmark: fits of the layered-soil BEM table at equal numbers of states.

Reproduce:  python bench/fit_accuracy.py            (stratum on bedrock, M = 5..12)
            python bench/fit_accuracy.py --case halfspace

For the built-in stratum table (selectively scaled, symmetrized) and orders M = 5..12:

* ``pade``  the paper's Q^-1 P least squares (M states per DOF), as described: unstable
            modes deflated; ``pade+refit`` with C, D0, D1 refitted after deflation;
* ``vf``    vector fitting with M common poles, passivity enforced, weighted by the
            response sensitivity of the paper's platform (the default of ``cosim fit``);
            ``vf-uniform`` the same with each entry weighted by its RMS only;
* ``aaa``   scipy's AAA (``scipy.interpolate.AAA``, degree M, M poles) for each scalar
            entry on its own (zz, hh, rr: M states each; no common poles, no stability
            or passivity control), fitted on the positive frequencies only: a rational
            function with complex coefficients, which no real time-domain model is;
* ``aaa-real`` the same fitted on +-i Omega with the conjugate data, i.e. a rational
            function with (nearly) real coefficients: the fair per-entry baseline;
* ``skrf``  scikit-rf's ``VectorFitting`` (if installed: ``pip install scikit-rf``) on
            each block as Z-parameters with M poles (M // 2 pairs, M % 2 real), constant
            and proportional terms: common poles per block like ours, no passivity
            enforcement (its passivity test is for S-parameters).

Printed per method and order: the worst relative RMS error over all entries and over the
diagonal entries zz, hh, rr only (AAA fits only those), the number of
unstable poles of the raw fit (before any repair), whether the delivered model is stable
and passive, and the fitting time; the baseline for the time ratio is the paper's fit
measured in the same run.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from scipy.interpolate import AAA

from soil_fmu import datasets
from soil_fmu.fitting import FitOptions, fit_table
from soil_fmu.pade import fit_pade
from soil_fmu.passivity import check_passivity
from soil_fmu.vectfit import fit_vector


def rel_rms(model_K, K):
    return float(np.sqrt(np.sum(np.abs(model_K - K) ** 2) / np.sum(np.abs(K) ** 2)))


def skrf_row(om, blocks, M):
    """scikit-rf's vector fitting of both blocks (Z-parameters), worst diagonal error."""
    try:
        import logging

        import skrf
        from skrf.vectorFitting import VectorFitting
    except ImportError:
        return ("skrf", float("nan"), float("nan"), "-", False, False, 0.0, "not installed")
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
            time.perf_counter() - t0, "scikit-rf VectorFitting, no passivity enforcement")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="stratum", choices=datasets.PAPER_CASES)
    ap.add_argument("--orders", type=int, nargs="+", default=list(range(5, 13)))
    args = ap.parse_args()
    ds = datasets.get(args.case)
    table = ds.load()
    si = table.symmetrized().to_si(**ds.conversion)
    dofs, K = si.scaled_matrix(5.0)
    om = si.frequency
    blocks = {"w": K[:, :1, :1], "u,phiL": K[:, 1:, 1:]}
    print(f"{args.case}: {len(om)} frequencies up to {om.max():.0f} rad/s; errors: worst "
          "relative RMS over the entries of both blocks")
    print(f"{'M':>3} {'method':<11} {'worst, all':>10} {'worst, diag':>11} {'raw unstable':>12} "
          f"{'stable':>6} {'passive':>7} {'time [ms]':>9} {'t/t_pade':>8}")
    diag = ("zz", "hh", "phiL_phiL")
    for M in args.orders:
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
                             time.perf_counter() - t0, str(exc)[:40]))
                continue
            dt = time.perf_counter() - t0
            worst = max(e["rel_rms"] for b in res.blocks for e in b.errors.values())
            wdiag = max(e["rel_rms"] for b in res.blocks for k, e in b.errors.items()
                        if k in diag)
            raw = 0
            for b in res.blocks:
                raw_fit = fit_pade(b.omega, b.K_data, M).to_model(b.dofs, 5.0)
                raw += int(np.sum(raw_fit.poles().real >= 0))
            passive = all(check_passivity(b.model, b.omega).passive for b in res.blocks)
            rows.append((label, worst, wdiag, raw, res.model.is_stable(), passive, dt, ""))
        for label, weighting in (("vf", "response"), ("vf-uniform", "uniform")):
            t0 = time.perf_counter()
            res = fit_table(table, FitOptions(method="vf", order=M, weighting=weighting),
                            **ds.conversion)
            dt = time.perf_counter() - t0
            worst = max(e["rel_rms"] for b in res.blocks for e in b.errors.values())
            wdiag = max(e["rel_rms"] for b in res.blocks for k, e in b.errors.items()
                        if k in diag)
            raw = sum(int(np.sum(fit_vector(b.omega, b.K_data, M).poles.real >= 0))
                      for b in res.blocks)
            passive = all(b.passivity["passive"] for b in res.blocks)
            rows.append((label, worst, wdiag, raw, res.model.is_stable(), passive, dt, ""))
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
                         "per entry, real rational"))
        rows.append(skrf_row(om, blocks, M))
        t_pade = rows[0][6]
        for label, worst, wdiag, raw, stable, passive, dt, note in rows:
            w_all = "n/a" if np.isnan(worst) else f"{worst:.3%}"
            print(f"{M:>3} {label:<11} {w_all:>10} {wdiag:>11.3%} {raw!s:>12} "
                  f"{'yes' if stable else 'NO':>6} {'yes' if passive else 'no':>7} "
                  f"{dt * 1e3:>9.1f} {dt / t_pade:>8.1f} {note}")


if __name__ == "__main__":
    main()
