"""One sample interval of a hybrid model as a map with exact sensitivities (the shooting integrator).

A model (``ErrorParameters``: a BSA whose parameter errors e are its flows' input after x and u) is integrated
over an interval of length h by ``substeps`` classic RK4 steps of its mode's own flow f_p(x, u, e). With a motor
lag tau the motor velocity omega is a state (after the plant's): the flow takes omega as its motor input and
omega relaxes towards the command, d omega / dt = (u - omega) / tau, with tau a parameter (so it can be
identified). An interval holding a clutch switch at the fraction s of it (s h after its start) is the flow of the
mode before for s h, the jump map of the mode entered, and that mode's flow for (1 - s) h: smooth in s, so a
clutch latency that moves the switch inside a sample interval moves the state smoothly (it is not rounded to a
sample).

Parameters theta = (e, tau) in that order (tau only with a lag). ``IntervalMaps.step(mode)`` and
``IntervalMaps.switch(before, after)`` are Functions (z, u, theta, h[, s]) -> (z_next, dz_next/dz,
dz_next/dtheta[, dz_next/ds]), built once per mode or pair; CasADi's AD gives the Jacobians.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from bistiff.hybrid.modes import Mode
from bistiff.model.functions import sx_function

__all__ = ["rk4", "IntervalMaps"]


def rk4(f, z, u, h, steps: int):
    """``steps`` classic Runge-Kutta steps of ``f(z, u)`` over ``h`` (u held), as an expression in z, u, h."""
    step = h / steps
    for _ in range(steps):
        k1 = f(z, u)
        k2 = f(z + 0.5 * step * k1, u)
        k3 = f(z + 0.5 * step * k2, u)
        k4 = f(z + step * k3, u)
        z = z + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z


class IntervalMaps:
    """The interval maps of a model with error parameters (module docstring).

    ``model``: an ``ErrorParameters`` (its flows f(x, u, e) and jumps g(x, e)); ``lag``: whether the motor
    velocity is a lagged state (its time constant the last parameter); ``substeps``: RK4 steps per interval;
    ``compiled``: the maps as machine code (``bistiff.nlp.compiled``, cached on disk; the same values), when a C
    compiler is present (``self.compiled`` says whether they are).
    """

    def __init__(self, model, *, lag: bool = False, substeps: int = 4, compiled: bool = False):
        self.model, self.lag, self.substeps = model, bool(lag), int(substeps)
        self.compiled = bool(compiled)
        self.nx, self.n, self.ne = model.nx, model.n, len(model.error_names)
        self.nz = self.nx + (self.n if lag else 0)
        self.ntheta = self.ne + (1 if lag else 0)
        self.z, self.u = ca.SX.sym("z", self.nz), ca.SX.sym("u", self.n)
        self.theta, self.h, self.s = ca.SX.sym("theta", self.ntheta), ca.SX.sym("h"), ca.SX.sym("s")
        self._steps: dict = {}
        self._switches: dict = {}

    @property
    def state_names(self) -> tuple[str, ...]:
        """The plant's states, then the motor velocities (``omega1..n``) with a lag."""
        return tuple(self.model.state_names) + (tuple(f"omega{i + 1}" for i in range(self.n)) if self.lag else ())

    def _rate(self, mode: Mode):
        """(z, u) -> dz/dt of a mode, the parameters theta held (an expression builder for ``rk4``)."""
        f = self.model.flow(mode).f
        e = self.theta[:self.ne]

        def rate(z, u):
            if not self.lag:
                return f(z, u, e)
            x, omega = z[:self.nx], z[self.nx:]
            return ca.vertcat(f(x, omega, e), (u - omega) / self.theta[self.ne])
        return rate

    def _jump(self, mode: Mode, z):
        x_plus = self.model.flow(mode).g(z[:self.nx], self.theta[:self.ne])[0]
        return ca.vertcat(x_plus, z[self.nx:]) if self.lag else x_plus

    def step(self, mode: Mode, jacobians: bool = True) -> ca.Function:
        """(z, u, theta, h) -> (z_next, A = dz_next/dz, B = dz_next/dtheta): the mode's flow over h.

        ``jacobians = False``: z_next alone (a trial step's evaluation, several times cheaper).
        """
        key = (mode, jacobians)
        if key not in self._steps:
            z1 = rk4(self._rate(mode), self.z, self.u, self.h, self.substeps)
            out, names = ([z1, ca.jacobian(z1, self.z), ca.jacobian(z1, self.theta)], ["z_next", "A", "B"]) \
                if jacobians else ([z1], ["z_next"])
            self._steps[key] = self._maybe_compiled(sx_function(
                f"step_{mode.name.replace('-', '_')}{'' if jacobians else '_value'}",
                [self.z, self.u, self.theta, self.h], out, ["z", "u", "theta", "h"], names))
        return self._steps[key]

    def _maybe_compiled(self, fn: ca.Function) -> ca.Function:
        if not self.compiled:
            return fn
        from bistiff.errors import CompilerMissing
        from bistiff.nlp.compiled import compiled

        try:
            return compiled(fn)
        except CompilerMissing:
            self.compiled = False  # the interpreted maps: the same values, slower
            return fn

    def switch(self, before: Mode, after: Mode, jacobians: bool = True) -> ca.Function:
        """(z, u, theta, h, s) -> (z_next, A, B, ds): ``before``'s flow for s h, ``after``'s jump and flow."""
        key = (before, after, jacobians)
        if key not in self._switches:
            z_mid = rk4(self._rate(before), self.z, self.u, self.s * self.h, self.substeps)
            z1 = rk4(self._rate(after), self._jump(after, z_mid), self.u, (1 - self.s) * self.h, self.substeps)
            name = f"switch_{before.name.replace('-', '_')}_{after.name.replace('-', '_')}"
            out, names = ([z1, ca.jacobian(z1, self.z), ca.jacobian(z1, self.theta), ca.jacobian(z1, self.s)],
                          ["z_next", "A", "B", "ds"]) if jacobians else ([z1], ["z_next"])
            self._switches[key] = self._maybe_compiled(sx_function(
                name + ("" if jacobians else "_value"), [self.z, self.u, self.theta, self.h, self.s], out,
                ["z", "u", "theta", "h", "s"], names))
        return self._switches[key]

    def consistent(self, mode: Mode, z: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """``z`` projected onto ``mode``'s constraint (its jump map: a no-op on a consistent state)."""
        x = np.asarray(self.model.flow(mode).g(z[:self.nx], theta[:self.ne])[0]).ravel()
        return np.concatenate([x, z[self.nx:]]) if self.lag else x
