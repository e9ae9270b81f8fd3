"""A host that steps the FMUs too coarsely is told, not left to diverge.

The FMUs built together (``cosim build-fmus``) know their plain-coupling steps: the
declared one (peaks within 1 %) and the largest stable one of Jacobi exchange
(:func:`cosim.stability.critical_step`).  In plain coupling (``coupling = 0``, what hosts
run) the platform FMU warns once above the declared step and refuses a step above the
stable one before it runs; a motion a million times its scale (the platform's unbalance
response; the soil's states against their nominals) ends the run with fmi2Error naming
the likely cause; after a refused step the outputs are refused until a step succeeds.
Driven through fmpy (its public FMU2Slave calls, our logger) and the bare C host.
Before (2026-12-22): fmpy, libcosim and another SSP engine above the stable step reached
3e10 m within 1 s and 1e147 m before the soil refused a step.
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import network_model
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from cosim import api
from cosim.nativebuild import find_compiler, fmi_include_dir

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(find_compiler() is None, reason="native FMUs: a C compiler")]
PORTS = ("w", "u", "phi")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    d = tmp_path_factory.mktemp("runaway")
    fmus = api.build_fmus(network_model(3, 2)[0], d, backend="native")
    assert fmus.declared.h < fmus.critical_step  # 5e-5 s and 6.6e-3 s here
    return fmus


class Host:
    """One FMU in fmpy, its log kept."""

    def __init__(self, path, name):
        md = read_model_description(str(path))
        self.log = []

        def log(env, inst, status, category, message):
            self.log.append((status, message.decode()))

        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(log)
        self._keep = log
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, callbacks=self._cb)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def plain_steps(fmus, h, n):
    """Jacobi with zero-order hold at ``h`` for ``n`` steps, as a plain host couples the
    pair: (steps done, the platform, the soil, the exception that stopped it)."""
    soil, plat = Host(fmus.soil, "soil"), Host(fmus.rotor, "platform")
    motion = [plat.vr[p] for p in PORTS] + [plat.vr[f"v_{p}"] for p in PORTS]
    soil_in = [soil.vr[p] for p in PORTS] + [soil.vr[f"v_{p}"] for p in PORTS]
    f_out, f_in = [soil.vr[f"f_{p}"] for p in PORTS], [plat.vr[f"f_{p}"] for p in PORTS]
    done, stop = 0, None
    try:
        for k in range(n):
            soil.fmu.setReal(soil_in, plat.fmu.getReal(motion))
            plat.fmu.setReal(f_in, soil.fmu.getReal(f_out))
            soil.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            plat.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            done += 1
    except FMICallException as exc:  # fmpy raises on fmi2Error
        stop = exc
    return done, plat, soil, stop


def test_a_step_above_the_stable_one_is_refused_before_it_runs(built):
    h = 1.5 * built.critical_step
    done, plat, soil, stop = plain_steps(built, h, 10)
    assert done == 0 and stop is not None
    (msg,) = [m for s, m in plat.log if s == 3 and "step refused" in m]
    assert f"above {built.critical_step:g} s" in msg and "plain coupling" in msg, msg
    assert f"declared step, {built.declared.h:g} s" in msg, msg
    with pytest.raises(FMICallException):  # the outputs are refused after it
        plat.fmu.getReal([plat.vr["w"]])
    assert any("the last fmi2DoStep was refused" in m for _, m in plat.log)
    # the state is as before the refused step: going back to it takes outputs again
    plat.fmu.setFMUstate(plat.fmu.getFMUstate())
    assert plat.fmu.getReal([plat.vr["w"]]) == [0.0]
    plat.close()
    soil.close()


def test_above_the_declared_step_a_warning_once_and_the_run_goes_on(built):
    for h, warnings in ((built.declared.h, 0), (20 * built.declared.h, 1)):
        done, plat, soil, stop = plain_steps(built, h, 200)
        assert stop is None and done == 200
        said = [m for s, m in plat.log if s == 1 and "above the declared step" in m]
        assert len(said) == warnings, plat.log
        plat.close()
        soil.close()


def test_a_motion_a_million_times_its_scale_ends_the_run_naming_the_cause(built):
    # a soil force no soil gives; a motion a diverging host reaches
    for fmu, var, value, h, said in ((built.rotor, "f_w", 1e22, 1e-5, "times its scale"),
                                     (built.soil, "w", 1e9, 1e-3, "times its nominal")):
        side = Host(fmu, var)
        side.fmu.setReal([side.vr[var]], [value])
        with pytest.raises(FMICallException):
            side.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
        (msg,) = [m for s, m in side.log if s == 3 and "step refused" in m]
        assert said in msg and "diverges" in msg, msg
        side.close()


def test_the_bare_c_host_is_refused_the_unstable_step(built, tmp_path):
    host = tmp_path / "fmu_host"
    subprocess.run([find_compiler(), "-std=c99", "-O1", f"-I{fmi_include_dir()}",
                    str(Path(__file__).parent / "c" / "fmu_host.c"), "-o", str(host),
                    "-ldl", "-lm"], check=True)
    d = tmp_path / "platform"
    with zipfile.ZipFile(built.rotor) as z:
        z.extractall(d)
    md = read_model_description(str(built.rotor))
    if not sys.platform.startswith("linux"):
        pytest.skip("the C host loads the linux64 binary")
    (lib,) = (d / "binaries" / "linux64").glob("*.so")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for h, code, said in ((built.critical_step * 0.99, 0, "above the declared step"),
                          (built.critical_step * 1.5, 6, "the largest step at which plain")):
        res = subprocess.run([str(host), str(lib), md.guid, (d / "resources").as_uri(),
                              "steps", repr(h), "3", str(vr["m_f"]), "18000.0",
                              str(vr["w"])], capture_output=True, text=True, timeout=120)
        assert res.returncode == code and said in res.stderr, res.stderr
