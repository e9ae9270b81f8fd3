"""Co-simulation master: the soil FMU and the rotor-platform FMU coupled with fixed steps.

* :mod:`.protocols`      what an algorithm sees of the sides, and the named layout of the
  exchanged vectors;
* :mod:`.algorithms`     the coupling algorithms, one module each, with their equations:
  ``ecp`` (default, energy-conserving projection, stable for any step with a passive
  soil), ``jacobi``, ``gauss-seidel``, ``jacobi-extrapolated``, ``splitting``,
  ``iterative`` (rollback, for FMUs without an interface model);
* :mod:`.loop` and :mod:`.books`  the step loop and its per-chunk bookkeeping (peaks,
  rotor work, the interface energy residual, rows, divergence);
* :mod:`.fmu_sides`      the FMUs as sides; :mod:`.stepper_sides` the numpy steppers the
  FMUs wrap, as sides (for the stability analysis, which runs the same algorithm code);
* :mod:`.run`            set-up of the FMUs (parameters, interface matrices) and the run.

The accuracy of each algorithm against a converged reference is in ``docs/theory.md``
and ``bench/cosim_accuracy.py``.
"""

from .algorithms import ALGORITHMS, DEFAULT_ALGORITHM, make_algorithm
from .books import CosimResult
from .errors import CosimDiverged, CosimError
from .run import matrix_names, platform_parameters, simulate_cosim

__all__ = ["ALGORITHMS", "DEFAULT_ALGORITHM", "CosimDiverged", "CosimError", "CosimResult",
           "make_algorithm", "matrix_names", "platform_parameters", "simulate_cosim"]
