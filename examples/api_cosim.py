"""The same system through the Python API: the FMUs co-simulated by our master with the
default coupling (energy-conserving projection, 1 ms), against the results CSV of
``cosim simulate`` (by default the exact monolithic run).

    python examples/api_cosim.py MODEL.json RESULT.csv [--omega0 W --t-end T]

Prints the peak of each DOF from both and their relative difference.
"""

import argparse

import numpy as np

from cosim import api
from cosim.results import read_results
from ssi_kernel.speed import constant, run_up


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", help="soil model JSON (cosim fit)")
    ap.add_argument("results", help="results CSV of cosim simulate for the same case")
    ap.add_argument("--omega0", type=float, default=None,
                    help="constant speed [rad/s] (default: the paper's run-up)")
    ap.add_argument("--t-end", type=float, default=None, help="end of the run [s]")
    args = ap.parse_args()

    profile = (constant(args.omega0, args.t_end) if args.omega0 is not None
               else run_up(t_f=args.t_end) if args.t_end else run_up())
    sim = api.simulate(args.model, profile=profile, mode="cosim")  # ecp, 1 ms, native FMUs
    ref = read_results(args.results)  # column -> array
    q_ref = np.column_stack([ref[d] for d in sim.run.dofs])
    c = sim.cosim
    print(f"cosim.api.simulate: '{c.algorithm}' at {sim.definition['step']:g} s, "
          f"{c.seconds:.2f} s wall time, interface energy residual {c.energy_residual:.2g} J")
    m = min(len(sim.run.t), len(q_ref))
    for i, d in enumerate(sim.run.dofs):
        a, b = np.abs(sim.run.q[:m, i]).max(), np.abs(q_ref[:m, i]).max()
        hist = np.abs(sim.run.q[:m, i] - q_ref[:m, i]).max() / b
        print(f"{d:>4}: peak {a:.6e} (api, co-simulation)  {b:.6e} (cosim simulate)  "
              f"difference {abs(a - b) / b:.1e}  history {hist:.1e}")


if __name__ == "__main__":
    main()
