"""Hybrid time-varying LQR along an optimal trajectory.

The reference is the plan replayed in the ideal simulator (``plan_reference``), sampled at the control rate
(``dt``, default 1 ms). On each sample interval the active mode's flow is discretised by RK4
(``SUBSTEPS`` steps of the model's own flow map f_p) and linearised by CasADi's AD at the reference:
delta x_{k+1} = A_k delta x_k + B_k delta u_k, starting with the mode's own projection onto its
constraint (a deviation off it is not a state the plant can be in). An interval that holds a switch at
tau is the composition
pre-switch piece, jump, post-switch piece:

    A_k = A_post Xi A_pre,   B_k = A_post Xi B_pre + B_post,

with Xi the jump map's Jacobian G = dg/dx (time-triggered switching: tau is fixed) or the saltation
matrix Xi = G + (f+ - G f-) grad_h^T / (grad_h^T f-) when the switch is triggered by a guard h(x) = 0, so
that tau moves with the state. The discrete Riccati recursion runs backwards over the samples (through
the switches by the composed A_k, B_k):

    P_K = Q_f,   K_k = (R + B^T P_{k+1} B)^-1 B^T P_{k+1} A,   P_k = Q + A^T P_{k+1} (A - B K_k).

What the motors can influence depends on the mode: in DEC a joint's spring output is braked and its
link swings freely, so its link states are reachable only through the coupling of the links (the other
joint's motor, via M(q)); ``controllable_directions`` gives the rank of the reachable subspace per stage.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from bistiff.actuators.base import System
from bistiff.hybrid.modes import Mode
from bistiff.model.functions import sx_function
from bistiff.ocp.result import OcpResult
from bistiff.shooting.integrator import rk4
from bistiff.simulate.ideal import simulate

__all__ = ["LqrWeights", "Reference", "HybridLqr", "plan_reference", "discrete_map", "hybrid_lqr",
           "controllable_directions", "SUBSTEPS"]

SUBSTEPS = 4  # RK4 steps per sample interval of the linearisation


@dataclass(frozen=True, kw_only=True)
class LqrWeights:
    """Diagonal weights of the LQR.

    ``q`` per state (default 1 for angles, 0.01 for rates), ``r`` per input relative to the input bound
    squared, ``q_final`` the terminal weight as a multiple of ``q``. On a system with a motor lag, ``q`` may
    leave out the motor velocities (``omega*``): they are weighted as rates.
    """

    q: tuple[float, ...] | None = None
    r: float = 1.0
    q_final: float = 10.0

    def matrices(self, system: System) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Q, R, Q_f) for a system."""
        if self.q is None:
            q = np.array([0.01 if name.startswith(("d", "omega")) else 1.0 for name in system.state_names])
            q[system.design_slice()] = 0.0
        else:
            lag = system.lag_slice()
            if len(self.q) == system.nx - (lag.stop - lag.start) < system.nx:  # the motor velocities: rates
                q = np.insert(np.array(self.q, float), lag.start, np.full(lag.stop - lag.start, 0.01))
            elif len(self.q) != system.nx:
                raise ValueError(f"lqr.q has {len(self.q)} entries: the {system.kind} system has {system.nx} states")
            else:
                q = np.array(self.q, float)
        _, hi = system.input_bounds()
        r = self.r / np.where(np.isfinite(hi), hi, 1.0) ** 2
        return np.diag(q), np.diag(r), self.q_final * np.diag(q)


@dataclass(frozen=True)
class Reference:
    """The plan at the sample times: states x_k (K + 1, nx), inputs u_k (K, nu), modes and switch times."""

    t: np.ndarray  # (K + 1,) sample times
    x: np.ndarray
    u: np.ndarray
    mode: tuple[Mode | None, ...]  # the mode at the start of each sample interval
    switches: tuple[tuple[float, Mode], ...] = ()  # (tau, the mode entered), after t_0

    @property
    def dt(self) -> float:
        """The sample interval, s."""
        return float(self.t[1] - self.t[0])


def plan_reference(system: System, plan: OcpResult, dt: float = 1e-3, *, motor_lag: float = 0.0,
                   motor_start: str = "rest") -> Reference:
    """The plan's controls replayed in the ideal simulator and sampled every ``dt`` (the last sample at t_f).

    With ``motor_lag`` > 0: replayed on the system whose motor velocity follows its command through that lag as
    a state (``System.with_motor_lag``; its states then end with ``omega1..n`` before any design state), the
    motors at rest at t = 0 (``motor_start = "rest"``) or at their first command (``"settled"``): the motion a
    lagged plant makes under the plan's commands, which an LQR designed on it tracks (its states include the
    motor velocity). Without the lag, the plan's own motion.
    """
    t_f = plan.t_f
    n = max(1, int(round(t_f / dt)))
    t = np.linspace(plan.stages[0].t_start, t_f, n + 1)
    schedule = plan.schedule()
    x0 = plan.x0
    if motor_lag > 0:
        if motor_start not in ("rest", "settled"):
            raise ValueError(f"motor_start = {motor_start!r}: must be 'rest' or 'settled'")
        start = np.zeros(system.n) if motor_start == "rest" else plan.controls()(t[0])[:system.n]
        system = system.with_motor_lag(motor_lag)
        x0 = system.with_motor_velocity(x0, start)
    tr = simulate(system, x0, plan.controls(), schedule, samples_per_interval=32)
    # the state right after any jump at a sample time: the simulator's samples after the event
    x = np.column_stack([_at(tr.t, tr[name], t) for name in system.state_names])
    controls = plan.controls()
    u = np.array([controls(0.5 * (a + b)) for a, b in zip(t[:-1], t[1:], strict=True)])
    entries = schedule.entries if schedule is not None else ((t[0], None),)
    modes = tuple(_mode_at(entries, tk) for tk in t[:-1])
    return Reference(t=t, x=x, u=u, mode=modes, switches=tuple((float(a), m) for a, m in entries[1:]))


def _at(ts: np.ndarray, v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Interpolate samples that may repeat a time (before and after a jump): the later value wins."""
    keep = np.concatenate([ts[1:] != ts[:-1], [True]])
    return np.interp(t, ts[keep], v[keep])


def _mode_at(entries, t: float):
    mode = entries[0][1]
    for tau, m in entries[1:]:
        if tau <= t + 1e-12:
            mode = m
    return mode


def discrete_map(system: System, mode: Mode | None) -> ca.Function:
    """``(x, u, h) -> (x_next, A, B)``: SUBSTEPS RK4 steps of f_p over h, and its Jacobians in x and u."""
    cache = system.cache("lqr")
    if mode not in cache:
        x, u, h = system.x, system.u, ca.SX.sym("h")
        z = rk4(system.flow(mode).f, x, u, h, SUBSTEPS)
        name = "phi_" + (mode.name.replace("-", "_") if mode else "flow")
        cache[mode] = sx_function(name, [x, u, h], [z, ca.jacobian(z, x), ca.jacobian(z, u)],
                                  ["x", "u", "h"], ["x_next", "A", "B"])
    return cache[mode]


def _jump_jacobian(system: System, mode: Mode | None) -> ca.Function:
    cache = system.cache("lqr")
    if ("G", mode) not in cache:
        g = system.flow(mode).g(system.x)[0]
        cache[("G", mode)] = sx_function("G", [system.x], [ca.jacobian(g, system.x)], ["x"], ["G"])
    return cache[("G", mode)]


def jump_matrix(system: System, mode: Mode, x_minus: np.ndarray, u: np.ndarray, prev: Mode | None,
                guard: np.ndarray | None = None) -> np.ndarray:
    """The deviation map through a switch into ``mode`` at x^-.

    G = dg/dx, or with ``guard`` (the gradient of h, the switch triggered by h(x) = 0) the saltation matrix
    G + (f+ - G f-) grad_h^T / (grad_h^T f-).
    """
    g = system.flow(mode).g
    G = np.asarray(_jump_jacobian(system, mode)(x_minus))
    if guard is None:
        return G
    f_minus = np.asarray(system.flow(prev).f(x_minus, u)).ravel()
    x_plus = np.asarray(g(x_minus)[0]).ravel()
    f_plus = np.asarray(system.flow(mode).f(x_plus, u)).ravel()
    rate = float(guard @ f_minus)
    if abs(rate) < 1e-12:
        raise ValueError("the guard is tangent to the flow at the switch: its time is not a function of the state")
    return G + np.outer(f_plus - G @ f_minus, guard) / rate


@dataclass(frozen=True)
class HybridLqr:
    """Gains K_k (K, nu, nx) along a reference, with the linearisation they came from."""

    reference: Reference
    gains: np.ndarray
    A: np.ndarray  # (K, nx, nx)
    B: np.ndarray  # (K, nx, nu)
    P0: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))

    def gain(self, k: int) -> np.ndarray:
        """The gain of sample interval k."""
        return self.gains[min(max(k, 0), len(self.gains) - 1)]


def linearise(system: System, ref: Reference, guards: dict[int, np.ndarray] | None = None) -> tuple[np.ndarray,
                                                                                                   np.ndarray]:
    """A_k, B_k of every sample interval (through the switches; ``guards``: switch index -> grad h)."""
    K, nx, nu = len(ref.u), system.nx, system.nu
    A, B = np.zeros((K, nx, nx)), np.zeros((K, nx, nu))
    for k in range(K):
        a, b = ref.t[k], ref.t[k + 1]
        x, u = ref.x[k], ref.u[k]
        inside = [(i, tau, m) for i, (tau, m) in enumerate(ref.switches) if a < tau <= b]  # at b: post piece 0
        # a state off the mode's constraint is not one the plant can be in: the mode's own projection
        # (its jump map's Jacobian at the consistent reference) first, as the simulator applies it
        mode, Bk, t = ref.mode[k], np.zeros((nx, nu)), a
        Ak = np.asarray(_jump_jacobian(system, mode)(x))
        for i, tau, new in inside:
            xn, Ap, Bp = (np.asarray(v) for v in discrete_map(system, mode)(x, u, tau - t))
            Ak, Bk = Ap @ Ak, Ap @ Bk + Bp
            xn = xn.ravel()
            Xi = jump_matrix(system, new, xn, u, mode, None if guards is None else guards.get(i))
            Ak, Bk = Xi @ Ak, Xi @ Bk
            x, mode, t = np.asarray(system.flow(new).g(xn)[0]).ravel(), new, tau
        _, Ap, Bp = (np.asarray(v) for v in discrete_map(system, mode)(x, u, b - t))
        A[k], B[k] = Ap @ Ak, Ap @ Bk + Bp
    return A, B


def hybrid_lqr(system: System, ref: Reference, weights: LqrWeights | None = None,
               guards: dict[int, np.ndarray] | None = None, *, hold_bounds: bool = True) -> HybridLqr:
    """The discrete Riccati recursion backwards along ``ref`` (module docstring).

    ``hold_bounds``: an input the reference holds at its bound on a sample interval (a bang arc of a
    maximum-speed plan) gives no feedback there: a correction could only move it inward, away from the bound
    the optimum chose, and saturation clips the other side; its column of B_k is dropped, so the gains use the
    inputs that are free (and the recursion knows the others are not). Off: every input corrects.
    """
    Q, R, Qf = (weights or LqrWeights()).matrices(system)
    A, B = linearise(system, ref, guards)
    free = B
    if hold_bounds:
        lo, hi = system.input_bounds()
        tol = 1e-6 * np.maximum(1.0, np.maximum(np.abs(lo), np.abs(hi)))
        held = (np.abs(ref.u - hi) <= tol) | (np.abs(ref.u - lo) <= tol)  # (K, nu)
        free = B * ~held[:, None, :]
    P = Qf
    gains = np.zeros((len(A), system.nu, system.nx))
    for k in range(len(A) - 1, -1, -1):
        BtP = free[k].T @ P
        Kk = np.linalg.solve(R + BtP @ free[k], BtP @ A[k])
        gains[k] = Kk
        P = Q + A[k].T @ P @ (A[k] - free[k] @ Kk)
        P = 0.5 * (P + P.T)
    return HybridLqr(reference=ref, gains=gains, A=A, B=B, P0=P)


def controllable_directions(lqr: HybridLqr, tol: float = 1e-9) -> list[dict]:
    """Per stage of constant mode: the rank of the states the inputs reach over the stage.

    The rank of the controllability Gramian sum Phi B B^T Phi^T, and its smallest nonzero singular value.
    """
    ref, out = lqr.reference, []
    k = 0
    while k < len(ref.mode):
        m, j = ref.mode[k], k
        while j < len(ref.mode) and ref.mode[j] == m:
            j += 1
        nx = lqr.A.shape[1]
        W, Phi = np.zeros((nx, nx)), np.eye(nx)
        for i in range(j - 1, k - 1, -1):  # reachable at the stage's end
            W += Phi @ lqr.B[i] @ lqr.B[i].T @ Phi.T
            Phi = Phi @ lqr.A[i]
        s = np.linalg.svd(W, compute_uv=False)
        rank = int(np.sum(s > tol * s[0])) if s[0] > 0 else 0
        out.append({"mode": str(m) if m is not None else "", "t_start": float(ref.t[k]), "t_end": float(ref.t[j]),
                    "rank": rank, "states": nx, "smallest": float(s[rank - 1]) if rank else 0.0})
        k = j
    return out
