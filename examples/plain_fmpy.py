"""Couple the two FMUs with plain fmpy: no import of this project.

A user who only has the FMUs (``cosim build-fmus --soil MODEL.json -o FMUS``) runs them in
an fmpy loop of their own: at every communication point the platform's motion goes to the
soil, the soil's force (for that motion) to the platform, then both step -- Jacobi with
zero-order hold at the step the FMUs declare (their DefaultExperiment), which keeps the
run-up's peaks within 1 % for the platform they were built for.  The histories are then
compared with the results CSV of ``cosim simulate`` for the same case.

    python examples/plain_fmpy.py FMUS RESULT.csv [--stop-time T]

Prints the peak of each DOF from both and their relative difference.
"""

import argparse
import csv
import json
import zipfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

#: the model's DOFs -> the FMUs' ports (planar; six DOFs); the rotations' scaled DOFs
#: (phiL = phi L, rxL = rx L, ...) are physical angles on the ports
PORT_OF_DOF = {"w": "w", "u": "u", "phiL": "phi", "ux": "ux", "uy": "uy", "uz": "uz",
               "rxL": "rx", "ryL": "ry", "rzL": "rz"}


def open_slave(path, name):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, md, {v.name: v.valueReference for v in md.modelVariables}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmus", help="folder with SoilImpedance.fmu and RotorPlatform.fmu")
    ap.add_argument("results", help="results CSV of cosim simulate for the same case")
    ap.add_argument("--stop-time", type=float, default=None,
                    help="end of the run [s] (default: the CSV's last row)")
    args = ap.parse_args()

    soil_path, plat_path = f"{args.fmus}/SoilImpedance.fmu", f"{args.fmus}/RotorPlatform.fmu"
    with zipfile.ZipFile(soil_path) as z:  # the model's DOFs and its scaling length L
        model = json.loads(z.read("resources/model.json"))
    L = model["scaling_length"]
    ports = [PORT_OF_DOF[d] for d in model["dofs"]]
    # the results CSV: planar rocking as phiL [m] (phi L), six-DOF rotations in rad
    column = {p: "phiL" if p == "phi" else p for p in ports}
    scale = {p: L if p == "phi" else 1.0 for p in ports}

    with open(args.results) as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    head, data = rows[0], np.array(rows[1:], float)
    t_csv = data[:, head.index("t")]
    q_csv = np.column_stack([data[:, head.index(column[p])] / scale[p] for p in ports])

    soil, md, vs = open_slave(soil_path, "soil")
    plat, _, vp = open_slave(plat_path, "platform")
    h = float(md.defaultExperiment.stepSize)
    t_end = args.stop_time or float(t_csv[-1])
    out_every = round((t_csv[1] - t_csv[0]) / h)
    motion = [vp[p] for p in ports] + [vp[f"v_{p}"] for p in ports]
    soil_in = [vs[p] for p in ports] + [vs[f"v_{p}"] for p in ports]
    force_out, force_in = [vs[f"f_{p}"] for p in ports], [vp[f"f_{p}"] for p in ports]
    q_out = [vp[p] for p in ports]

    n = round(t_end / h)
    got = [plat.getReal(q_out)]
    for k in range(n):
        t = k * h
        soil.setReal(soil_in, plat.getReal(motion))  # platform motion -> soil
        plat.setReal(force_in, soil.getReal(force_out))  # soil force -> platform
        soil.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        plat.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        if (k + 1) % out_every == 0:
            got.append(plat.getReal(q_out))
    for fmu in (soil, plat):
        fmu.terminate()
        fmu.freeInstance()

    got = np.array(got)
    m = min(len(got), len(q_csv))
    print(f"plain fmpy loop: Jacobi, zero-order hold, h = {h:g} s (the FMUs' declared "
          f"step), {n} steps to t = {t_end:g} s")
    for i, p in enumerate(ports):
        a, b = np.abs(got[:m, i]).max(), np.abs(q_csv[:m, i]).max()
        hist = np.abs(got[:m, i] - q_csv[:m, i]).max() / b
        print(f"{p:>4}: peak {a:.5e} (fmpy loop)  {b:.5e} (cosim simulate)  "
              f"difference {abs(a - b) / b:.2%}  history {hist:.2%}")


if __name__ == "__main__":
    main()
