"""One definition of each FMU's variables: the layout tables of ssi_kernel.fmu_layout
give the native modelDescription, the C headers the models include, and the Python FMUs'
variables."""

from __future__ import annotations

import pytest
from fmpy import read_model_description

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.nativebuild import find_compiler
from ssi_kernel import fmu_layout
from ssi_kernel.platform import PLATFORM_PARAMETERS


def test_the_c_headers_are_what_the_tables_give():
    """The checked-in headers are generated (python -m ssi_kernel.fmu_layout --write);
    a table changed without regenerating them fails here."""
    assert fmu_layout._main([]) == 0


def test_the_platform_parameters_are_the_kernels_in_order():
    assert fmu_layout.PLATFORM_PARAMETER_NAMES == tuple(
        p[0] for p in PLATFORM_PARAMETERS if p[0] != "L")


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["soil", "platform"])
def test_native_and_python_fmus_declare_the_same_variables(kind, tmp_path, stratum_vf):
    """The Python FMU declares the table's python blocks with the names, causalities,
    variabilities and descriptions the native FMU has (the native one adds its
    model-exchange states and derivatives)."""
    if find_compiler() is None:
        pytest.skip("no C compiler")
    model, _ = stratum_vf
    md = {}
    for backend in ("native", "python"):
        d = tmp_path / backend
        fmu = (build_soil_fmu(model, d / "S.fmu", backend=backend) if kind == "soil" else
               build_rotor_fmu(model.dofs, d / "R.fmu", backend=backend))
        md[backend] = [(v.name, v.causality, v.variability, v.description)
                       for v in read_model_description(str(fmu)).modelVariables]
    native = [v for v in md["native"] if v[1] != "local"]
    assert md["python"] == native
