"""Event-driven simulation of the BSA with friction clutches: state-dependent stick/slip transitions.

Discrete state: the stick set S (bitmask), a slip direction s_j = +-1 per slipping clutch and an "armed"
flag per slipping clutch. Transitions (all located by root finding on the dense output, to ~1e-12 s):

- stick -> slip when the holding torque a sticking clutch needs exceeds its capacity: |zeta_j| > M_j(t);
  the clutch then slips in the direction s_j = -sign(zeta_j) its insufficient torque lets it go.
- slip -> stick when g_j crosses zero and the joint solve (eq. 12, all sticking clutches together) says
  it can hold; otherwise the slip reverses. The velocities are then projected so that g_j = 0 exactly
  (the change is at the root-finding tolerance and its energy is logged).
- A slip that starts from g_j = 0 is "unarmed": its zero-crossing guard becomes active only once
  |g_j| > v_tol, and a crossing to g_j < -v_tol counts too. This hysteresis of v_tol (1e-9 rad/s by
  default) is what stops a guard that starts exactly at zero from firing again at once (no lock-up).
- A clutch whose capacity is zero over a segment is open: it exerts no torque and has no guards.

After any change the stick set is settled: sticking clutches whose torque exceeds capacity are released
one at a time (largest excess first) until the joint solve is consistent. More than ``max_events``
events, or ``zeno_events`` events within ``zeno_window`` seconds, raise ``ZenoError``.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from bistiff.errors import IntegrationError, ZenoError
from bistiff.hybrid.friction import FrictionModel
from bistiff.hybrid.modes import StickSet
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.common import DEFAULT_ATOL, DEFAULT_RTOL, columns_for
from bistiff.simulate.fast import FastFunction
from bistiff.simulate.inputs import Controls
from bistiff.simulate.trajectory import Event, Segment, Trajectory

__all__ = ["simulate_friction", "ZenoError"]


class _State:
    def __init__(self, n2):
        self.mask = 0
        self.s = np.ones(n2)
        self.armed = np.zeros(n2, bool)


def simulate_friction(model: FrictionModel, x0, controls: Controls, commands: ClutchCommands, *,
                      t_end: float | None = None, samples_per_interval: int = 8, v_tol: float = 1e-9,
                      torque_tol: float = 1e-9, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
                      max_events: int = 10_000, zeno_events: int = 200, zeno_window: float = 1e-6) -> Trajectory:
    """Simulate the frictional clutch model from ``x0`` under motor ``controls`` and clutch ``commands``."""
    bsa = model.bsa
    n2 = 2 * model.n
    t0 = float(controls.times[0])
    t_end = float(controls.times[-1]) if t_end is None else float(t_end)
    x = np.asarray(x0, float).ravel().copy()
    if x.size != bsa.nx:
        raise ValueError(f"x0 has {x.size} entries: the BSA system has {bsa.nx} states")
    fast: dict[int, FastFunction] = {}
    proj: dict[int, FastFunction] = {}

    def F(mask):
        if mask not in fast:
            fast[mask] = FastFunction(model.stick(mask).f)
        return fast[mask]

    gap = FastFunction(model.gap)
    energy = FastFunction(bsa.energy)

    def total_energy(x, u):
        return float(np.sum(energy(x, u)[0]))

    def P(mask):
        if mask not in proj:
            proj[mask] = FastFunction(model.project(mask))
        return proj[mask]

    st = _State(n2)
    events: list[Event] = []
    recent: list[float] = []

    def log(t, kind, detail, dE=0.0):
        events.append(Event(t=t, kind=kind, detail=detail, energy_jump=dE))
        recent.append(t)
        if len(events) > max_events:
            raise ZenoError(f"more than {max_events} stick/slip events by t = {t:.6g} s")
        while recent and recent[0] < t - zeno_window:
            recent.pop(0)
        if len(recent) > zeno_events:
            raise ZenoError(f"{len(recent)} stick/slip events within {zeno_window:g} s at t = {t:.9g} s (chattering)")

    def settle(t, x, u, Mc):
        """Release sticking clutches whose needed torque exceeds capacity, largest excess first."""
        while st.mask:
            _, zeta, _ = F(st.mask)(x, u, Mc, st.s)
            excess = np.where([(st.mask >> j) & 1 for j in range(n2)], np.abs(zeta) - Mc - torque_tol, -np.inf)
            j = int(np.argmax(excess))
            if excess[j] <= 0:
                return
            st.mask &= ~(1 << j)
            st.s[j] = -np.sign(zeta[j]) or 1.0
            st.armed[j] = False
            log(t, "slip", f"{model.names[j]} slips (needs {abs(zeta[j]):.4g} Nm > {Mc[j]:.4g} Nm)")

    def try_stick(t, x, u, Mc, j):
        """Clutch j's gap is at zero: stick if the joint solve can hold it, else reverse its slip."""
        e0 = total_energy(x, u)
        st.mask |= 1 << j
        x = P(st.mask)(x)[0]
        dE = total_energy(x, u) - e0
        _, zeta, _ = F(st.mask)(x, u, Mc, st.s)
        log(t, "stick", f"{model.names[j]} sticks", dE)
        settle(t, x, u, Mc)
        if not (st.mask >> j) & 1:
            events[-1] = Event(t=t, kind="reverse", detail=f"{model.names[j]} slip reverses", energy_jump=0.0)
        return x

    # initial stick set: the initial mode's engaged clutches, at matched velocity
    u0 = controls(t0)
    M0 = commands.capacity(t0)
    g0 = gap(x)[0]
    for j in range(n2):
        if M0[j] > 0 and abs(g0[j]) <= v_tol:
            st.mask |= 1 << j
        else:
            st.s[j] = np.sign(g0[j]) or 1.0
            st.armed[j] = abs(g0[j]) > v_tol
    x = P(st.mask)(x)[0]
    settle(t0, x, u0, M0)

    breaks = np.unique(np.concatenate([[t0, t_end], controls.breakpoints(), commands.breakpoints()]))
    breaks = breaks[(breaks >= t0) & (breaks <= t_end)]
    W = np.zeros(2)  # motor work, friction dissipation
    T, X, U, MODES, WS, MASKS, SS, CAP = [], [], [], [], [], [], [], []
    segments: list[Segment] = []
    dt_sample = float(np.min(np.diff(controls.times))) / samples_per_interval
    names = model.names

    h_last = None  # carried across segments (see the ideal simulator)
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        k = controls.interval(0.5 * (a + b))
        u_of = controls.on_interval(k)
        open_ = commands.open_on(a, b)
        cap_of = commands.linear_on(a, b)
        # clutches starting to engage: open before, capacity rising now
        Ma = cap_of(a)
        g_now = gap(x)[0]
        for j in range(n2):
            if (st.mask >> j) & 1 or open_[j]:
                continue
            if Ma[j] == 0.0 and not st.armed[j]:
                if abs(g_now[j]) <= v_tol:
                    x = try_stick(a, x, u_of(a), Ma, j)
                else:
                    st.s[j], st.armed[j] = np.sign(g_now[j]), True
        t = a
        while t < b:
            mask, s = st.mask, st.s.copy()
            ev = _Evaluator(F(mask), u_of, cap_of, s)
            guards, tags = [], []
            for j in range(n2):
                if (mask >> j) & 1:
                    guards += [_guard(lambda tt, z, j=j, ev=ev, s=s: ev.zeta(tt, z)[j] - ev.cap(tt)[j], +1),
                               _guard(lambda tt, z, j=j, ev=ev, s=s: -ev.zeta(tt, z)[j] - ev.cap(tt)[j], +1)]
                    tags += [("slip", j), ("slip", j)]
                elif open_[j]:
                    continue
                elif st.armed[j]:
                    guards.append(_guard(lambda tt, z, j=j, ev=ev, s=s: s[j] * ev.gap(tt, z)[j], -1))
                    tags.append(("cross", j))
                else:
                    guards += [_guard(lambda tt, z, j=j, ev=ev, s=s: s[j] * ev.gap(tt, z)[j] - v_tol, +1),
                               _guard(lambda tt, z, j=j, ev=ev, s=s: s[j] * ev.gap(tt, z)[j] + v_tol, -1)]
                    tags += [("arm", j), ("cross", j)]
            z0 = np.concatenate([x, W])
            sol = solve_ivp(ev.rhs, (t, b), z0, method="DOP853", rtol=rtol, atol=atol, dense_output=True,
                            events=guards or None, first_step=None if h_last is None else min(h_last, b - t))
            if sol.status == -1:
                raise IntegrationError(f"integration failed at t = {t:.9g} s: {sol.message}")
            t_stop = float(sol.t[-1])
            # samples on the global grid inside [t, t_stop], plus both ends
            grid = np.arange(np.ceil((t - t0) / dt_sample - 1e-9), np.floor((t_stop - t0) / dt_sample + 1e-9) + 1)
            tt = np.unique(np.concatenate([[t], t0 + grid * dt_sample, [t_stop]]))
            tt = tt[(tt >= t) & (tt <= t_stop)]
            zz = sol.sol(tt).T
            zz[0], zz[-1] = z0, sol.y[:, -1]
            label = StickSet(mask, model.n)
            T.append(tt)
            CAP.append(np.array([cap_of(t_) for t_ in tt]))
            X.append(zz[:, :-2])
            WS.append(zz[:, -2:])
            U.append(np.array([u_of(t_) for t_ in tt]))
            MODES.extend([label] * tt.size)
            MASKS.extend([mask] * tt.size)
            SS.extend([s] * tt.size)
            segments.append(Segment(t, t_stop, label))
            x, W = sol.y[:-2, -1].copy(), sol.y[-2:, -1].copy()
            if sol.t.size > 3:
                h_last = float(sol.t[-2] - sol.t[-3])
            if sol.status == 1:  # a guard fired
                fired = [i for i, te in enumerate(sol.t_events) if te.size]
                i = min(fired, key=lambda i: sol.t_events[i][0])
                kind, j = tags[i]
                uu, Mc = u_of(t_stop), cap_of(t_stop)
                if kind == "arm":
                    st.armed[j] = True
                elif kind == "slip":
                    zeta = ev.zeta(t_stop, sol.y[:, -1])
                    st.mask &= ~(1 << j)
                    st.s[j] = -np.sign(zeta[j]) or 1.0
                    st.armed[j] = False
                    log(t_stop, "slip", f"{names[j]} slips")
                    settle(t_stop, x, uu, Mc)
                else:
                    x = try_stick(t_stop, x, uu, Mc, j)
            t = t_stop

    tA = np.concatenate(T)
    XA, UA = np.vstack(X), np.vstack(U)
    cols = columns_for(bsa, XA, UA)
    WA = np.vstack(WS)
    cols["W_motor"], cols["W_friction"] = WA[:, 0], WA[:, 1]
    cap = np.vstack(CAP)
    zetas = np.array([F(m)(xx, uu, cc, ss)[1] for m, xx, uu, cc, ss in zip(MASKS, XA, UA, cap, SS, strict=True)])
    gaps = np.array([gap(xx)[0] for xx in XA])
    for j, nm in enumerate(names):
        cols[f"M_{nm}"] = cap[:, j]
        cols[f"zeta_{nm}"] = zetas[:, j]
        cols[f"g_{nm}"] = gaps[:, j]
        cols[f"stick_{nm}"] = np.array([(m >> j) & 1 for m in MASKS], float)
    losses = np.zeros_like(tA)
    for ev in events:
        if ev.energy_jump:
            losses[tA > ev.t] += ev.energy_jump
    cols["E_projections"] = losses
    merged: list[Segment] = []
    for sg in segments:
        if merged and merged[-1].mode == sg.mode:
            merged[-1] = Segment(merged[-1].t_start, sg.t_end, sg.mode)
        elif sg.t_end > sg.t_start or not merged:
            merged.append(sg)
    return Trajectory(t=tA, columns=cols, mode=tuple(MODES), segments=tuple(merged), events=tuple(events),
                      meta={"system": "bsa-friction", "clutches": list(names),
                            "rtol": rtol, "atol": atol, "v_tol": v_tol})


class _Evaluator:
    """One stick set's dynamics on one sub-interval, with the last evaluation memoised: the right-hand side
    and every guard at the same (t, z) cost one call."""

    def __init__(self, f: FastFunction, u_of, capacity, s):
        self.f, self.u_of, self.capacity, self.s = f, u_of, capacity, s
        self._key = None
        self._val = None
        self._cap_t = None
        self._cap = None

    def cap(self, t):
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
        return self._eval(t, z)[0]

    def zeta(self, t, z):
        return self._eval(t, z)[1]

    def gap(self, t, z):
        return self._eval(t, z)[2]


def _guard(fn, direction):
    fn.terminal = True
    fn.direction = direction
    return fn
