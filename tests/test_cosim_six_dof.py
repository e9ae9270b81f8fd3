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
@pytest.mark.parametrize("step, bound", [(1e-3, 2e-7), (5e-3, 4e-7)])
def test_six_dof_cosimulation_against_the_converged_reference(step, bound):
    """ECP at 1 and 5 ms, every DOF's history within the bound of its peak (the planar
    targets are 1e-5 and 1e-4); what is left is the Hermite representation of the rotor
    force on the platform's 1 ms substeps, (omega h)^4 / 384 = 3.4e-8 at 60 rad/s."""
    soil, *_ = network_model(6, 2, seed=11, dofs=SIX)
    platform = _block_platform()
    prof = run_up(beta0=20.0, t_e=3.0, t_f=4.0)
    sim = api.simulate(soil, platform=platform, profile=prof, mode="cosim", step=step,
                       output_step=step)
    ref = api.reference(soil, platform=platform, profile=prof, output_step=step)
    assert max(ref.error.values()) < 1e-10
    assert sim.run.dofs == SIX
    errors = history_errors(sim.run, ref.run)
    worst = max(max(e) for e in errors.values())
    # 1.8e-8 at 1 ms, 3.0e-8 at 5 ms
    assert worst < bound, errors
    assert abs(sim.cosim.energy_residual) < 1e-9 * sim.cosim.rotor_work


def test_the_six_dof_platform_fmu_alone_against_solve_ivp(tmp_path):
    """The six-DOF rotor-platform FMU (Python, physical ports: rotations in rad, moments
    in N m) with a spinning rotor (J_p > 0, constant speed) and a prescribed soil force
    held over each step, against solve_ivp of ``M q'' + G(Omega) q' = F_rotor - f``; its
    parameters are the platform file's numbers, its variables conform (fmpy's check)."""
    import math

    import numpy as np
    from scipy.integrate import solve_ivp

    from cosim.fmi import Slave
    from cosim.fmubuild import build_rotor_fmu, validate
    from cosim.master import platform_parameters
    from ssi_kernel.rigid_platform import DOFS
    from ssi_kernel.speed import constant

    platform = _block_platform(polar=4.0e3)
    prof = constant(60.0, 1.0)
    path = build_rotor_fmu(SIX, tmp_path / "RotorPlatform.fmu",
                           platform_parameters(platform.scaled(1.0), prof), backend="python")
    assert validate(path) == []
    f_soil = np.array([2e3, -1e3, 5e2, 3e2, -4e2, 1e2])  # N, N m: held constant
    h, m = 1e-3, 1000
    with Slave(path, "platform") as sl:
        sl.initialize(0.0, {"max_substep": h})
        sl.port([f"f_{d}" for d in DOFS]).set(f_soil)
        out = sl.port(list(DOFS))
        q = []
        for _ in range(m):
            sl.do_step(h)
            q.append(out.get())
    q = np.array(q)
    M = platform.mass_matrix()
    G = platform.rotor.gyroscopic(60.0)
    rot = platform.rotor
    me, e1, r = rot.body.mass * rot.eccentricity, rot.e1, np.asarray(rot.body.centre)

    def rhs(t, z):
        psi = 60.0 * t
        F = me * 3600.0 * (math.cos(psi) * e1 - math.sin(psi) * np.array([0, 0, 1.0]))
        gen = np.concatenate([F, np.cross(r, F)])
        return np.concatenate([z[6:], np.linalg.solve(M, gen - f_soil - G @ z[6:])])
    t = h * np.arange(1, m + 1)
    sol = solve_ivp(rhs, (0, t[-1]), np.zeros(12), method="DOP853", rtol=1e-12,
                    atol=1e-16, t_eval=t)
    ref = sol.y[:6].T
    err = np.abs(q - ref).max(axis=0) / np.abs(ref).max(axis=0)
    # 1.1e-8 here: the rotor force's Hermite form, (60 h)^4 / 384 = 3.4e-8
    assert err.max() < 5e-8, err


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
