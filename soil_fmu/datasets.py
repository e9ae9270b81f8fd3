"""Built-in impedance datasets.

Two BEM-FEM tables of the paper's pile groups (3x3 group, rows at x = +-s raked 10
degrees, s/d = 5, L/d = 15, Ep/Es = 1000), computed with MultiFEBE 2.0.1 (see
``data/README.md`` for the method and its limits), plus tables generated on demand by
the built-in sources (Wolf cone models, pile-group generator).  Each dataset carries the
dimensional conversion it is meant for (Es, d, cs): the paper's soft soil, Es = 2.5 MPa,
d = 2 m, cs = 400 m/s (a0 = 1 is Omega = 200 rad/s).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources

from .tables import ImpedanceTable, TableError, read_table

#: the paper's soft-soil conversion (section 2)
PAPER_ES = 2.5e6  # Pa
PAPER_D = 2.0  # m
PAPER_CS = 400.0  # m/s


@dataclass(frozen=True)
class Dataset:
    name: str
    description: str
    loader: Callable[[], ImpedanceTable]  # or a six-DOF MatrixTable
    es: float = PAPER_ES
    diameter: float = PAPER_D
    cs: float = PAPER_CS
    paper_order: dict | None = None  # the paper's orders per block, if it is a paper case

    def load(self):
        """The table: an :class:`ImpedanceTable` (planar) or a six-DOF
        :class:`~soil_fmu.matrix_table.MatrixTable`."""
        return self.loader()

    @property
    def six_dof(self) -> bool:
        return self.name.endswith("-6dof")

    @property
    def conversion(self) -> dict:
        return {"es": self.es, "diameter": self.diameter, "cs": self.cs}


def _packaged(filename: str, name: str) -> Callable[[], ImpedanceTable]:
    def load() -> ImpedanceTable:
        ref = resources.files("soil_fmu") / "data" / filename
        table = read_table(f"builtin:{name}", text=ref.read_text())
        return table

    return load


_REGISTRY: dict[str, Dataset] = {}


def register(ds: Dataset) -> None:
    _REGISTRY[ds.name] = ds


register(Dataset(
    "halfspace",
    "BEM-FEM, 3x3 pile group raked 10 deg, floating piles in a homogeneous half-space "
    "(paper case 1)",
    _packaged("halfspace_3x3_theta10.csv", "halfspace"),
    paper_order={"w": 8, "u": 7},
))
register(Dataset(
    "stratum",
    "BEM-FEM, 3x3 pile group raked 10 deg, end-bearing piles in a stratum H/d = 15 on "
    "rigid bedrock (paper case 2)",
    _packaged("stratum_3x3_theta10.csv", "stratum"),
    paper_order={"w": 7, "u": 7},
))

#: a disc foundation for the cone examples: r0 = 5 m, G = 50 MPa, rho = 1900 kg/m3
CONE_G, CONE_NU, CONE_RHO, CONE_R0, CONE_ZETA = 5.0e7, 0.33, 1900.0, 5.0, 0.05
CONE_CS = (CONE_G / CONE_RHO) ** 0.5


def _cone(depth):
    def load() -> ImpedanceTable:
        from .cones import cone_table

        t = cone_table(CONE_G, CONE_NU, CONE_RHO, CONE_R0, depth=depth, zeta=CONE_ZETA,
                       dimensionless=True)
        t.source = "builtin:cone-" + ("halfspace" if depth is None else "layer")
        return t

    return load


def _pile_group(stratum):
    def load() -> ImpedanceTable:
        from .pilegroup import PileGroup, pile_group_table

        t = pile_group_table(PileGroup(rake_deg=10.0, stratum_H_over_d=stratum))
        t.source = "builtin:pilegroup-" + ("halfspace" if stratum is None else "stratum")
        return t

    return load


register(Dataset(
    "pilegroup-halfspace",
    "generator (BDWF + interaction factors), the paper's 3x3 group raked 10 deg, floating "
    "piles in a half-space, 100 points 0 < a0 <= 1",
    _pile_group(None),
))
register(Dataset(
    "pilegroup-stratum",
    "generator (BDWF + interaction factors), the same group end-bearing in a stratum "
    "H/d = 15 on rigid rock",
    _pile_group(15.0),
))
register(Dataset(
    "cone-halfspace",
    "Wolf cones, rigid disc r0 = 5 m on a half-space (G = 50 MPa, nu = 0.33, 5 % damping); "
    "K/(G r0^n) against a0 = Omega r0/cs",
    _cone(None), es=CONE_G, diameter=CONE_R0, cs=CONE_CS,
))
register(Dataset(
    "cone-layer",
    "Wolf cones with reflections, the same disc on a layer H = 20 m over rigid rock",
    _cone(20.0), es=CONE_G, diameter=CONE_R0, cs=CONE_CS,
))

def _cone6(depth):
    def load():
        from .cones import cone_matrix_table

        t = cone_matrix_table(CONE_G, CONE_NU, CONE_RHO, CONE_R0, depth=depth,
                              zeta=CONE_ZETA, dimensionless=True)
        t.source = "builtin:cone-" + ("halfspace" if depth is None else "layer") + "-6dof"
        return t

    return load


def _pile_group6(stratum):
    def load():
        from .pilegroup import PileGroup
        from .pilegroup6 import pile_group_matrix_table

        t = pile_group_matrix_table(PileGroup(rake_deg=10.0, stratum_H_over_d=stratum))
        t.source = "builtin:pilegroup-" + ("halfspace" if stratum is None else "stratum") + "-6dof"
        return t

    return load


register(Dataset(
    "pilegroup-halfspace-6dof",
    "six DOFs: the generator's 3x3 group raked 10 deg in a half-space, every DOF (the y "
    "pair and torsion included), 100 points 0 < a0 <= 1",
    _pile_group6(None),
))
register(Dataset(
    "pilegroup-stratum-6dof",
    "six DOFs: the same group end-bearing in a stratum H/d = 15 on rigid rock",
    _pile_group6(15.0),
))
register(Dataset(
    "cone-halfspace-6dof",
    "six DOFs: Wolf cones, the disc r0 = 5 m on a half-space (torsion included)",
    _cone6(None), es=CONE_G, diameter=CONE_R0, cs=CONE_CS,
))
register(Dataset(
    "cone-layer-6dof",
    "six DOFs: Wolf cones with reflections, the disc on a layer H = 20 m over rigid rock",
    _cone6(20.0), es=CONE_G, diameter=CONE_R0, cs=CONE_CS,
))

def _packaged6(filename: str, name: str):
    def load():
        from .matrix_table import read_matrix_table

        ref = resources.files("soil_fmu") / "data" / filename
        return read_matrix_table(f"builtin:{name}", text=ref.read_text())

    return load


register(Dataset(
    "halfspace-6dof",
    "six DOFs: BEM-FEM, the paper's 3x3 group raked 10 deg, floating piles in a half-space "
    "(case 1), the y pair and torsion added; 21 points 0.001 <= a0 <= 1",
    _packaged6("halfspace_3x3_theta10_6dof.csv", "halfspace-6dof"),
))
register(Dataset(
    "stratum-6dof",
    "six DOFs: BEM-FEM, the same group end-bearing in a stratum H/d = 15 on rigid bedrock "
    "(case 2), the y pair and torsion added; 21 points 0.001 <= a0 <= 1",
    _packaged6("stratum_3x3_theta10_6dof.csv", "stratum-6dof"),
))

#: the two cases of the paper's study, the defaults of ``cosim run``
PAPER_CASES = ("halfspace", "stratum")


def names(kind: str = "all") -> list[str]:
    """Names of the built-in datasets: ``kind`` "all", "planar" (w, u, phiL: what the
    fits take today) or "six-dof"."""
    if kind == "all":
        return list(_REGISTRY)
    return [n for n, ds in _REGISTRY.items() if ds.six_dof == (kind == "six-dof")]


def get(name: str) -> Dataset:
    """The built-in dataset ``name`` (``names()`` lists them); a clear error otherwise."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise TableError(
            f"unknown dataset {name!r}; built-in datasets: {', '.join(_REGISTRY)} "
            "(list them with 'cosim datasets')"
        ) from None


def all_datasets() -> list[Dataset]:
    return list(_REGISTRY.values())
