"""Multi-stage direct collocation of a fixed mode sequence with free stage durations (Section III-A).

Stage k (mode p_k, duration T_k, N_k intervals of length h_k = T_k / N_k) has, per interval j, the state at
its start ``X[k][:, j]``, states at the d collocation points ``Xc[k][:, j d : (j+1) d]`` and a constant
control ``U[k][:, j]``. On the normalised interval tau in [0, 1] the state is the Lagrange polynomial through
(0, X) and (tau_c, Xc); with CasADi's collocation coefficients (C, D, B):

    [X, Xc] C = h f_p(Xc, U)           (defects at the collocation points)
    X[:, j+1] = [X, Xc] D              (continuity)
    X[k+1][:, 0] = g_{p_{k+1}}(X[k][:, N_k])   (the jump map into the next mode, eq. 7)

Stage k's step length is a decision variable per interval, ``h[k][j]``, chained equal
(``h[k][j+1] = h[k][j]``), and ``sum_k N_k h[k][0] = t_f``. A single duration variable per stage would
put one dense column into the KKT matrix; the chain keeps it banded. Fixed durations are the same NLP with
the step lengths' bounds pinned (lbx = ubx), so one NLP serves fixed, free and scanned durations alike.

A stage may instead have relaxed clutches (``RelaxedClutches``, contact-implicit optimisation): the
clutch variables c (n x N, in [0, 1], constant per interval) are decision variables, the flow and reset
are the system's ``relaxed`` ones, the state is reset into each interval's constraint at its start,
c (1 - c) <= eps (a parameter, for a homotopy) and a penalty on switching is added to the cost.

NLP parameters (so one solver serves many values): t_f, then the objective's (e.g. the target speed),
then each relaxed stage's eps, then the system's flow parameters (``System.flow_parameters``: e.g. the
smoothing width of ``SmoothFriction``, whose homotopy so solves one NLP at every width). The objective's
formulas are its own (``bistiff.ocp.objectives``).
The NLP is built once per (system, stages, method, objective kind, min_duration) and cached; ``solve``
creates its solvers.
"""

from __future__ import annotations

import weakref
from dataclasses import replace
from typing import Any

import casadi as ca
import numpy as np

from bistiff.actuators.base import Flow, System, clear_system_caches, flow_call
from bistiff.errors import TooLarge
from bistiff.hybrid.modes import Mode
from bistiff.ocp.layout import Builder, StageLayout, StageValues
from bistiff.ocp.objectives import Measures, Objective
from bistiff.ocp.problem import Collocation, RelaxedClutches, Stage

__all__ = ["Transcription", "transcription_for", "RelaxedClutches", "clear_cache", "estimated_variables",
           "MAX_NLP_VARIABLES", "EXPAND_LIMIT"]

MAX_NLP_VARIABLES = 500_000  # 2 stages x 2000 intervals of the paper robot: 1.7e5 (builds in ~4 s, unexpanded)
EXPAND_LIMIT = 200_000  # SX operations of the dynamics over all collocation points (Sim. 1: 2e4)


def estimated_variables(system: System, intervals: tuple[int, ...], degree: int) -> int:
    """Decision variables of the NLP: per interval a step, the states at d + 1 points and the inputs."""
    return sum(N * (1 + system.nx * (degree + 1) + system.nu) + system.nx for N in intervals)


def _stage_flow(system: System, stage: Stage) -> Flow:
    return _relaxed_flow(system) if isinstance(stage, RelaxedClutches) else system.flow(stage)


class Transcription:
    """The NLP of a multi-stage problem.

    ``nlp`` (x, p, f, g for ``ca.nlpsol``), bounds, the layout of the decision vector, and numeric functions of
    it (``speed_fn``, ``effort_fn``).
    """

    def __init__(self, system: System, modes: tuple[Stage, ...], method: Collocation, objective: Objective,
                 min_duration: float, limit_kinds: tuple[str, ...] = ()):
        self.system, self.modes, self.method = system, modes, method
        self.limit_kinds = limit_kinds
        self.objective_kind, self.min_duration = type(objective), min_duration
        self.nx, self.nu, self.d = system.nx, system.nu, method.degree
        self.tau = np.array(ca.collocation_points(self.d, method.scheme))
        C, D, B = ca.collocation_coeff(self.tau)
        self.C, self.D, self.B = np.array(C), np.array(D).ravel(), np.array(B).ravel()
        Ns = method.per_stage(len(modes))
        self.n_variables = estimated_variables(system, Ns, self.d)
        if self.n_variables > MAX_NLP_VARIABLES:
            raise TooLarge(f"method.intervals: the NLP would have {self.n_variables:.3g} variables ({len(modes)} "
                           f"stages x {'/'.join(map(str, Ns))} intervals x {self.nx} states x {self.d + 1} points); "
                           f"bistiff builds at most {MAX_NLP_VARIABLES:.0e}: use fewer intervals")
        # operations of the dynamics in the expanded NLP: expanding (SX) makes each iteration faster, but
        # building it costs about 20 us per operation and cannot be interrupted; beyond the limit, MX
        self.expanded_ops = sum(N * self.d * _stage_flow(system, m).f.n_instructions()
                                for m, N in zip(modes, Ns, strict=True))
        self.expand = self.expanded_ops <= EXPAND_LIMIT
        n_obj = len(objective.parameter_values())
        n_relaxed = sum(isinstance(m, RelaxedClutches) for m in modes)
        self.n_flow = len(system.flow_parameters())
        p_tf, p_obj, p_eps = ca.MX.sym("t_f"), ca.MX.sym("objective", n_obj), ca.MX.sym("eps", n_relaxed)
        self._p_flow = ca.MX.sym("flow", self.n_flow)
        self.n_parameters = 1 + n_obj + n_relaxed + self.n_flow

        b = Builder()
        effort, penalty, x_f, durations, chains, relaxed = self._stages(b, Ns, p_eps)
        for k, ch in chains:
            b.con(ch, kind="equal steps", stage=k)
        self.i_horizon = b.con(sum(durations) - p_tf, kind="horizon")  # index of sum(durations) - t_f in g
        # the final input: the rigid chain's link rates are its inputs (the other systems' speed ignores u)
        pos, vel, speed = system.tcp(x_f, self._U[-1][:, -1])
        form = objective.formulate(Measures(speed=speed, effort=effort, position=pos, velocity=vel,
                                            gravity=system.gravity), p_obj)
        for expr, lo, hi in form.constraints:
            b.con(expr, lo, hi, kind="objective")
        for k, Cv, eps in relaxed:  # relaxed complementarity c (1 - c) <= eps
            b.con(ca.vec(Cv * (1 - Cv)) - eps, -np.inf, 0.0, kind="complementarity", stage=k)
        measures = self._limit_rows(b)
        self.nw = b.offset
        self.lbw, self.ubw = np.concatenate(b.lbw), np.concatenate(b.ubw)
        self.lbg, self.ubg = np.concatenate(b.lbg), np.concatenate(b.ubg)
        self.row_tags = tuple(b.tags)  # (stage or None, kind, first row, rows) of every block of g, in order
        W, P = ca.vertcat(*b.w), ca.vertcat(p_tf, p_obj, p_eps, self._p_flow)
        cost = form.cost + penalty if relaxed else form.cost
        self.nlp = {"x": W, "p": P, "f": cost, "g": ca.vertcat(*b.g)}
        self.speed_fn = ca.Function("speed", [W], [speed])
        # every limit measure at every collocation point of every stage, (n, points) each (for the report)
        self.measure_fn = ca.Function("measures", [W, P], [ca.horzcat(*v) for v in measures.values()],
                                      ["w", "p"], list(measures))
        self.effort_fn = ca.Function("effort", [W, P], [effort])
        self.solvers: dict[str, ca.Function] = {}  # made by bistiff.ocp.solve, per solver options
        self.callbacks: dict[str, ca.Callback] = {}  # their iteration callbacks (progress)
        # (stage, mode, rtol, atol) -> (integrator, node columns, collocation columns): rollout_function
        self._rollouts: dict[tuple, tuple] = {}

    def _fast(self) -> tuple:
        """The effort and measure functions evaluated through their buffers (expanded with the NLP), made once."""
        from bistiff.nlp.kkt import Buffered

        if self not in _FAST:
            _FAST[self] = tuple(Buffered(fn.expand() if self.expand else fn)
                                for fn in (self.effort_fn, self.measure_fn))
        return _FAST[self]

    def effort(self, w: np.ndarray, p: np.ndarray) -> float:
        """``effort_fn`` at (w, p), fast (a result's effort)."""
        return float(self._fast()[0](w, p)[0][0])

    def peaks(self, w: np.ndarray, p: np.ndarray) -> dict[str, list[float]]:
        """Every limit measure's largest magnitude per joint over the collocation points (a result's peaks)."""
        fn = self.measure_fn
        values = self._fast()[1](w, p)
        return {fn.name_out(i): np.abs(v.reshape(fn.size_out(i), order="F")).max(axis=1).tolist()
                for i, v in enumerate(values)}

    def _limit_rows(self, b: Builder) -> dict[str, list]:
        """Constrain the kinds in ``limit_kinds`` at the collocation points; return every measure, per kind.

        The bounds are set per solve by ``limit_bounds``; the measures feed the report.
        """
        self.limit_rows: list[tuple[str, int, int]] = []  # (kind, first row in g, number of points)
        measures: dict[str, list] = {}
        for k, (stage, L, Xc, U) in enumerate(zip(self.modes, self.layouts, self._Xc, self._U, strict=True)):
            Uc = ca.reshape(ca.repmat(U, self.d, 1), self.nu, L.N * self.d)  # column j d + c: interval j's input
            for kind, fn in self.system.measures(stage).items():
                values = flow_call(fn.map(L.N * self.d), self._p_flow, Xc, Uc)
                measures.setdefault(kind, []).append(values)
                if kind in self.limit_kinds:
                    self.limit_rows.append((kind, b.con(values, -np.inf, np.inf, kind=f"limit {kind}", stage=k),
                                             L.N * self.d))
        if "positive_work" in self.limit_kinds:
            budget, work = self._positive_work(b)
            measures["positive_work"] = [work]
            self.limit_rows.append(("positive_work", b.con(budget, -np.inf, np.inf, kind="limit positive_work"), 1))
        for kind in self.limit_kinds:
            if kind not in measures:
                raise ValueError(f"limits.{kind}: not a measure of the {self.system.kind} system")
        return measures

    def _positive_work(self, b: Builder):
        """The motors' positive work over the horizon, as an epigraph.

        Per collocation point and actuator a slack S >= 0 with S >= P (the motor power), integrated by the
        collocation's quadrature weights.

        At a budget that binds, the optimum holds S = max(P, 0) wherever it matters (a larger S only spends
        budget); the slacks make the kink of max(P, 0) smooth for the solver. Returns the slacks' integral
        (the constrained row) and the same quadrature of max(P, 0) (the plan's positive work, for the report).
        """
        P = self.system.motor_power
        budget: Any = 0
        work: Any = 0
        for k, (L, Xc, U) in enumerate(zip(self.layouts, self._Xc, self._U, strict=True)):
            S = ca.MX.sym(f"S{k}", self.system.n, L.N * self.d)
            self.layouts[k] = replace(L, S=b.var(S, 0.0, np.inf))
            Uc = ca.reshape(ca.repmat(U, self.d, 1), self.nu, L.N * self.d)
            power = P.map(L.N * self.d)(Xc, Uc)
            b.con(S - power, 0.0, np.inf, kind="positive power", stage=k)
            budget = budget + self._quadrature(S, k)
            work = work + self._quadrature(ca.fmax(power, 0), k)
        return budget, work

    def _quadrature(self, values, k: int):
        """Stage k's integral of the sum over the rows of values at its collocation points (n, N d)."""
        per_point = ca.reshape(ca.sum1(values), self.d, self.layouts[k].N)  # column j: interval j's points
        return ca.dot(ca.DM(self.B).T @ per_point, self._h[k])

    def limit_bounds(self, limits, lbg: np.ndarray, ubg: np.ndarray) -> None:
        """Set the rows of the constrained limits in lbg, ubg (copies) from a ``Limits``."""
        n = self.system.n
        for kind, start, points in self.limit_rows:
            cap = np.tile(limits.per_joint(kind, n), points)
            lbg[start:start + cap.size], ubg[start:start + cap.size] = -cap, cap

    def parameters(self, t_f: float, objective: Objective, eps: tuple[float, ...] = (),
                   flow: tuple[float, ...] = ()) -> np.ndarray:
        """The NLP parameter vector.

        For a horizon, an objective's values, the relaxed stages' eps and the system's flow parameters
        (``System.flow_parameters`` of the problem's system).
        """
        if len(flow) != self.n_flow:
            raise ValueError(f"flow parameters: {len(flow)} values for {self.n_flow}")
        return np.array([t_f, *objective.parameter_values(), *eps, *flow], float)

    def _stages(self, b: Builder, Ns: tuple[int, ...], p_eps):
        s = self.system
        lo_u, hi_u = s.input_bounds()
        lo_x, hi_x = s.state_bounds()
        # the design states are constant (zero rate, kept by the jumps): bounded at the initial point only
        # (``solve.bounds``), a bound at every point would repeat it as degenerate active constraints
        lo_x[s.design_slice()], hi_x[s.design_slice()] = -np.inf, np.inf
        u_scale = np.where(np.isfinite(hi_u), np.maximum(np.abs(lo_u), np.abs(hi_u)), 1.0)
        layouts: list[StageLayout] = []
        self._Xc: list[Any] = []
        self._U: list[Any] = []
        self._h: list[Any] = []  # each stage's step lengths (1, N)
        durations: list[Any] = []
        chains: list[tuple[int, Any]] = []
        relaxed: list[tuple[int, Any, Any]] = []
        effort: Any = 0
        penalty: Any = 0
        prev_end: Any = None
        for k, (mode, N) in enumerate(zip(self.modes, Ns, strict=True)):
            h = ca.MX.sym(f"h{k}", 1, N)
            self._h.append(h)
            sh = b.var(h, self.min_duration / N, np.inf)
            durations.append(N * h[0])
            if N > 1:
                chains.append((k, h[1:] - h[:-1]))
            X, Xc, U = ca.MX.sym(f"X{k}", self.nx, N + 1), ca.MX.sym(f"Xc{k}", self.nx, N * self.d), \
                ca.MX.sym(f"U{k}", self.nu, N)
            self._Xc.append(Xc)
            self._U.append(U)
            sX, sXc = b.var(X, lo_x[:, None], hi_x[:, None]), b.var(Xc, lo_x[:, None], hi_x[:, None])
            sU = b.var(U, lo_u[:, None], hi_u[:, None])
            if isinstance(mode, RelaxedClutches):
                rel = _relaxed_flow(s)
                Cv = ca.MX.sym(f"C{k}", s.n, N)
                layouts.append(StageLayout(N=N, h=sh, X=sX, Xc=sXc, U=sU, C=b.var(Cv, 0.0, 1.0)))
                defects, x_end, q = self._interval_function(mode, u_scale).map(N)(X[:, :N], Xc, U, h, Cv,
                                                                                  *self._flow_inputs())
                b.con(defects, kind="defects", stage=k)
                # reset into each interval's constraint at its start
                resets = rel.g.map(N - 1)(x_end[:, :N - 1], Cv[:, 1:])[0] if N > 1 else ca.MX(self.nx, 0)
                b.con(ca.horzcat(X[:, 1:N] - resets, X[:, N] - x_end[:, N - 1]), kind="continuity", stage=k)
                penalty = penalty + mode.switch_penalty * ca.sumsqr(Cv[:, 1:] - Cv[:, :-1])
                relaxed.append((k, Cv, p_eps[len(relaxed)]))
                jump_in = None if prev_end is None else rel.g(prev_end, Cv[:, 0])[0]
            else:
                layouts.append(StageLayout(N=N, h=sh, X=sX, Xc=sXc, U=sU))
                defects, x_end, q = self._interval_function(mode, u_scale).map(N)(X[:, :N], Xc, U, h,
                                                                                  *self._flow_inputs())
                b.con(defects, kind="defects", stage=k)
                b.con(X[:, 1:] - x_end, kind="continuity", stage=k)
                jump_in = None if prev_end is None else flow_call(s.flow(mode).g, self._p_flow, prev_end)[0]
            effort = effort + ca.sum2(q)
            if jump_in is not None:
                b.con(X[:, 0] - jump_in, kind="jump", stage=k)
            prev_end = X[:, N]
        self.layouts = layouts
        return effort, penalty, prev_end, durations, chains, relaxed

    def _flow_inputs(self) -> list:
        """The flow parameters as the interval functions take them (none for the physical systems)."""
        return [self._p_flow] if self.n_flow else []

    def _interval_function(self, mode: Stage, u_scale) -> ca.Function:
        """One interval: (X0, Xc, U, h[, c][, flow parameters]) -> (defects (nx x d), X_end, effort)."""
        s, nx, nu, d = self.system, self.nx, self.nu, self.d
        X0, Xc, U, h = ca.SX.sym("X0", nx), ca.SX.sym("Xc", nx, d), ca.SX.sym("U", nu), ca.SX.sym("h")
        relaxed = isinstance(mode, RelaxedClutches)
        extra = ([ca.SX.sym("c", s.n)] if relaxed else []) + \
            ([ca.SX.sym("flow", self.n_flow)] if self.n_flow else [])
        f = _relaxed_flow(s).f if relaxed else s.flow(mode).f  # type: ignore[arg-type]
        Z = ca.horzcat(X0, Xc)
        dZ = Z @ ca.DM(self.C)
        defects = ca.horzcat(*[dZ[:, c] - h * f(Xc[:, c], U, *extra) for c in range(d)])
        x_end = Z @ ca.DM(self.D)
        effort = h * ca.sumsqr(U / ca.DM(u_scale))
        return ca.Function("interval", [X0, Xc, U, h, *extra], [defects, x_end, effort])

    def rollout_function(self, k: int, mode: Mode | None, rtol: float, atol: float):
        """Stage k's flow in ``mode`` from a state, the input held, at its nodes and collocation points.

        ``F(x0=x, p=[u; T])["xf"]``: the states at the stage's nodes and collocation points but the first
        (normalised time, the duration T a parameter); with the column indices of the nodes and of the
        collocation points in [x, xf].

        CVODES on the mode's own flow Function (the model the simulator integrates): the scan's many starts cost
        a fraction of the event-driven simulator's (docs/benchmarks.md), and the collocation points are
        integrated to, not interpolated.
        """
        key = (k, mode, rtol, atol)
        if key not in self._rollouts:
            N = self.layouts[k].N
            nodes = np.arange(N + 1) / N
            coll = ((np.arange(N)[:, None] + self.tau[None, :]) / N).ravel()
            grid = np.unique(np.concatenate([nodes, coll]))
            x, u, T = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu), ca.SX.sym("T")
            f = self.system.flow(mode).f
            F = ca.integrator(f"rollout{k}", "cvodes", {"x": x, "p": ca.vertcat(u, T), "ode": T * f(x, u)},
                              0.0, grid[1:].tolist(), {"reltol": rtol, "abstol": atol,
                                                        # a failure raises (the caller falls back), silently
                                                        "show_eval_warnings": False,
                                                        "disable_internal_warnings": True})
            where = np.searchsorted(grid, np.concatenate([nodes, coll]))
            self._rollouts[key] = (F, where[:N + 1], where[N + 1:])
        return self._rollouts[key]

    def unpack(self, w: np.ndarray) -> list[StageValues]:
        """Per stage: duration T, X (nx, N+1), Xc (nx, N d), U (nu, N) and, for relaxed stages, C (n, N)."""
        return [StageValues(T=float(np.sum(w[L.h])), X=w[L.X].reshape((self.nx, L.N + 1), order="F"),
                            Xc=w[L.Xc].reshape((self.nx, L.N * self.d), order="F"),
                            U=w[L.U].reshape((self.nu, L.N), order="F"),
                            C=None if L.C is None else w[L.C].reshape((self.system.n, L.N), order="F"))
                for L in self.layouts]

    def pack(self, stages: list[StageValues]) -> np.ndarray:
        """The decision vector of per-stage values (``unpack``'s layout); C defaults to 0.5."""
        w = np.zeros(self.nw)
        for L, st in zip(self.layouts, stages, strict=True):
            w[L.h] = st.T / L.N
            w[L.X] = np.asarray(st.X).ravel(order="F")
            w[L.Xc] = np.asarray(st.Xc).ravel(order="F")
            w[L.U] = np.asarray(st.U).ravel(order="F")
            if L.C is not None:
                w[L.C] = np.asarray(np.full((self.system.n, L.N), 0.5) if st.C is None else st.C).ravel(order="F")
            if L.S is not None:  # the tightest slacks of the guess: its positive motor power
                Uc = np.repeat(np.asarray(st.U, float), self.d, axis=1)
                P = np.asarray(self.system.motor_power.map(L.N * self.d)(np.asarray(st.Xc, float), Uc))
                w[L.S] = np.maximum(P, 0.0).ravel(order="F")
        return w


_FAST: weakref.WeakKeyDictionary[Transcription, tuple] = weakref.WeakKeyDictionary()  # Transcription._fast


def _relaxed_flow(system: System):
    """The system's flow with relaxed clutches (``BsaSystem.relaxed``), or ValueError."""
    rel = getattr(system, "relaxed", None)
    if rel is None:
        raise ValueError(f"RelaxedClutches: the {system.kind} system has no clutches to relax")
    return rel


def clear_cache() -> None:
    """Forget everything built so far (``bistiff.clear_caches``)."""
    clear_system_caches("transcriptions")


def transcription_for(system: System, modes: tuple[Stage, ...], method: Collocation, objective: Objective,
                      min_duration: float, limit_kinds: tuple[str, ...] = ()) -> Transcription:
    """Build once, reuse: keyed by the system object and everything that changes the NLP's structure.

    ``limit_kinds``: which limits are constrained (their values are bounds, set per solve).
    """
    per_system = system.cache("transcriptions")
    key = (modes, method, type(objective), min_duration, tuple(limit_kinds))
    if key not in per_system:
        per_system[key] = Transcription(system, modes, method, objective, min_duration, tuple(limit_kinds))
    return per_system[key]
