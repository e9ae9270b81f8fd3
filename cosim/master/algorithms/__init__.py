"""The coupling algorithms, one module each; :func:`make_algorithm` by name."""

from __future__ import annotations

from ..errors import CosimError
from .base import Algorithm
from .ecp import ECP
from .gauss_seidel import GaussSeidel
from .importer import ImporterJacobi
from .iterative import Iterative
from .jacobi import Jacobi
from .jacobi_extrapolated import JacobiExtrapolated
from .splitting import Splitting

ALGORITHM_CLASSES = {c.name: c for c in (ECP, Jacobi, GaussSeidel, JacobiExtrapolated,
                                         Splitting, Iterative, ImporterJacobi)}
ALGORITHMS = tuple(ALGORITHM_CLASSES)
DEFAULT_ALGORITHM = ECP.name


def make_algorithm(name: str, n: int, h: float, SJ=None) -> Algorithm:
    """The algorithm ``name`` for ``n`` DOFs and step ``h`` [s] (``SJ``: the soil's
    interface matrix, needed by ``ecp``)."""
    try:
        cls = ALGORITHM_CLASSES[name]
    except KeyError:
        raise CosimError(f"unknown algorithm {name!r}; choose one of {', '.join(ALGORITHMS)}"
                         ) from None
    if cls.platform_coupling == 1 and SJ is None:
        raise CosimError(f"algorithm {name!r} needs the soil's interface matrix SJ")
    return cls(n, h, SJ)


__all__ = ["ALGORITHMS", "ALGORITHM_CLASSES", "DEFAULT_ALGORITHM", "Algorithm", "ECP",
           "GaussSeidel", "ImporterJacobi", "Iterative", "Jacobi", "JacobiExtrapolated",
           "Splitting", "make_algorithm"]
