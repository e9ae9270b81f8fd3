"""Setting up and running the co-simulation of a soil FMU and a rotor-platform FMU."""

from __future__ import annotations

import warnings
from pathlib import Path

from ssi_kernel.constants import (
    DOF6_ORDER,
    DOF_ORDER,
    MAX_SUBSTEP,
    PLATFORM_INPUTS,
    PORT_OF_DOF,
    SCALED_ROTATIONS,
)
from ssi_kernel.rigid_platform import ScaledPlatform, parameters_of
from ssi_kernel.speed import SpeedProfile

from ..grid import output_every, step_count
from ..interrupt import DeferredInterrupt
from .algorithms import ALGORITHMS, DEFAULT_ALGORITHM, make_algorithm
from .books import CosimResult
from .errors import CosimError
from .fmu_sides import FMUPlatform, FMUSoil
from .loop import run_loop

PLATFORM_DATA = PLATFORM_INPUTS  # the platform FMU's data parameters (physical ports: no L)


def matrix_names(name: str, rows: int, cols: int) -> list[str]:
    """FMU variable names ``name[i,j]`` (1-based), row-major."""
    return [f"{name}[{i + 1},{j + 1}]" for i in range(rows) for j in range(cols)]


def platform_parameters(platform, profile: SpeedProfile) -> dict:
    """Start values of the platform FMU's parameters for a platform and a speed profile.

    Parameters
    ----------
    platform : ssi_kernel.platform.Platform or ssi_kernel.rigid_platform.ScaledPlatform
    profile : ssi_kernel.speed.SpeedProfile
        A run-up (eq. 21), a coast-down or a constant speed: the profiles the platform FMU
        offers (``profile`` = 0, 1, 2 with ``beta0, t_E, omega0, t_hold``).

    Returns
    -------
    dict
        Parameter name -> value.
    """
    if not isinstance(profile, SpeedProfile):
        raise CosimError("profile must be a ssi_kernel.speed.SpeedProfile")
    if isinstance(platform, ScaledPlatform):  # six DOFs: the rigid platform's numbers
        par = parameters_of(platform.platform)
    else:
        par = {k: getattr(platform, k) for k in PLATFORM_DATA}
    t, w = profile.t, profile.omega
    if len(t) == 2 and w[0] == 0.0 and w[1] > 0:
        par.update({"profile": 0, "beta0": w[1] / t[1], "t_E": t[1]})
    elif len(t) == 1:
        par.update({"profile": 2, "omega0": float(w[0])})
    elif len(t) in (2, 3) and w[-1] == 0.0 and w[0] > 0:
        t_hold = t[1] if len(t) == 3 else 0.0
        par.update({"profile": 1, "omega0": float(w[0]), "beta0": w[0] / (t[-1] - t_hold),
                    "t_hold": t_hold})
    else:
        raise CosimError("the platform FMU supports run-up, coast-down and constant-speed "
                         f"profiles; '{profile.describe()}' is none of these")
    return par


def simulate_cosim(soil_fmu: Path, rotor_fmu: Path, platform, profile, step: float, *,
                   algorithm: str = DEFAULT_ALGORITHM, output_step: float | None = None,
                   writer=None, progress: bool = False,
                   divergence_ratio: float = 0.5, trace=None) -> CosimResult:
    """Co-simulate the two FMUs over ``profile.t_end`` with the communication step ``step``.

    Parameters
    ----------
    soil_fmu, rotor_fmu : path
        The soil FMU and the rotor-platform FMU (``cosim.fmubuild``), with the same DOFs.
    platform : ssi_kernel.platform.Platform
    profile : ssi_kernel.speed.SpeedProfile
    step : float
        Communication step h [s]; must divide the run.
    algorithm : str
        One of ``ALGORITHMS``.
    output_step : float, optional
        Rows every ``output_step`` [s] (a multiple of ``step``); peaks use every step.
    writer : cosim.results.ResultWriter, optional
        Receives the rows as they are produced.
    progress : bool
        Show a progress bar.
    divergence_ratio : float
        Stop when the interface energy residual exceeds this fraction of the rotor work.
    trace : cosim.fmi.Trace, optional
        Write every FMI call of both FMUs (the step loop then goes through fmpy's
        wrappers: slower, the same results).

    Returns
    -------
    CosimResult

    Raises
    ------
    CosimError, CosimDiverged, cosim.fmi.FMUError, cosim.grid.SimulationError
    cosim.interrupt.Interrupted
        Ctrl-C, handled between chunks of steps: the FMUs are freed in order and the rows
        written so far stay.
    """
    nsteps = step_count(step, profile.t_end)
    every = output_every(output_step, step)
    if algorithm not in ALGORITHMS:  # before any FMU is loaded
        raise CosimError(f"unknown algorithm {algorithm!r}; choose one of "
                         f"{', '.join(ALGORITHMS)}")
    with DeferredInterrupt() as interrupt:  # Ctrl-C between steps, never inside an FMU
        return _run(soil_fmu, rotor_fmu, platform, profile, step, algorithm, nsteps, every,
                    writer, progress, divergence_ratio, interrupt, trace)


def _run(soil_fmu, rotor_fmu, platform, profile, step, algorithm, nsteps, every, writer,
         progress, divergence_ratio, interrupt, trace=None) -> CosimResult:
    from ..fmi import Slave
    from ..results import RunResult

    soil = Slave(soil_fmu, "soil", trace=trace)
    plat = None
    try:
        plat = Slave(rotor_fmu, "platform", trace=trace)
        order = DOF6_ORDER if any(soil.has(PORT_OF_DOF[d]) for d in DOF6_ORDER) \
            else DOF_ORDER
        sports = [PORT_OF_DOF[d] for d in order if soil.has(PORT_OF_DOF[d])]
        pports = [PORT_OF_DOF[d] for d in order if plat.has(PORT_OF_DOF[d])]
        if sports != pports:
            raise CosimError(f"the soil FMU has the ports {sports} but the platform FMU "
                             f"{pports}")
        if not sports:
            raise CosimError(f"{soil.path.name} has none of the ports w, u, phi (an FMU of "
                             "an older version? rebuild it with `cosim build-fmus`)")
        dofs = [d for d in order if PORT_OF_DOF[d] in sports]  # the results' DOFs
        ports = sports
        n = len(dofs)
        soil.initialize(0.0, {"interface_step": step})
        h_if = float(soil.get(["interface_step"])[0])
        if h_if != step:
            raise CosimError(f"the soil FMU's interface_step is {h_if:g} s after setting it "
                             f"to the communication step {step:g} s; its projected force "
                             "would not match the step")
        D0 = soil.get(matrix_names("D0", n, n)).reshape(n, n)
        D1 = soil.get(matrix_names("D1", n, n)).reshape(n, n)
        SJ = soil.get(matrix_names("SJ", 3 * n, 3 * n)).reshape(3 * n, 3 * n)
        alg = make_algorithm(algorithm, n, step, SJ)
        if alg.needs_rollback:
            for sl in (soil, plat):
                if not sl.md.coSimulation.canGetAndSetFMUstate:
                    raise CosimError(f"algorithm {algorithm!r} rolls the FMUs back, but "
                                     f"{sl.path.name} cannot get and set its state "
                                     "(canGetAndSetFMUstate); use `algorithm=ecp`")
        par = platform_parameters(platform, profile)
        par["coupling"] = alg.platform_coupling
        par["max_substep"] = min(MAX_SUBSTEP, step)
        if alg.carries_feedthrough:
            par.update(zip(matrix_names("K_if", n, n), D0.ravel()))
            par.update(zip(matrix_names("C_if", n, n), D1.ravel()))
        if alg.platform_coupling == 1:
            par.update(zip(matrix_names("SJ", 3 * n, 3 * n), SJ.ravel()))
        plat.initialize(0.0, par)
        s_side, p_side = FMUSoil(soil, ports), FMUPlatform(plat, ports)
        # the soil starts at the platform's state (at rest)
        p0, L = p_side.outputs(), alg.lay
        s_side.set_inputs(L.motion(p0[L.q], p0[L.v]))
        with warnings.catch_warnings():
            # a diverging run overflows inside the FMUs before they refuse a step; the
            # master reports the divergence itself
            warnings.filterwarnings("ignore", "(overflow|invalid value)", RuntimeWarning)
            scale = [platform.L if d in SCALED_ROTATIONS else 1.0 for d in dofs]
            return run_loop(alg, s_side, p_side, dofs, nsteps, step, every, writer, progress,
                            divergence_ratio, RunResult, interrupt=interrupt, scale=scale,
                            speed=profile.speed)
    finally:
        soil.close()
        if plat is not None:
            plat.close()
