"""System Structure and Parameterization (SSP 1.0) of the coupled platform and soil.

``system.ssp`` is a zip archive with ``SystemStructure.ssd`` and the two FMUs under
``resources/``.  The connections are the plain ones a generic importer can execute:

    platform.q   -> soil.q,      platform.v_q -> soil.v_q,      soil.f_q -> platform.f_q

(``q`` = the physical ports w, u [m], phi [rad] of the model's DOFs), with the platform's
parameters (the paper's data and the speed profile) bound as parameter values and the
paper's run as default experiment.
Generic masters (fmpy's ``simulate_ssp``, libcosim, OMSimulator) couple these by Jacobi
iteration with zero-order hold, which the stiff soil feedthrough makes stable only for small
steps (about 0.2-0.5 ms for the paper's cases, see ``cosim stability``) and accurate (peaks
within 1 %) only for smaller ones still (``cosim.accuracy``: tens of microseconds); our own
master's default algorithm is stable at any step and accurate at 1 ms.  Neither fmpy nor
OMSimulator reads the SSP's stop time or step: pass them (``recommended_step``).
"""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from soil_fmu.files import replacing
from ssi_kernel.constants import PORT_OF_DOF

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
STEP_ANNOTATION = "org.ssi-cosim.step"
#: OMSimulator imports an SSP only with its own annotation on the root system (without it:
#: "[NewSystem] internal error" and an abort); it takes the step from there
OMS_ANNOTATION = "org.openmodelica"


def _connectors(parent, variables):
    cons = ET.SubElement(parent, f"{{{SSD}}}Connectors")
    for name, kind in variables:
        c = ET.SubElement(cons, f"{{{SSD}}}Connector", {"name": name, "kind": kind})
        ET.SubElement(c, f"{{{SSC}}}Real")


def _parameters(parent, values: dict, name: str):
    pb = ET.SubElement(ET.SubElement(parent, f"{{{SSD}}}ParameterBindings"),
                       f"{{{SSD}}}ParameterBinding")
    pv = ET.SubElement(pb, f"{{{SSD}}}ParameterValues")
    ps = ET.SubElement(pv, f"{{{SSV}}}ParameterSet", {"version": "1.0", "name": name})
    params = ET.SubElement(ps, f"{{{SSV}}}Parameters")
    for key, val in values.items():
        p = ET.SubElement(params, f"{{{SSV}}}Parameter", {"name": key})
        if isinstance(val, int) and not isinstance(val, bool):
            ET.SubElement(p, f"{{{SSV}}}Integer", {"value": str(val)})
        else:
            ET.SubElement(p, f"{{{SSV}}}Real", {"value": repr(float(val))})


def write_ssp(path, soil_fmu, rotor_fmu, dofs, platform_parameters: dict,
              stop_time: float = 250.0, step_size: float | None = None) -> Path:
    """Write ``path`` (``system.ssp``, SSP 1.0) with copies of the two FMUs.

    Parameters
    ----------
    path : path
        The ``.ssp`` to write.
    soil_fmu, rotor_fmu : path
        The FMUs (copied into the archive).
    dofs : list of str
        The interface DOFs (w, u, phiL or their ports w, u, phi: connections platform
        motion -> soil, soil force -> platform).
    platform_parameters : dict
        Parameter bindings of the platform (:func:`cosim.master.platform_parameters`).
    stop_time : float
        The default experiment's stop time [s].
    step_size : float, optional
        The communication step [s] for plain importers (Jacobi with zero-order hold,
        :func:`cosim.accuracy.accurate_step`), written as an annotation of the default
        experiment (``org.ssi-cosim.step``: SSP 1.0 has no step size of its own) and as
        OMSimulator's fixed-step master on the root system (``org.openmodelica``).

    Returns
    -------
    Path
    """
    dofs = [PORT_OF_DOF.get(d, d) for d in dofs]
    ET.register_namespace("ssd", SSD)
    ET.register_namespace("ssc", SSC)
    ET.register_namespace("ssv", SSV)
    ET.register_namespace("oms", OMS)
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription",
                      {"version": "1.0", "name": "RotorPlatformOnPileGroup"})
    system = ET.SubElement(root, f"{{{SSD}}}System", {"name": "system"})
    elements = ET.SubElement(system, f"{{{SSD}}}Elements")
    soil = ET.SubElement(elements, f"{{{SSD}}}Component",
                         {"name": "soil", "type": "application/x-fmu-sharedlibrary",
                          "source": "resources/SoilImpedance.fmu"})
    _connectors(soil, [(d, "input") for d in dofs] + [(f"v_{d}", "input") for d in dofs]
                + [(f"f_{d}", "output") for d in dofs])
    plat = ET.SubElement(elements, f"{{{SSD}}}Component",
                         {"name": "platform", "type": "application/x-fmu-sharedlibrary",
                          "source": "resources/RotorPlatform.fmu"})
    _connectors(plat, [(f"f_{d}", "input") for d in dofs] + [(d, "output") for d in dofs]
                + [(f"v_{d}", "output") for d in dofs])
    _parameters(plat, platform_parameters, "platform")
    conns = ET.SubElement(system, f"{{{SSD}}}Connections")
    for d in dofs:
        for name in (d, f"v_{d}"):
            ET.SubElement(conns, f"{{{SSD}}}Connection",
                          {"startElement": "platform", "startConnector": name,
                           "endElement": "soil", "endConnector": name})
        ET.SubElement(conns, f"{{{SSD}}}Connection",
                      {"startElement": "soil", "startConnector": f"f_{d}",
                       "endElement": "platform", "endConnector": f"f_{d}"})
    if step_size:  # OMSimulator's fixed-step master at the declared step
        ann = ET.SubElement(ET.SubElement(system, f"{{{SSD}}}Annotations"),
                            f"{{{SSC}}}Annotation", {"type": OMS_ANNOTATION})
        info = ET.SubElement(ET.SubElement(ann, f"{{{OMS}}}Annotations"),
                             f"{{{OMS}}}SimulationInformation")
        ET.SubElement(info, f"{{{OMS}}}FixedStepMaster",
                      {"description": "oms-ma", "stepSize": repr(float(step_size))})
    de = ET.SubElement(root, f"{{{SSD}}}DefaultExperiment",
                       {"startTime": "0.0", "stopTime": repr(float(stop_time))})
    if step_size:
        ann = ET.SubElement(ET.SubElement(de, f"{{{SSD}}}Annotations"), f"{{{SSC}}}Annotation",
                            {"type": STEP_ANNOTATION})
        ET.SubElement(ann, "step", {"size": repr(float(step_size)), "unit": "s",
                                    "algorithm": "Jacobi, zero-order hold"})
    ET.indent(root)
    path = Path(path)
    with replacing(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd",
                   ET.tostring(root, encoding="UTF-8", xml_declaration=True))
        z.write(soil_fmu, "resources/SoilImpedance.fmu")
        z.write(rotor_fmu, "resources/RotorPlatform.fmu")
    return path


def extract_ssp(path, dest) -> Path:
    """Unpack an SSP (libcosim reads the unpacked directory)."""
    dest = Path(dest)
    if dest.exists():
        shutil.rmtree(dest)
    with zipfile.ZipFile(path) as z:
        z.extractall(dest)
    return dest


def recommended_step(path) -> float | None:
    """The step of :func:`write_ssp`'s annotation (None if there is none)."""
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    for ann in root.iter(f"{{{SSC}}}Annotation"):
        if ann.get("type") == STEP_ANNOTATION:
            return float(ann.find("step").get("size"))
    return None
