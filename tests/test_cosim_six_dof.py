"""Co-simulation in six DOFs: the six-DOF soil FMU and the six-DOF platform FMU coupled by
the master against the converged monolithic reference, on a fully coupled soil with the
rotor off the centre and turned, so that every DOF responds."""

from __future__ import annotations

import pytest
from conftest import network_model
from test_monolithic_six_dof import _block_platform

from cosim import api
from cosim.reference import history_errors
from ssi_kernel.speed import run_up

SIX = ["ux", "uy", "uz", "rxL", "ryL", "rzL"]


@pytest.mark.slow
@pytest.mark.parametrize("polar, step, bound", [(0.0, 1e-3, 2e-7), (0.0, 5e-3, 4e-7),
                                                (4e3, 1e-3, 2e-7), (4e3, 5e-3, 3e-6)])
def test_six_dof_cosimulation_against_the_converged_reference(polar, step, bound):
    """ECP at 1 and 5 ms, every DOF's history within the bound of its peak (the planar
    targets are 1e-5 and 1e-4); what is left is the Hermite representation of the rotor
    force on the platform's 1 ms substeps, (omega h)^4 / 384 = 3.4e-8 at 60 rad/s.  With a
    spinning rotor (J_p = 4000 kg m^2) through the run-up, the monolithic solver holds
    G(omega) over blocks of 0.05 rad/s and the platform FMU over each step (0.02 rad/s at
    1 ms, 0.1 rad/s at 5 ms: its midpoint error grows with the square)."""
    soil, *_ = network_model(6, 2, seed=11, dofs=SIX)
    platform = _block_platform(polar=polar)
    prof = run_up(beta0=20.0, t_e=3.0, t_f=4.0)
    sim = api.simulate(soil, platform=platform, profile=prof, mode="cosim", step=step,
                       output_step=step)
    ref = api.reference(soil, platform=platform, profile=prof, output_step=step)
    # its own convergence: 1e-12 .. 4.2e-10 (spinning: the blocks differ with the step)
    assert max(ref.error.values()) < (1e-10 if polar == 0 else 4e-9)
    assert sim.run.dofs == SIX
    errors = history_errors(sim.run, ref.run)
    worst = max(max(e) for e in errors.values())
    # 1.8e-8 at 1 ms, 3.0e-8 at 5 ms; spinning 2.1e-8, 2.7e-7 (2026-12-18)
    assert worst < bound, errors
    assert abs(sim.cosim.energy_residual) < 1e-9 * sim.cosim.rotor_work


def test_ecp_is_stable_at_every_step_in_six_dofs_and_plain_jacobi_is_not(tmp_path, capsys):
    """``cosim stability`` of the fully coupled six-DOF soil on the off-centre platform: the
    spectral radius of ECP's one-step map stays below 1 from 0.1 to 20 ms; the plain
    importer's Jacobi passes 1 within that range (the test can fail)."""
    import json

    import numpy as np

    from cosim.cli import main

    soil, *_ = network_model(6, 2, seed=11, dofs=SIX)
    mpath = tmp_path / "six.json"
    soil.to_json(mpath)
    pf = tmp_path / "p.json"
    pf.write_text(json.dumps(_block_platform().to_dict()))
    csv = tmp_path / "rho.csv"
    assert main(["stability", str(mpath), "--platform", str(pf), "--h-max", "0.02",
                 "--points", "9", "--csv", str(csv)]) == 0
    out = capsys.readouterr().out
    assert "ecp: stable up to h = 20 ms" in out
    rows = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    head = csv.read_text().splitlines()[0].split(",")
    ecp, plain = rows[:, head.index("ecp")], rows[:, head.index("jacobi-importer")]
    assert ecp.max() < 1.0 and plain.max() > 1.0, (ecp, plain)
