"""A two-parameter study on a local Dask cluster, with its design chart.

The foundation mass and the soil's stiffness are varied around the paper's case (the
built-in stratum, vector-fitted), one run-up per case, on a local cluster of worker
processes that the study starts on 127.0.0.1 and stops when it ends; the rows arrive in
``OUT/sweep.csv`` as the cases finish, the chart is ``OUT/sweep.png``.

    python examples/dask_sweep.py OUT [--workers 2] [--beta0 1]

A faster run-up (``--beta0 30``) passes the resonances in seconds, for a quick look.
"""

import argparse
import csv

from cosim import api


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="output folder")
    ap.add_argument("--workers", type=int, default=2, help="worker processes")
    ap.add_argument("--beta0", type=float, default=1.0, help="run-up rate [rad/s^2]")
    args = ap.parse_args()

    t_e = 180.0 / args.beta0
    res = api.sweep("stratum",
                    {"m_f": [12000.0, 18000.0, 24000.0], "soil_stiffness": [0.7, 1.0, 1.4]},
                    args.out, base={"beta0": args.beta0, "t_e": t_e, "t_end": 1.2 * t_e},
                    workers=args.workers, fresh=True)
    print(f"{res.ran} cases on {args.workers} workers; rows in {res.csv}, chart {res.chart}")
    with open(res.csv) as f:
        rows = [r for r in csv.DictReader(line for line in f if not line.startswith("#"))]
    print(f"{'m_f [kg]':>9} {'alpha':>6} {'peak u [m]':>11} {'at [rad/s]':>10}")
    for r in sorted(rows, key=lambda r: (float(r["m_f"]), float(r["soil_stiffness"]))):
        print(f"{float(r['m_f']):9.0f} {float(r['soil_stiffness']):6.2f} "
              f"{float(r['peak_u']):11.4e} {float(r['omega_at_peak_u']):10.2f}")


if __name__ == "__main__":
    main()
