"""The two FMUs as :class:`~.protocols.SoilSide` and :class:`~.protocols.PlatformSide`
(through :class:`cosim.fmi.Slave` ports: one setReal/getReal per call)."""

from __future__ import annotations

SOIL_OUTPUTS = ("f", "m", "dm", "pf0", "pf1", "pf2")
PLATFORM_OUTPUTS = ("", "v_", "fr_", "pv0_", "pv1_", "pv2_")


def soil_input_names(dofs) -> list[str]:
    """The soil FMU's motion inputs in the order of the soil input vector (``dofs``: the
    FMU's ports w, u, phi)."""
    return list(dofs) + [f"{p}_{d}" for p in ("v", "a", "j") for d in dofs]


class FMUSoil:
    """The soil FMU as a soil side."""

    def __init__(self, slave, dofs):
        self.slave, self.n = slave, len(dofs)
        self._in = slave.port(soil_input_names(dofs))
        self._out = slave.port([f"{p}_{d}" for p in SOIL_OUTPUTS for d in dofs]
                               + ["work", "work_memory"])
        self.set_inputs = self._in.set
        self.outputs = self._out.get
        self.do_step = slave.do_step
        self.save = slave.save
        self.restore = slave.restore


class FMUPlatform:
    """The rotor-platform FMU as a platform side."""

    def __init__(self, slave, dofs):
        self.slave, self.n = slave, len(dofs)
        self._force = slave.port([f"{p}_{d}" for p in ("f", "df") for d in dofs])
        self._proj = slave.port([f"{p}_{d}" for p in ("pf0", "pf1", "pf2") for d in dofs])
        self._out = slave.port([f"{p}{d}" for p in PLATFORM_OUTPUTS for d in dofs]
                               + ["omega_r", "psi"])
        self.set_force = self._force.set
        self.set_projection = self._proj.set
        self.outputs = self._out.get
        self.do_step = slave.do_step
        self.save = slave.save
        self.restore = slave.restore
