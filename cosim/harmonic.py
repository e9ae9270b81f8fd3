"""Harmonic check of a soil FMU against its model: drive, closed form, amplitude and phase.

The FMU is driven by ``q(t) = Re(Q e^{i W t})`` [m, rad] with the exact cubic Hermite data
of the sinusoid on every step, starting at rest in its internal states.  Its force then is,
in closed form, ``f(t) = Re(K(iW) Q e^{iWt}) - Re(C e^{At} x_ss(0))`` [N, N m] with
``x_ss(0) = (iW - A)^-1 B Q``: the harmonic part plus the decaying transient of the states.
"""

from __future__ import annotations

import shutil

import numpy as np
from scipy import linalg

from ssi_kernel.lti import hermite_to_taylor


def drive_soil_fmu(slave, dofs, Q, W: float, h: float, n_steps: int):
    """Step an initialised soil ``Slave`` through ``q = Re(Q e^{iWt})``; returns ``(t, F)``
    with ``F[k]`` the force output at ``t[k] = k h`` (``n_steps + 1`` rows)."""
    n = len(dofs)
    inp = slave.port(list(dofs) + [f"{p}_{d}" for p in ("v", "a", "j") for d in dofs])
    out = slave.port([f"f_{d}" for d in dofs])
    t = np.arange(n_steps + 1) * h
    z = np.asarray(Q)[None] * np.exp(1j * W * t[:, None])
    q, v = z.real, (1j * W * z).real
    F = np.zeros((n_steps + 1, n))
    for k in range(n_steps):
        a, j = hermite_to_taylor(q[k], v[k], q[k + 1], v[k + 1], h)
        inp.set(np.concatenate([q[k], v[k], a, j]))
        F[k] = out.get()
        slave.do_step(h)
    inp.set(np.concatenate([q[n_steps], v[n_steps], np.zeros(2 * n)]))
    F[n_steps] = out.get()
    return t, F


def closed_form_force(model, Q, W: float, t):
    """``(exact, transient)`` at the times ``t``: the force of the model started at rest,
    and the transient ``Re(C e^{At} x_ss(0))`` it contains (with a minus sign)."""
    Q = np.asarray(Q, dtype=float)
    xss0 = np.linalg.solve(1j * W * np.eye(model.n_states) - model.A, model.B @ Q)
    transient = np.array([(model.C @ linalg.expm(model.A * tk) @ xss0).real for tk in t])
    K = model.frequency_response([W])[0]
    exact = ((K @ Q)[None] * np.exp(1j * W * np.asarray(t)[:, None])).real - transient
    return exact, transient


def harmonic_amplitude(t, F, transient, W: float, t_from: float):
    """Complex amplitude ``c`` of ``F + transient ~ Re(c e^{iWt})`` for ``t > t_from``, by
    least squares (to compare with ``K(iW) Q``)."""
    sel = np.asarray(t) > t_from
    E = np.exp(1j * W * np.asarray(t)[sel])
    c = np.linalg.lstsq(np.column_stack([E.real, -E.imag]), F[sel] + transient[sel],
                        rcond=None)[0]
    return c[0] + 1j * c[1]


def drive_me_fmu(fmu_path, inputs, names, outputs, t_out, rtol: float = 1e-10):
    """Integrate a model-exchange FMU with fmpy's CVode wrapper, the inputs set inside
    every right-hand-side evaluation.

    fmpy's ``simulate_fmu`` sets inputs at its output points only and holds them in
    between (a zero-order hold of the input at the output interval); here ``inputs(t)``
    is evaluated at every time CVode asks for.

    Parameters
    ----------
    fmu_path : path
        An FMU with model exchange.
    inputs : callable
        ``inputs(t)`` -> values of the input variables ``names`` at ``t`` [s].
    names, outputs : list of str
        Input and output variable names.
    t_out : array_like
        Output times [s], starting at 0.
    rtol : float
        CVode's relative tolerance (absolute: rtol times the states' nominal values).

    Returns
    -------
    ndarray, shape (len(t_out), len(outputs))
    """
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model
    from fmpy.sundials import CVodeSolver

    md = read_model_description(str(fmu_path))
    d = extract(str(fmu_path))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=d,
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    vin, vout = [vr[n] for n in names], [vr[n] for n in outputs]
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal(vin, list(inputs(0.0)))
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()

    def set_time(t):
        fmu.setTime(t)
        fmu.setReal(vin, list(inputs(t)))

    solver = CVodeSolver(nx=md.numberOfContinuousStates, nz=0, get_x=fmu.getContinuousStates,
                         set_x=fmu.setContinuousStates, get_dx=fmu.getDerivatives,
                         get_z=fmu.getEventIndicators,
                         get_nominals=fmu.getNominalsOfContinuousStates, set_time=set_time,
                         input=None, startTime=0.0, maxStep=1e-3, relativeTolerance=rtol,
                         maxNumSteps=100000)
    rows = [fmu.getReal(vout)]
    time = 0.0
    for t1 in t_out[1:]:
        _, _, time = solver.step(time, t1)
        set_time(time)
        fmu.completedIntegratorStep()
        rows.append(fmu.getReal(vout))
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(d, ignore_errors=True)
    return np.array(rows)
