"""Multiple shooting of a clutched problem: nodes, an explicit integrator per interval, stage durations free.

The formulation the real-time MPC is built on (a node holds the state and the motor commands, nothing else),
beside the collocation of ``bistiff.ocp.transcription``. Per stage s (mode m_s, N_s intervals, duration T_s):
node states z_{s,0..N_s} and commands u_{s,0..N_s-1} held per interval, with

    z_{s,j+1} = F_{m_s}(z_{s,j}, u_{s,j}, T_s / N_s)     (``substeps`` classic RK4 steps of the mode's flow,
                                                           ``bistiff.shooting.integrator.rk4``)
    z_{s+1,0} = g_{m_{s+1}}(z_{s,N_s})                    (the jump map of the mode entered)
    z_{0,0} = x0,  sum_s T_s = t_f,  T_s >= min_duration, u within the input bounds, z within the state bounds,

with x0 and t_f the NLP's parameters (a re-plan's measured state and what remains of the horizon; after them the
system's flow parameters where its flows take some, ``System.flow_parameters``: an estimating MPC's model errors),
and the objective's terminal cost (``max_tcp_speed``: -v_TCP(t_f)^2). The same system's flows and jumps feed
it as they feed the simulator and the collocation: no second copy of the model. Limits and the other
objectives are not formulated here yet (refused, naming them). ``solve`` hands the NLP to Ipopt (exact
Hessian): the multiple-shooting optimum, the reference the real-time iteration is measured against.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from bistiff.actuators.base import flow_call
from bistiff.ocp.objectives import MaxTcpSpeed
from bistiff.ocp.problem import IpoptOptions, OcpProblem
from bistiff.shooting.integrator import rk4

__all__ = ["Shooting", "ShootingResult"]


@dataclass(frozen=True)
class ShootingResult:
    """A multiple-shooting solution: Ipopt's status, the stage durations, each stage's nodes and commands."""

    status: str
    iterations: int
    durations: tuple[float, ...]
    Z: tuple[np.ndarray, ...]  # per stage (nz, N_s + 1), the nodes (the first after the stage's jump)
    U: tuple[np.ndarray, ...]  # per stage (nu, N_s)
    v_tcp: float  # m/s, at the last node

    @property
    def success(self) -> bool:
        """Whether Ipopt converged."""
        return self.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class Shooting:
    """The multiple-shooting NLP of ``problem`` on ``intervals`` per stage, ``substeps`` RK4 steps per interval."""

    def __init__(self, problem: OcpProblem, intervals: tuple[int, ...], *, substeps: int = 4):
        if not isinstance(problem.objective, MaxTcpSpeed):
            raise ValueError(f"multiple shooting: the objective {problem.objective.name} is not formulated yet "
                             "(max_tcp_speed is)")
        if problem.limits is not None and problem.limits.kinds:
            raise ValueError(f"multiple shooting: the limits ({', '.join(problem.limits.kinds)}) are not "
                             "formulated yet")
        if len(intervals) != problem.n_stages:
            raise ValueError(f"intervals: {len(intervals)} entries for {problem.n_stages} stages")
        self.problem, self.intervals, self.substeps = problem, tuple(int(n) for n in intervals), int(substeps)
        system = problem.system
        self.system, self.nz, self.nu = system, system.nx, system.nu
        self.n_flow = len(system.flow_parameters())
        self._steps = [self.step(m) for m in problem.modes]
        self._maps = [step.map(n) for step, n in zip(self._steps, self.intervals, strict=True)]
        self._build()

    def step(self, mode) -> ca.Function:
        """(z, u, h, e) -> the state after one interval of length h: the mode's RK4 steps.

        Mapped over a stage by the NLP; the real-time iteration's blocks differentiate it.
        """
        z, u, h, e = ca.SX.sym("z", self.nz), ca.SX.sym("u", self.nu), ca.SX.sym("h"), ca.SX.sym("e", self.n_flow)
        f = self.system.flow(mode).f
        return ca.Function("F", [z, u, h, e], [rk4(lambda a, b: flow_call(f, e, a, b), z, u, h, self.substeps)])

    def jump(self, mode, z, e):
        """The jump map into ``mode`` at ``z`` (the flow parameters ``e`` where it takes them)."""
        return flow_call(self.system.flow(mode).g, e, z)[0]

    def _build(self) -> None:
        p, nz, nu = self.problem, self.nz, self.nu
        S = p.n_stages
        T = ca.MX.sym("T", S)
        Z = [ca.MX.sym(f"Z{s}", nz, n + 1) for s, n in enumerate(self.intervals)]
        U = [ca.MX.sym(f"U{s}", nu, n) for s, n in enumerate(self.intervals)]
        x0, t_f, e = ca.MX.sym("x0", nz), ca.MX.sym("t_f"), ca.MX.sym("e", self.n_flow)
        g = [Z[0][:, 0] - x0]  # the start: a parameter (the measured state of a re-plan)
        for s, n in enumerate(self.intervals):
            nxt = self._maps[s](Z[s][:, :-1], U[s], ca.repmat(T[s] / n, 1, n), ca.repmat(e, 1, n))
            g.append(ca.vec(Z[s][:, 1:] - nxt))
            if s + 1 < S:
                g.append(Z[s + 1][:, 0] - self.jump(p.modes[s + 1], Z[s][:, -1], e))
        g.append(ca.sum1(T) - t_f)  # the horizon: a parameter (what remains of it, for a re-plan)
        speed = self.system.tcp(x=Z[-1][:, -1], u=ca.DM.zeros(nu))["speed"]
        self._w = ca.vertcat(T, *(ca.vec(z) for z in Z), *(ca.vec(u) for u in U))
        # the nodes y and what a robot is given v (durations, commands): the real-time iteration condenses y out
        self.y, self.v = ca.vertcat(*(ca.vec(z) for z in Z)), ca.vertcat(T, *(ca.vec(u) for u in U))
        self.nlp = {"x": self._w, "p": ca.vertcat(x0, t_f, e), "f": -speed ** 2, "g": ca.vertcat(*g)}
        self._speed = ca.Function("speed", [self._w], [speed])
        self.ng = int(self.nlp["g"].numel())

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The variables' bounds (durations, nodes, commands)."""
        p = self.problem
        zlo, zhi = self.system.state_bounds()
        ulo, uhi = self.system.input_bounds()
        lo = [np.full(p.n_stages, p.min_duration)]
        if p.n_stages > 1:  # the first switch's command issued at t >= 0 (a clutch latency)
            lo[0][0] = max(p.min_duration, p.first_stage_min)
        hi = [np.full(p.n_stages, np.inf)]
        for n in self.intervals:
            lo.append(np.tile(zlo, n + 1))
            hi.append(np.tile(zhi, n + 1))
        lo += [np.tile(ulo, n) for n in self.intervals]
        hi += [np.tile(uhi, n) for n in self.intervals]
        return np.concatenate(lo), np.concatenate(hi)

    def pack(self, durations, Z, U) -> np.ndarray:
        """The variable vector of durations, nodes and commands (per stage, column-major as CasADi's vec)."""
        return np.concatenate([np.asarray(durations, float), *(np.asarray(z, float).ravel(order="F") for z in Z),
                               *(np.asarray(u, float).ravel(order="F") for u in U)])

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
        """Durations, nodes and commands of a variable vector (``pack``'s inverse)."""
        w = np.asarray(w, float).ravel()
        S = self.problem.n_stages
        k, Z, U = S, [], []
        for n in self.intervals:
            Z.append(w[k:k + self.nz * (n + 1)].reshape((self.nz, n + 1), order="F"))
            k += self.nz * (n + 1)
        for n in self.intervals:
            U.append(w[k:k + self.nu * n].reshape((self.nu, n), order="F"))
            k += self.nu * n
        return w[:S], Z, U

    def guess_from(self, result) -> np.ndarray:
        """The variables of a collocation result on the same grid (its durations, boundary states, commands)."""
        if tuple(st.N for st in result.stages) != self.intervals:
            raise ValueError(f"guess: a result on {tuple(st.N for st in result.stages)} intervals, not "
                             f"{self.intervals}")
        return self.pack([st.duration for st in result.stages], [st.X for st in result.stages],
                         [st.U for st in result.stages])

    def speed(self, w: np.ndarray) -> float:
        """The TCP speed at the last node of ``w`` (m/s)."""
        return float(self._speed(w))

    def rollout(self, x0: np.ndarray, durations, U) -> np.ndarray:
        """The variables of commands ``U`` and ``durations`` played from ``x0``: nodes on the integrator's motion."""
        Z, z = [], np.asarray(x0, float)
        e = np.array(self.system.flow_parameters())
        for s, n in enumerate(self.intervals):
            if s:
                z = np.asarray(self.jump(self.problem.modes[s], z, e)).ravel()
            cols = [z]
            for j in range(n):
                z = np.asarray(self._steps[s](z, U[s][:, j], durations[s] / n, e)).ravel()
                cols.append(z)
            Z.append(np.column_stack(cols))
        return self.pack(durations, Z, U)

    def parameters(self, x0: np.ndarray | None = None, t_f: float | None = None, flow=None) -> np.ndarray:
        """The NLP's parameters: the start, the horizon and the flow parameters.

        By default the problem's start, its t_f and the system's flow parameters.
        """
        p = self.problem
        start = (p.x0 if p.x0 is not None else self.system.rest_state()) if x0 is None else x0
        e = self.system.flow_parameters() if flow is None else flow
        return np.concatenate([np.asarray(start, float).ravel(), [p.t_f if t_f is None else t_f],
                               np.asarray(e, float).ravel()])

    def solve(self, guess: np.ndarray, options: IpoptOptions | None = None, *, x0: np.ndarray | None = None,
              t_f: float | None = None) -> ShootingResult:
        """Ipopt on the NLP from ``guess`` (exact Hessian): the multiple-shooting optimum from ``x0`` over ``t_f``."""
        opts = options or IpoptOptions()
        solver = ca.nlpsol("shooting", "ipopt", self.nlp, {
            "print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "max_iter": opts.max_iter,
                                           "tol": opts.tol, "mu_init": opts.mu_init}})
        lo, hi = self.bounds()
        sol = solver(x0=np.clip(guess, lo, hi), p=self.parameters(x0, t_f), lbx=lo, ubx=hi, lbg=0.0, ubg=0.0)
        stats = solver.stats()
        w = np.asarray(sol["x"]).ravel()
        durations, Z, U = self.unpack(w)
        return ShootingResult(status=str(stats["return_status"]), iterations=int(stats["iter_count"]),
                              durations=tuple(float(d) for d in durations), Z=tuple(Z), U=tuple(U),
                              v_tcp=self.speed(w))
