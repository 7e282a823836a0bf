"""The friction simulator's stick/slip machine: the discrete state, its guards and its transitions.

``StickSlip`` holds the stick set (bitmask), the slip directions and the "armed" flags with the event log and
applies every transition (``bistiff.simulate.friction``'s module docstring says which); ``Window`` is what
holds between two breakpoints of the controls and the clutch commands; ``Evaluator`` is one stick set's
dynamics on one window (the right-hand side and every guard at the same (t, z) cost one call).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from bistiff.actuators.friction import FrictionModel
from bistiff.errors import IntegrationError, ZenoError
from bistiff.hybrid.modes import StickSet
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.fast import FastFunction
from bistiff.simulate.inputs import Controls
from bistiff.simulate.recorder import Recorder
from bistiff.simulate.trajectory import Event

__all__ = ["StickSlip", "Window", "Evaluator", "guard", "TOUCH_SAMPLES", "SLIP_SAMPLES"]

TOUCH_SAMPLES = 16  # dense-output samples per integrator step searched for zeros the guards cannot see
SLIP_SAMPLES = 2  # samples per step searched for a sticking clutch past its capacity (the guards' blind spots)


class Window:
    """What holds between two breakpoints of the controls and the clutch commands.

    ``u_of(t)``: the motor input; ``open_``: the clutches open throughout; ``cap_of(t)``: the capacities.
    """

    def __init__(self, controls: Controls, commands: ClutchCommands, a: float, b: float):
        self.u_of = controls.on_interval(controls.interval(0.5 * (a + b)))
        self.open_ = commands.open_on(a, b)
        self.cap_of = commands.linear_on(a, b)


class StickSlip:
    """The discrete state and its transitions.

    The stick set (bitmask), a slip direction s_j = +-1 and an "armed" flag per slipping clutch (module
    docstring), with the event log.
    """

    def __init__(self, model: FrictionModel, controls: Controls, commands: ClutchCommands, *, v_tol: float,
                 torque_tol: float, max_events: int, zeno_events: int, zeno_window: float):
        self.model, self.controls, self.commands = model, controls, commands
        self.n2 = 2 * model.n
        self.v_tol, self.torque_tol = v_tol, torque_tol
        self.max_events, self.zeno_events, self.zeno_window = max_events, zeno_events, zeno_window
        self.mask = 0
        self.s = np.ones(self.n2)
        self.armed = np.zeros(self.n2, bool)
        self.events: list[Event] = []
        self._recent: list[float] = []
        self._fast: dict[int, FastFunction] = {}
        self._proj: dict[int, FastFunction] = {}
        self.gap = FastFunction(model.gap)
        self._energy = FastFunction(model.bsa.energy)

    def F(self, mask: int) -> FastFunction:
        """The dynamics of a stick set (made once)."""
        if mask not in self._fast:
            self._fast[mask] = FastFunction(self.model.stick(mask).f)
        return self._fast[mask]

    def P(self, mask: int) -> FastFunction:
        """The velocity projection onto a stick set's constraint (made once)."""
        if mask not in self._proj:
            self._proj[mask] = FastFunction(self.model.project(mask))
        return self._proj[mask]

    def total_energy(self, x, u) -> float:
        """The system's total energy at (x, u)."""
        return float(np.sum(self._energy(x, u)[0]))

    def sticks(self, j: int) -> bool:
        """Whether clutch j sticks."""
        return bool((self.mask >> j) & 1)

    def log(self, t: float, kind: str, detail: str, dE: float = 0.0) -> None:
        """Log an event; raise ``ZenoError`` past ``max_events`` or on chattering."""
        self.events.append(Event(t=t, kind=kind, detail=detail, energy_jump=dE))
        self._recent.append(t)
        if len(self.events) > self.max_events:
            raise ZenoError(f"more than {self.max_events} stick/slip events by t = {t:.6g} s")
        while self._recent and self._recent[0] < t - self.zeno_window:
            self._recent.pop(0)
        if len(self._recent) > self.zeno_events:
            raise ZenoError(f"{len(self._recent)} stick/slip events within {self.zeno_window:g} s at t = {t:.9g} s "
                            "(chattering)")

    def release(self, t: float, j: int, zeta_j: float, detail: str) -> None:
        """Clutch j stops sticking and slips the way its insufficient torque lets it go."""
        self.mask &= ~(1 << j)
        self.s[j] = -np.sign(zeta_j) or 1.0
        self.armed[j] = False
        self.log(t, "slip", detail)

    def settle(self, t, x, u, Mc) -> None:
        """Release sticking clutches whose needed torque exceeds capacity, largest excess first."""
        while self.mask:
            F = self.F(self.mask)
            zeta = F(x, u, Mc, self.s)[F.out["zeta"]]
            excess = np.where([self.sticks(j) for j in range(self.n2)], np.abs(zeta) - Mc - self.torque_tol, -np.inf)
            j = int(np.argmax(excess))
            if excess[j] <= 0:
                return
            self.release(t, j, zeta[j], f"{self.model.names[j]} slips (needs {abs(zeta[j]):.4g} Nm > {Mc[j]:.4g} Nm)")

    def try_stick(self, t, x, u, Mc, j):
        """Clutch j's gap is at zero: stick if the joint solve can hold it, else reverse its slip."""
        e0 = self.total_energy(x, u)
        self.mask |= 1 << j
        x = self.P(self.mask)(x)[0]
        dE = self.total_energy(x, u) - e0
        self.log(t, "stick", f"{self.model.names[j]} sticks", dE)
        self.settle(t, x, u, Mc)
        if not self.sticks(j):
            self.events[-1] = Event(t=t, kind="reverse", detail=f"{self.model.names[j]} slip reverses", energy_jump=0.0)
        return x

    def start(self, t0: float, x):
        """The initial stick set: the initial mode's engaged clutches, at matched velocity."""
        M0 = self.commands.capacity(t0)
        g0 = self.gap(x)[0]
        for j in range(self.n2):
            if M0[j] > 0 and abs(g0[j]) <= self.v_tol:
                self.mask |= 1 << j
            else:
                self.s[j] = np.sign(g0[j]) or 1.0
                self.armed[j] = abs(g0[j]) > self.v_tol
        x = self.P(self.mask)(x)[0]
        self.settle(t0, x, self.controls(t0), M0)
        return x

    def engage(self, a: float, x, seg: Window):
        """Clutches starting to engage (open before, capacity rising now) stick at once if matched."""
        Ma = seg.cap_of(a)
        g_now = self.gap(x)[0]
        for j in range(self.n2):
            if self.sticks(j) or seg.open_[j]:
                continue
            if Ma[j] == 0.0 and not self.armed[j]:
                if abs(g_now[j]) <= self.v_tol:
                    x = self.try_stick(a, x, seg.u_of(a), Ma, j)
                else:
                    self.s[j], self.armed[j] = np.sign(g_now[j]), True
        return x

    def guards(self, ev: Evaluator, seg: Window, s) -> tuple[list, list]:
        """Terminal event functions of the current discrete state, with what each one means."""
        guards, tags = [], []
        v_tol, tol = self.v_tol, self.torque_tol
        for j in range(self.n2):
            if self.sticks(j):  # the holding torque exceeds the capacity (by settle's tolerance), either way
                guards += [guard(lambda tt, z, j=j: ev.zeta(tt, z)[j] - ev.cap(tt)[j] - tol, +1),
                           guard(lambda tt, z, j=j: -ev.zeta(tt, z)[j] - ev.cap(tt)[j] - tol, +1)]
                tags += [("slip", j), ("slip", j)]
            elif seg.open_[j]:
                continue
            elif self.armed[j]:  # the slip velocity crosses zero
                guards.append(guard(lambda tt, z, j=j: s[j] * ev.gap(tt, z)[j], -1))
                tags.append(("cross", j))
            else:  # unarmed: arms beyond +v_tol, or crosses below -v_tol
                guards += [guard(lambda tt, z, j=j: s[j] * ev.gap(tt, z)[j] - v_tol, +1),
                           guard(lambda tt, z, j=j: s[j] * ev.gap(tt, z)[j] + v_tol, -1)]
                tags += [("arm", j), ("cross", j)]
        return guards, tags

    def missed_touch(self, sol, seg: Window, s, per_step: int = TOUCH_SAMPLES) -> tuple[float, int] | None:
        """The first zero of an armed slip velocity that the zero-crossing guards cannot see.

        A touch, or two crossings within one integrator step (g dips through zero and back): found from the
        local minima of s_j g_j on the dense output (``per_step`` samples a step), each refined by a bounded
        minimisation; a minimum at or below zero is a crossing the guard missed, located by root finding. A
        minimum that stays above zero (however close) is no zero: the clutch keeps slipping, as the exact
        solution does. Returns (t, j) or None.
        """
        js = [j for j in range(self.n2) if not self.sticks(j) and not seg.open_[j] and self.armed[j]]
        if not js or sol.t.size < 2:
            return None
        n, nx = self.model.n, self.model.bsa.nx
        frac = np.linspace(0.0, 1.0, per_step + 1)[:-1]
        tt = np.append((sol.t[:-1, None] + np.diff(sol.t)[:, None] * frac[None, :]).ravel(), sol.t[-1])
        best: tuple[float, int] | None = None
        for j in js:
            gam = self.model.Gamma[j]  # the gap row, on dxi (the state's last 2n entries)

            def f(t, j=j, gam=gam):
                return float(s[j] * (gam @ sol.sol(t)[nx - 2 * n:nx]))

            v = s[j] * (gam @ sol.sol(tt)[nx - 2 * n:nx])
            for k in np.flatnonzero((v[1:-1] <= v[:-2]) & (v[1:-1] <= v[2:])) + 1:
                m = minimize_scalar(f, bounds=(tt[k - 1], tt[k + 1]), method="bounded",
                                    options={"xatol": 1e-15})
                if m.fun > 0 or f(tt[k - 1]) <= 0:  # no zero here (a touch that stays above zero keeps
                    continue                           # slipping, exactly), or one the guard sees
                t_j = brentq(f, tt[k - 1], float(m.x), xtol=1e-15, rtol=4 * np.finfo(float).eps)
                if best is None or t_j < best[0]:
                    best = (t_j, j)
                break
        return best

    def missed_slip(self, sol, ev: Evaluator, per_step: int = SLIP_SAMPLES) -> tuple[float, int] | None:
        """The first instant a sticking clutch needs more than its capacity where its guard did not fire.

        The stick guards fire on a crossing; a piece that starts past the capacity (the torque the stick set
        needs jumps at a segment's start) or a crossing and return within one step shows no crossing. Searched
        on the dense output (``per_step`` samples a step, and the piece's start): the first sample past the
        capacity (by ``torque_tol``), its crossing located by root finding from the sample before. (t, j) or None.
        """
        js = [j for j in range(self.n2) if self.sticks(j)]
        t_end = float(sol.t[-1])
        if not js or sol.t.size < 2:
            return None
        frac = np.linspace(0.0, 1.0, per_step + 1)[:-1]
        tt = np.append((sol.t[:-1, None] + np.diff(sol.t)[:, None] * frac[None, :]).ravel(), t_end)

        def excess(t: float, j: int) -> float:
            return float(abs(ev.zeta(t, sol.sol(t))[j]) - ev.cap(t)[j] - self.torque_tol)

        best: tuple[float, int] | None = None
        for j in js:
            over = next((k for k, tk in enumerate(tt[:-1]) if excess(float(tk), j) > 0), None)
            if over is None:
                continue
            t_j = float(tt[0]) if over == 0 else brentq(lambda t, j=j: excess(t, j), float(tt[over - 1]),
                                                        float(tt[over]), xtol=1e-15, rtol=4 * np.finfo(float).eps)
            if best is None or t_j < best[0]:
                best = (t_j, j)
        return best

    def piece(self, t, b, x, W, seg: Window, rec: Recorder, *, rtol, atol, h_last):
        """Integrate from t towards b in the current discrete state until b or the first guard.

        Record the samples; apply the transition. Returns (x, W, t, h_last) where the piece stopped.
        """
        mask, s = self.mask, self.s.copy()
        ev = Evaluator(self.F(mask), seg.u_of, seg.cap_of, s)
        guards, tags = self.guards(ev, seg, s)
        z0 = np.concatenate([x, W])
        sol = solve_ivp(ev.rhs, (t, b), z0, method="DOP853", rtol=rtol, atol=atol, dense_output=True,
                        events=guards or None, first_step=None if h_last is None else min(h_last, b - t))
        if sol.status == -1:
            raise IntegrationError(f"integration failed at t = {t:.9g} s: {sol.message}")
        t_stop, z_end = float(sol.t[-1]), sol.y[:, -1]
        event = None
        if sol.status == 1:  # a guard fired
            fired = [i for i, te in enumerate(sol.t_events) if te.size]
            event = tags[min(fired, key=lambda i: sol.t_events[i][0])]
        touch = self.missed_touch(sol, seg, s)
        over = self.missed_slip(sol, ev)
        if over is not None and (touch is None or over[0] < touch[0]):
            t_stop, j = over  # a stuck clutch past its capacity where its guard did not fire comes first
            z_end, event = sol.sol(t_stop), ("slip", j)
        elif touch is not None:  # a zero of a slip velocity between the solver's steps comes first
            t_stop, j = touch
            z_end, event = sol.sol(t_stop), ("cross", j)
        rec.add(t, t_stop, z0, z_end, sol, s, StickSet(mask, self.model.n), seg.u_of, seg.cap_of)
        x, W = z_end[:-2].copy(), z_end[-2:].copy()
        if sol.t.size > 3:
            h_last = float(sol.t[-2] - sol.t[-3])
        if event is not None:
            kind, j = event
            uu, Mc = seg.u_of(t_stop), seg.cap_of(t_stop)
            if kind == "arm":
                self.armed[j] = True
            elif kind == "slip":
                self.release(t_stop, j, ev.zeta(t_stop, z_end)[j], f"{self.model.names[j]} slips")
                self.settle(t_stop, x, uu, Mc)
            elif kind == "cross":
                x = self.try_stick(t_stop, x, uu, Mc, j)
            else:
                raise AssertionError(f"unknown guard {kind!r}")  # an internal bug, not bad input
        return x, W, t_stop, h_last


class Evaluator:
    """One stick set's dynamics on one sub-interval, with the last evaluation memoised.

    The right-hand side and every guard at the same (t, z) cost one call.
    """

    def __init__(self, f: FastFunction, u_of, capacity, s):
        self.f, self.u_of, self.capacity, self.s = f, u_of, capacity, s
        self._i_rhs, self._i_zeta, self._i_gap = f.out["z_dot"], f.out["zeta"], f.out["g"]
        self._key: tuple | None = None
        self._val: list = []
        self._cap_t: float | None = None
        self._cap: np.ndarray | None = None

    def cap(self, t):
        """The clutch capacities at t (memoised)."""
        if t != self._cap_t:
            self._cap_t, self._cap = t, self.capacity(t)
        return self._cap

    def _eval(self, t, z):
        key = (t, z.tobytes())
        if key != self._key:
            self._key = key
            self._val = self.f(z[:-2], self.u_of(t), self.cap(t), self.s)
        return self._val

    def rhs(self, t, z):
        """dz/dt at (t, z)."""
        return self._eval(t, z)[self._i_rhs]

    def zeta(self, t, z):
        """The clutch torques at (t, z)."""
        return self._eval(t, z)[self._i_zeta]

    def gap(self, t, z):
        """The clutches' slip velocities at (t, z)."""
        return self._eval(t, z)[self._i_gap]


def guard(fn, direction):
    """``fn`` as a terminal event of ``solve_ivp`` crossing zero in ``direction``."""
    fn.terminal = True
    fn.direction = direction
    return fn
