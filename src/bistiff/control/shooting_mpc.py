"""The MPC's re-plans as real-time iterations on the multiple-shooting NLP (``MpcOptions(solver="shooting")``).

``ShootingReplanner`` is the ``Replanner``'s shooting path: per number of remaining stages a ``Shooting`` NLP
(the problem's remaining modes on their intervals, ``SUBSTEPS`` RK4 steps each) and its ``RealTimeIteration``,
built before the motion. A re-plan at t from the measured state: the applied plan shifted to t (its current
stage's remaining part resampled on that stage's intervals: nodes from the plan's own polynomials, commands as
held), ``prepare`` around it, ``feedback`` at the measurement, the step's iterate returned as the plan the plant
plays (an ``OcpResult`` whose stages' states are the nodes, linear between them: one collocation point per
interval, at its end). The step's record times both phases (``seconds`` the whole step, ``feedback_seconds``
the QP after the measurement). The multipliers of the last step carry to the next while the stage count holds.
"""

from __future__ import annotations

import time

import numpy as np

from bistiff.ocp.problem import OcpProblem
from bistiff.ocp.result import OcpResult, StageSolution
from bistiff.ocp.rti import Prepared, RealTimeIteration, Step
from bistiff.ocp.shooting import Shooting

__all__ = ["ShootingReplanner", "SUBSTEPS", "SHOOTING"]

SUBSTEPS = 2  # RK4 steps per interval: the collocation optimum to 1e-8 (docs/control.md)
SHOOTING = "shooting"  # the MPC solver's name
NODE_TAU = np.array([1.0])  # a shooting plan's one "collocation point" per interval: its end node


class ShootingReplanner:
    """Real-time iterations on what remains of ``problem`` (module docstring); ``intervals`` per stage."""

    def __init__(self, problem: OcpProblem, intervals: tuple[int, ...], *, solver: str = "daqp",
                 compiled: bool = False):
        self.problem, self.intervals, self.solver = problem, tuple(intervals), solver
        self.compiled = bool(compiled)  # asked for; ``RealTimeIteration.compiled`` says whether it is
        self._rti: dict[int, RealTimeIteration] = {}
        self._last: dict[int, Step] = {}

    def rti(self, k: int) -> RealTimeIteration:
        """The iteration of the problem that remains from stage ``k`` on (built once)."""
        if k not in self._rti:
            rest = self.problem.from_stage(k)
            self._rti[k] = RealTimeIteration(Shooting(rest, self.intervals[k:], substeps=SUBSTEPS),
                                             solver=self.solver, compiled=self.compiled)
        return self._rti[k]

    @property
    def runs_compiled(self) -> bool:
        """Whether every iteration built so far runs its derivatives compiled (False when none is built)."""
        return bool(self._rti) and all(r.compiled for r in self._rti.values())

    def build(self) -> None:
        """Every stage count's iteration, now (before the motion)."""
        for k in range(self.problem.n_stages):
            self.rti(k)

    def prepare(self, k: int, plan: OcpResult, elapsed: float, t_rem: float,
                flow=None) -> tuple[RealTimeIteration, Prepared]:
        """The preparation of a step from ``plan`` (in force ``elapsed`` s, in stage ``k``) over ``t_rem`` s.

        The iteration it uses and its prepared QP (the last step's multipliers carried while the stage count holds);
        ``flow``: the model's flow parameters (an estimating MPC's errors; default the problem's system's).
        """
        rti = self.rti(k)
        last = self._last.get(k)
        lam = last.lam if last is not None else np.zeros(rti.ng)
        return rti, rti.prepare(self.shifted(rti.ms, plan, elapsed, t_rem), lam, t_rem, flow)

    def feedback(self, k: int, rti: RealTimeIteration, prep: Prepared, x_hat: np.ndarray) -> Step:
        """The feedback of a prepared step at the measurement (its command; the iterate on demand)."""
        step = rti.feedback(prep, x_hat)
        self._last = {k: step}
        return step

    def replan(self, k: int, plan: OcpResult, elapsed: float, x_hat: np.ndarray,
               t_rem: float, flow=None) -> tuple[OcpResult, float, float, Step]:
        """One step from ``plan`` (in force ``elapsed`` s, in stage ``k`` of the problem) at the measurement.

        The plan it gives, the step's seconds, its feedback phase's seconds (``flow``: as ``prepare``'s) and the
        step (its ``path`` and ``status``: a failed QP gives no step, the plan shifted).
        """
        start = time.perf_counter()
        rti, prep = self.prepare(k, plan, elapsed, t_rem, flow)
        t_fb = time.perf_counter()
        step = self.feedback(k, rti, prep, x_hat)
        fb = time.perf_counter() - t_fb
        wall = time.perf_counter() - start
        return self.result(rti.ms, step.w, x_hat, wall), wall, fb, step

    @staticmethod
    def shifted(ms: Shooting, plan: OcpResult, elapsed: float, t_rem: float) -> np.ndarray:
        """The variables of ``plan`` shifted by ``elapsed``: its first stage's remaining part on that stage's grid."""
        first = plan.stages[0]
        left = max(first.duration - elapsed, ms.problem.min_duration)
        n = ms.intervals[0]
        s_nodes = np.clip((elapsed + left * np.arange(n + 1) / n) / first.duration, 0.0, 1.0)
        s_mid = (elapsed + left * (np.arange(n) + 0.5) / n) / first.duration
        cols = np.clip(np.floor(s_mid * first.N).astype(int), 0, first.N - 1)
        durations = [left, *(st.duration for st in plan.stages[1:])]
        scale = t_rem / sum(durations)  # what remains of the horizon, shared as the plan shares it
        Z = [first.at_normalised(s_nodes), *(st.X for st in plan.stages[1:])]
        U = [first.U[:, cols], *(st.U for st in plan.stages[1:])]
        for s, st in enumerate(plan.stages[1:], 1):
            if st.N != ms.intervals[s]:
                s_n = np.linspace(0.0, 1.0, ms.intervals[s] + 1)
                Z[s] = st.at_normalised(s_n)
                U[s] = st.U[:, np.clip(np.floor((s_n[:-1] + 0.5 / ms.intervals[s]) * st.N).astype(int), 0,
                                       st.N - 1)]
        return ms.pack([d * scale for d in durations], Z, U)

    def result(self, ms: Shooting, w: np.ndarray, x_hat: np.ndarray, seconds: float) -> OcpResult:
        """The plan of a step's iterate ``w`` (module docstring)."""
        durations, Z, U = ms.unpack(w)
        stages, t0 = [], 0.0
        for mode, d, z, u in zip(ms.problem.modes, durations, Z, U, strict=True):
            stages.append(StageSolution(mode=mode,  # type: ignore[arg-type]
                                        t_start=t0, duration=float(d), X=z, Xc=z[:, 1:].copy(), U=u,
                                        _tau=NODE_TAU))
            t0 += float(d)
        v = ms.speed(w)
        system = ms.system
        return OcpResult(status="real-time iteration", success=True, iterations=1, solve_seconds=seconds,
                         objective=-v ** 2, v_tcp=v, effort=0.0, stages=tuple(stages),
                         state_names=tuple(system.state_names), input_names=tuple(system.input_names),
                         tau=NODE_TAU, x0=np.asarray(x_hat, float).copy(), history=({"solver": SHOOTING},))

