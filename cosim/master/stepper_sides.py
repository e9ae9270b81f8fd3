"""The numpy steppers the FMUs wrap, as sides with the FMUs' semantics (for the
stability analysis, :mod:`cosim.stability`), with access to their full state."""

from __future__ import annotations

import numpy as np


class StepperSoil:
    """The soil FMU's semantics on :class:`ssi_kernel.soil_stepper.SoilStepper`."""

    def __init__(self, stepper):
        self.st, self.n = stepper, stepper.n
        self.inp = np.zeros(4 * self.n)
        self.eff = np.zeros(2 * self.n)

    def set_inputs(self, u):
        self.inp = np.array(u, dtype=float)
        self.eff = self.inp[:2 * self.n].copy()

    def outputs(self):
        return self.st.outputs(self.eff)

    def do_step(self, h):
        self.eff = self.st.step(h, self.inp)

    def get_state(self):
        """What carries over a step: the state x and the effective q, v (the inputs are
        set anew by every algorithm before the soil steps)."""
        return np.concatenate([self.st.x, self.eff])

    def set_state(self, s):
        nx = self.st.nx
        self.st.x = s[:nx].copy()
        self.eff = s[nx:].copy()

    def save(self):
        st = self.st
        return (st.x.copy(), self.inp.copy(), self.eff.copy(), st.work, st.work_memory)

    def restore(self, token):
        x, inp, eff, self.st.work, self.st.work_memory = token
        self.st.x, self.inp, self.eff = x.copy(), inp.copy(), eff.copy()


class StepperPlatform:
    """The platform FMU's semantics on
    :class:`ssi_kernel.platform_stepper.PlatformStepper`."""

    def __init__(self, stepper, coupling: int):
        self.st, self.n, self.coupling = stepper, stepper.n, coupling
        self.inp = np.zeros(5 * self.n)

    def set_force(self, u):
        self.inp[:2 * self.n] = u

    def set_projection(self, e):
        self.inp[2 * self.n:] = e

    def outputs(self):
        st = self.st
        F = st.rotor_force(st.t) if st.platform.unbalanced else np.zeros(self.n)
        w, _, psi = st.profile.scalar_state(st.t)
        return np.concatenate([st.q, st.v, F, st.d, [w, psi]])

    def do_step(self, h):
        n = self.n
        self.st.step(h, self.inp[:n], self.inp[n:2 * n], self.coupling, self.inp[2 * n:])

    def get_state(self):
        """What carries over a step: q and v (inputs are set anew every step)."""
        return np.concatenate([self.st.q, self.st.v])

    def set_state(self, s):
        n = self.n
        self.st.q, self.st.v = s[:n].copy(), s[n:2 * n].copy()

    def save(self):
        st = self.st
        return (st.q.copy(), st.v.copy(), st.d.copy(), st.t, st.end_force, self.inp.copy())

    def restore(self, token):
        st = self.st
        q, v, d, st.t, st.end_force, inp = token
        st.q, st.v, st.d, self.inp = q.copy(), v.copy(), d.copy(), inp.copy()
