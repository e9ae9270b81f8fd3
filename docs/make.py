"""Regenerate the measured blocks of the documentation.

Every figure that ``docs/`` quotes from a computation sits in a block

    <!-- make:NAME -->
    ...
    <!-- /make:NAME -->

that this script fills from the project's own code, dated and with the command that
made it.  Blocks:

``study``            the paper's study (``cosim run``'s fits, monolithic run-ups at 1 ms,
                     steady state from the tables, modes): ``docs/studies.md``
``fit-table``        every built-in table fitted by every method (``bench/fit_accuracy.py``;
                     about 15 min): ``docs/fitting.md``
``parameter-study``  the stratum over soil stiffness and eccentricity (``cosim sweep``, 33
                     cases on a local Dask cluster): ``docs/parameter_studies.md``

Usage::

    python docs/make.py                      # every block (about 20 min here)
    python docs/make.py study parameter-study
    python docs/make.py study --quick --out /tmp/docs   # a small case (the tests run it)

``--quick`` computes each block on a small case (a short run-up, one table and order,
four sweep cases) and ``--out DIR`` writes the pages into DIR instead of ``docs/``, so a
check never changes the published pages.
"""

from __future__ import annotations

import argparse
import datetime
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
PAGES = {"study": "studies.md", "fit-table": "fitting.md",
         "parameter-study": "parameter_studies.md"}


def _stamp(name: str, quick: bool) -> str:
    today = datetime.date.today().isoformat()
    return (f"*Measured {today} on {_machine()} with `python docs/make.py {name}`"
            + (" (--quick: a small case, not the published figures)" if quick else "")
            + ".*\n\n")


def _machine() -> str:
    import os
    import platform

    return f"{os.cpu_count()} cores, Python {platform.python_version()}"


# ---------------------------------------------------------------------------- study
def block_study(quick: bool) -> str:
    """The paper's study: peaks of the run-up per case and fit, the steady state from the
    tables, and the modes the run-up passes."""
    from cosim.study import METHOD_LABELS, PAPER_PEAKS, run_study
    from ssi_kernel.speed import run_up

    kw = {"profile": run_up(6.0, 30.0, 32.0)} if quick else {}
    study = run_study(None, cosim=None, log=lambda *a: None, **kw)
    wmax = study.profile.max_speed()
    lines = [f"Run-up: {study.profile.describe()}, monolithic, h = {study.step:g} s.", "",
             "| case | source | w [m] | u [m] | φL [m] |", "|---|---|---|---|---|"]
    for case, res in study.cases.items():
        paper = PAPER_PEAKS.get(case)
        if paper and not quick:
            lines.append(f"| {case} | paper (its own BEM data) | {paper['w']:.1e} | "
                         f"{paper['u']:.1e} | {paper['phiL']:.1e} |")
        st = res.steady_peaks(wmax)
        lines.append(f"| {case} | steady state straight from the table (no fit) | "
                     f"{st['w']:.2e} | {st['u']:.2e} | {st['phiL']:.2e} |")
        for method, cm in res.methods.items():
            orders = " / ".join(str(b.order) for b in cm.fit.blocks)
            p = cm.run.peaks
            lines.append(f"| {case} | run-up, {METHOD_LABELS[method]} (M = {orders}) | "
                         f"{p['w']:.2e} | {p['u']:.2e} | {p['phiL']:.2e} |")
    lines += ["", "Modes of the vector-fitted models in the run-up's range (|λ| up to "
              f"{wmax:.0f} rad/s, damping ν; `cosim modal`):", ""]
    for case, res in study.cases.items():
        cm = res.methods.get("vf")
        if cm is None:
            continue
        for t in cm.tables:
            modes = sorted({(round(r.abs_lambda, 1), round(r.nu, 3)) for r in t.rows
                            if r.beta > 0 and r.abs_lambda <= wmax and r.nu < 0.5})
            text = ", ".join(f"{a:.1f} rad/s (ν = {nu:.1%})" for a, nu in modes) or "none"
            lines.append(f"* {case}, {t.name}: {text}")
        dev = {d: c["peak_deviation"] for d, c in cm.response.items()}
        lines.append(f"* {case}: response check of the fit (its steady-state peaks against "
                     "the table's): " + ", ".join(f"{d} {v:+.2%}" for d, v in dev.items()))
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- fit table
def block_fit_table(quick: bool) -> str:
    """``bench/fit_accuracy.py --markdown`` (every table, M = 7, 10, 14)."""
    args = ["--case", "stratum", "--orders", "5"] if quick else ["--orders", "7", "10", "14"]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "fit.md"
        subprocess.run([sys.executable, str(ROOT / "bench" / "fit_accuracy.py"), *args,
                        "--markdown", str(out)], check=True, stdout=subprocess.DEVNULL)
        text = out.read_text()
    return "\n".join(ln for ln in text.splitlines() if not ln.startswith("<!--")) + "\n"


# ---------------------------------------------------------------------------- parameter study
STUDY_ARGS = ["--soil", "stratum", "--vary", "soil_stiffness=0.5:1.5:11", "--vary",
              "e_r=5e-4,8.333e-4,1.2e-3", "--limit-displacement", "5e-4"]
QUICK_ARGS = ["--soil", "stratum", "--vary", "soil_stiffness=0.5,1.5", "--vary",
              "e_r=5e-4,1.2e-3", "--limit-displacement", "5e-4", "--beta0", "6",
              "--t-end", "32"]


def block_parameter_study(quick: bool, figure: Path | None) -> str:
    """The design study of ``docs/parameter_studies.md``: the command, and what it shows
    with the numbers of its ``sweep.csv``."""
    from cosim.sweep import read_rows

    args = QUICK_ARGS if quick else STUDY_ARGS
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "design"
        subprocess.run([sys.executable, "-m", "cosim.cli", "sweep", *args, "--workers", "2",
                        "-o", str(out)], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, cwd=ROOT)
        rows = [r for r in read_rows(out / "sweep.csv") if r["status"] == "ok"]
        if figure is not None:
            shutil.copy(out / "sweep.png", figure)
    limit = 5e-4
    cmd = "cosim sweep " + " ".join(args) + " -o results/design"
    alphas = sorted({float(r["soil_stiffness"]) for r in rows})
    ers = sorted({float(r["e_r"]) for r in rows})
    e_mid = min(ers, key=lambda e: abs(e - 8.333e-4))

    def row(alpha, er):
        return next(r for r in rows if float(r["soil_stiffness"]) == alpha
                    and float(r["e_r"]) == er)

    def pk(alpha, er, d):
        return float(row(alpha, er)[f"peak_{d}"])

    over = [r for r in rows if str(r["over_limit"]) == "1"]
    lines = ["```bash", cmd, "```", "",
             f"{len(rows)} cases ({len(alphas)} soil stiffness factors x {len(ers)} "
             f"eccentricities); {len(over)} of them with a peak of w or u above "
             f"{limit * 1e3:g} mm.", ""]
    a_lo, a_hi = alphas[0], alphas[-1]
    for er in ers:
        u = [pk(a, er, "u") for a in alphas]
        w = [pk(a, er, "w") for a in alphas]
        bad_u = [a for a in alphas if pk(a, er, "u") > limit]
        bad_w = [a for a in alphas if pk(a, er, "w") > limit]
        lines.append(
            f"* e_r = {er * 1e3:.3g} mm: peak u {min(u):.2e} to {max(u):.2e} m "
            f"(at omega_r = {float(row(a_lo, er)['omega_at_peak_u']):.1f} rad/s for "
            f"alpha = {a_lo:g}, {float(row(a_hi, er)['omega_at_peak_u']):.1f} rad/s for "
            f"alpha = {a_hi:g}), peak w {min(w):.2e} to {max(w):.2e} m; over the limit in u "
            + (f"for alpha = {', '.join(f'{a:g}' for a in bad_u)}" if bad_u else "for no soil")
            + ", in w " + (f"for alpha = {', '.join(f'{a:g}' for a in bad_w)}" if bad_w
                           else "for no soil") + ".")
    lines += ["", f"With the paper's eccentricity (e_r = {e_mid * 1e3:.3g} mm): w "
              f"{pk(a_lo, e_mid, 'w'):.2e} m at alpha = {a_lo:g} and "
              f"{pk(1.0, e_mid, 'w') if 1.0 in alphas else float('nan'):.2e} m at alpha = 1; "
              f"phi L {pk(a_lo, e_mid, 'phiL'):.2e} m at alpha = {a_lo:g} and "
              f"{pk(a_hi, e_mid, 'phiL'):.2e} m at alpha = {a_hi:g}."]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- pages
def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the block ``name`` holding ``body``; the block must exist."""
    pattern = re.compile(rf"(<!-- make:{re.escape(name)} -->\n)(.*?)(<!-- /make:"
                         rf"{re.escape(name)} -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"docs/make.py: no block '{name}' in the page")
    return pattern.sub(lambda m: m.group(1) + body + m.group(3), text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Blocks: " + ", ".join(PAGES))
    ap.add_argument("blocks", nargs="*", metavar="BLOCK",
                    help="blocks to regenerate (default: all)")
    ap.add_argument("--quick", action="store_true", help="a small case of each block")
    ap.add_argument("--out", metavar="DIR", default=None,
                    help="write the pages here (copies of docs/'s), not into docs/")
    args = ap.parse_args(argv)
    unknown = [b for b in args.blocks if b not in PAGES]
    if unknown:
        ap.error(f"unknown block(s) {', '.join(unknown)}; choose from {', '.join(PAGES)}")
    sys.path.insert(0, str(ROOT))
    out = Path(args.out) if args.out else DOCS
    out.mkdir(parents=True, exist_ok=True)
    for name in args.blocks or list(PAGES):
        page = PAGES[name]
        src = (out / page) if (out / page).exists() else DOCS / page
        text = src.read_text(encoding="utf-8")
        if name == "study":
            body = block_study(args.quick)
        elif name == "fit-table":
            body = block_fit_table(args.quick)
        else:
            body = block_parameter_study(args.quick, out / "design_chart_stratum.png")
        from soil_fmu.files import write_text_atomic

        write_text_atomic(out / page, replace_block(text, name, _stamp(name, args.quick) + body))
        print(f"docs/make.py: {name} -> {out / page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
