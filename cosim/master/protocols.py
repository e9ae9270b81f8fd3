"""What an algorithm sees of the two sides: two small protocols and the named layout of
the flat vectors they exchange.

Both sides are implemented by the FMUs (:mod:`.fmu_sides`) and by the numpy steppers the
FMUs wrap (:mod:`.stepper_sides`, used by the stability analysis), so one algorithm code
serves both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Layout:
    """Named views (slices) of the vectors exchanged with the sides, for ``n`` DOFs.

    Soil inputs ``[q, v, a, j]`` (4n): the motion over the next step,
    ``q(tau) = q + v tau + a tau^2/2 + j tau^3/6`` [m, m/s, m/s^2, m/s^3].

    Soil outputs (6n + 2): ``f`` soil force [N], ``m`` memory force ``C x`` [N], ``dm``
    its rate [N/s], ``pf`` projected force for the motion held (3n: value, rate, 2nd
    rate), then the scalars ``work`` and ``work_memory`` [J].

    Platform outputs (6n + 2): ``q`` [m], ``v`` [m/s], ``fr`` rotor force [N], ``pv``
    projected velocity of the last step (3n: value, rate, 2nd rate), ``omega_r``
    [rad/s], ``psi`` [rad].  ``qv`` is ``[q, v]``.
    """

    n: int

    def _s(self, a, b):
        return slice(a * self.n, b * self.n)

    # soil outputs
    @property
    def f(self):
        return self._s(0, 1)

    @property
    def m(self):
        return self._s(1, 2)

    @property
    def dm(self):
        return self._s(2, 3)

    @property
    def pf(self):
        return self._s(3, 6)

    @property
    def work(self):
        return 6 * self.n

    @property
    def work_memory(self):
        return 6 * self.n + 1

    # platform outputs
    @property
    def q(self):
        return self._s(0, 1)

    @property
    def v(self):
        return self._s(1, 2)

    @property
    def qv(self):
        return self._s(0, 2)

    @property
    def fr(self):
        return self._s(2, 3)

    @property
    def pv(self):
        return self._s(3, 6)

    @property
    def omega_r(self):
        return 6 * self.n

    @property
    def psi(self):
        return 6 * self.n + 1

    def motion(self, q, v, a=None, j=None) -> np.ndarray:
        """The soil's input vector ``[q, v, a, j]`` (missing rates are zero)."""
        z = np.zeros(self.n)
        return np.concatenate([q, v, z if a is None else a, z if j is None else j])


class SoilSide(Protocol):
    """The soil as an algorithm drives it (see :class:`Layout` for the vectors)."""

    n: int

    def set_inputs(self, u: np.ndarray) -> None:
        """Set the motion ``[q, v, a, j]`` for the next step (effective at once)."""

    def outputs(self) -> np.ndarray:
        """Soil outputs (6n + 2) for the effective motion."""

    def do_step(self, h: float) -> None:
        """Advance by ``h`` [s] with the motion set."""

    def save(self):
        """A token that :meth:`restore` rolls back to."""

    def restore(self, token) -> None:
        """Roll back to a token of :meth:`save`."""


class PlatformSide(Protocol):
    """The platform as an algorithm drives it (see :class:`Layout`)."""

    n: int

    def set_force(self, u: np.ndarray) -> None:
        """Coupling 0: the soil force ``[f, df]`` over the next step, ``f + df tau``."""

    def set_projection(self, e: np.ndarray) -> None:
        """Coupling 1: the soil's projected force for the motion held (3n)."""

    def outputs(self) -> np.ndarray:
        """Platform outputs (6n + 2)."""

    def do_step(self, h: float) -> None:
        """Advance by ``h`` [s]."""

    def save(self):
        """A token that :meth:`restore` rolls back to."""

    def restore(self, token) -> None:
        """Roll back to a token of :meth:`save`."""
