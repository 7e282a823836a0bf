"""Warm re-solves: a problem solved again from a neighbouring solution's primal and dual values.

A model-predictive step (the same mode sequence from a state further along the plan, on the horizon that
remains) and a sweep's next point (another t_f) are neighbours of a solved problem. ``resolve`` solves such a
problem in one Ipopt call with the free durations, started from the neighbour's primal solution (shifted by
the time that has ``elapsed``, mapped by normalised stage time) and, on the same grid, from its multipliers,
with Ipopt's warm-start options and a small initial barrier parameter (``WARM_MU``). There is no scan: the
neighbour decides the basin. ``max_iter`` bounds the effort of the call (an MPC step's budget); a capped call
reports ``User_Requested_Stop`` with ``iteration_cap`` in the history, its iterate usable but not converged.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal, get_args

import numpy as np

from bistiff.errors import expect
from bistiff.nlp.attempt import ACCEPTABLE, Attempt
from bistiff.nlp.sqp import CAPPED, REAL_TIME, SqpOptions, solve_sqp
from bistiff.ocp.attempt import bounds, record, result, row_bounds, run, transcription
from bistiff.ocp.layout import StageValues
from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem
from bistiff.ocp.result import OcpResult
from bistiff.ocp.transcription import Transcription

__all__ = ["resolve", "from_neighbour", "shifted_guess", "warm_options",
           "carried_multipliers", "WARM_MU", "WARM_START", "Solver", "SOLVERS", "SQP_SOLVERS"]

Solver = Literal["ipopt", "sqp", "rti"]  # resolve's solvers
SOLVERS: tuple[Solver, ...] = get_args(Solver)
SQP_SOLVERS: tuple[Solver, ...] = ("sqp", "rti")  # those that step with bistiff.nlp.sqp

WARM_MU = 1e-6  # Ipopt's initial barrier parameter from a neighbouring primal-dual solution
WARM_START = {"warm_start_init_point": "yes", "warm_start_bound_push": 1e-9, "warm_start_mult_bound_push": 1e-9}


def warm_options(options: IpoptOptions) -> IpoptOptions:
    """``options`` with Ipopt's warm start from given multipliers (one more solver per transcription)."""
    return replace(options, mu_init=WARM_MU, extra={**options.extra, **WARM_START})


def shifted_guess(tr: Transcription, problem: OcpProblem, previous: OcpResult, elapsed: float) -> np.ndarray:
    """The decision vector of ``previous`` from ``elapsed`` seconds on, on ``tr``'s grid.

    The stages that end before ``elapsed`` are dropped (``problem.modes`` are the ones that remain); the first
    remaining stage starts at ``elapsed``; each stage is mapped onto its intervals by normalised time, the
    states from the collocation polynomials (exactly: at ``elapsed`` = 0 on the same grid it is ``previous``
    itself), the inputs piecewise constant (each new interval takes the input at its midpoint).
    """
    stages = [st for st in previous.stages if st.t_start + st.duration > elapsed + 1e-12]
    if len(stages) != len(tr.layouts):
        raise ValueError(f"previous: {len(stages)} stages remain after {elapsed:g} s; the problem has "
                         f"{len(tr.layouts)}")
    out = []
    for k, (L, src) in enumerate(zip(tr.layouts, stages, strict=True)):
        s0 = max(0.0, (elapsed - src.t_start) / src.duration) if k == 0 else 0.0
        X = src.at_normalised(s0 + (1 - s0) * np.arange(L.N + 1) / L.N)
        Xc = src.at_normalised(s0 + (1 - s0) * ((np.arange(L.N)[:, None] + tr.tau[None, :]) / L.N).ravel())
        mid = s0 + (1 - s0) * (np.arange(L.N) + 0.5) / L.N
        j = np.minimum((mid * src.N).astype(int), src.N - 1)
        out.append(StageValues(T=(1 - s0) * src.duration, X=X, Xc=Xc, U=src.U[:, j]))
    return tr.pack(out)


def carried_multipliers(old: Transcription, new: Transcription, dropped: int, multipliers: tuple) -> tuple:
    """``old``'s multipliers (lam_x, lam_g) on ``new``'s NLP, whose stages are ``old``'s from ``dropped`` on.

    What an MPC's plan carries across a switch: stage k of ``new`` is stage k + ``dropped`` of ``old`` on the same
    grid, each of its rows and variables takes the multiplier of the same row (by kind and place: defects,
    continuity, limits, ...) and variable there, the global rows (the horizon, the objective's) theirs. The
    first remaining stage's initial state, pinned by bounds in ``new``, takes the multiplier of the jump row into
    it in ``old``: the same term of the Lagrangian (lam' x). ValueError when the stages or grids differ.
    """
    lam_x, lam_g = (np.asarray(v, float).ravel() for v in multipliers)
    if lam_x.size != old.nw or lam_g.size != old.lbg.size:
        raise ValueError(f"multipliers: {lam_x.size} / {lam_g.size} values for old's {old.nw} variables and "
                         f"{old.lbg.size} rows")
    tail = old.layouts[dropped:]
    if not 0 < dropped < len(old.layouts) or new.modes != old.modes[dropped:] or \
            [L.N for L in new.layouts] != [L.N for L in tail]:
        raise ValueError(f"new: not old's stages from {dropped} on, on the same grid")
    x, g = np.zeros(new.nw), np.zeros(new.lbg.size)
    for Ln, Lo in zip(new.layouts, tail, strict=True):
        for name in ("h", "X", "Xc", "U", "C"):
            a, b = getattr(Ln, name), getattr(Lo, name)
            if a is not None:
                x[a] = lam_x[b]
    rows: dict[tuple, list[tuple[int, int]]] = {}
    for stage, kind, start, size in old.row_tags:
        rows.setdefault((stage, kind), []).append((start, size))
    seen: dict[tuple, int] = {}
    for stage, kind, start, size in new.row_tags:
        key = (None if stage is None else stage + dropped, kind)
        i = seen[key] = seen.get(key, -1) + 1
        o, n = rows[key][i]
        if n != size:
            raise ValueError(f"new: its {kind} rows of stage {stage} are not old's ({size} rows, old {n})")
        g[start:start + size] = lam_g[o:o + n]
    (o, n), = rows[(dropped, "jump")]
    x[new.layouts[0].X.start:new.layouts[0].X.start + n] = lam_g[o:o + n]
    return x, g


def resolve(problem: OcpProblem, previous: OcpResult, method: Collocation | None = None,
            options: IpoptOptions | None = None, *, elapsed: float = 0.0, max_iter: int | None = None,
            throw: bool = False, solver: Solver = "ipopt", sqp: SqpOptions | None = None) -> OcpResult:
    """Solve ``problem`` warm from ``previous`` (module docstring).

    ``elapsed``: how far along ``previous`` the problem starts (its x0 is the state there, its t_f what remains).

    The multipliers are used when ``previous`` is a solution of the same NLP (the same stages and grid, which
    an MPC step keeps); otherwise the primal start alone. ``throw``: raise ``SolveFailed`` when Ipopt fails.

    ``solver``: ``"ipopt"`` (one warm Ipopt call) or ``"sqp"`` (``bistiff.nlp.sqp``: exact-Hessian SQP steps on
    a KKT pattern factorised once per transcription, with ``sqp``'s options; ``max_iter`` caps its steps), which
    needs the multipliers (without them the call is Ipopt's), and where it fails (not where its step cap stops
    it: the caller's budget) a warm Ipopt call follows from the same start (both in ``history``; the result is
    Ipopt's). ``"rti"``: a real-time iteration, one SQP step whatever ``max_iter``, its iterate the result
    (status ``Real_Time_Iteration``, not a success: not converged); Ipopt's call where the step fails. SQP meets
    the bounds exactly where Ipopt relaxes them by its ``bound_relax_factor`` (1e-8), so their optima differ at
    that level.
    """
    from bistiff.ocp.result import SolveFailed

    expect("problem", problem, OcpProblem, "an OcpProblem")
    expect("previous", previous, OcpResult, "an OcpResult (the neighbouring solution)")
    if solver not in SOLVERS:
        raise ValueError(f"solver = {solver!r}: must be one of {', '.join(SOLVERS)}")
    method = Collocation() if method is None else method
    options = IpoptOptions() if options is None else options
    if not 0.0 <= elapsed < previous.t_f:
        raise ValueError(f"elapsed = {elapsed:g} s: must be in [0, {previous.t_f:g}) s, the previous horizon")
    tr = transcription(problem, method)
    w0 = shifted_guess(tr, problem, previous, elapsed)
    same = previous.multipliers is not None and previous.multipliers[0].size == tr.nw and \
        previous.multipliers[1].size == tr.lbg.size and len(previous.stages) == len(tr.layouts)
    history: list[dict] = []
    durations = None if problem.free_durations else problem.durations
    r: Attempt | None = None
    if solver in SQP_SOLVERS and same and previous.multipliers is not None:
        # without the neighbour's multipliers Ipopt's call: an SQP from zero multipliers failed after an MPC's
        # switch in its study (its active sets did not settle, or had the wrong inertia) and cost more than Ipopt's
        # call alone; the MPC carries its plan's multipliers across the switch instead (carried_multipliers)
        r = record(history, "warm re-solve", _sqp(tr, problem, w0, durations, previous.multipliers, solver, sqp,
                                                  max_iter), dual_start=True, elapsed=elapsed, solver=solver)
    # Ipopt's call; after an SQP that failed (not one its cap stopped: the caller's budget), from the same start
    if r is None or r.status not in (*ACCEPTABLE, REAL_TIME, CAPPED):
        r = record(history, "warm re-solve",
                   run(tr, warm_options(options) if same else options, problem, w0, durations=durations,
                       multipliers=previous.multipliers if same else None, cap=max_iter, step="warm re-solve"),
                   dual_start=same, elapsed=elapsed)
    res = result(tr, problem, replace(r, step="free durations" if problem.free_durations else "fixed durations"),
                 history)
    if not res.success and throw:
        raise SolveFailed(res, hint="solve it cold (bistiff.ocp.solve)")
    return res


def _sqp(tr: Transcription, problem: OcpProblem, w0: np.ndarray, durations, multipliers: tuple, solver: str,
         sqp: SqpOptions | None, max_iter: int | None) -> Attempt:
    """``bistiff.nlp.sqp``'s steps on ``tr`` from (w0, multipliers), as an Attempt (``resolve``'s "sqp" / "rti")."""
    lbw, ubw = bounds(tr, problem, durations)
    p = tr.parameters(problem.t_f, problem.objective, flow=problem.system.flow_parameters())
    opts = sqp or SqpOptions()
    opts = replace(opts, max_iter=1, real_time=True) if solver == "rti" else \
        opts if max_iter is None else replace(opts, max_iter=max_iter)
    return solve_sqp(tr, w0, p, (lbw, ubw, *row_bounds(tr, problem, free_horizon=durations is None)), multipliers,
                     opts)


def from_neighbour(problem: OcpProblem, neighbour: OcpResult, method: Collocation | None = None,
                   options: IpoptOptions | None = None) -> OcpResult:
    """A sweep's next point from its solved neighbour (another t_f, bound or design; the same objective).

    ``resolve`` (one Ipopt call, primal and dual) when the neighbour is a solution of this problem's stages with
    its multipliers; else ``solve`` from it as the initial guess (e.g. a motion padded with rest, which has a
    stage more). Never raises on Ipopt's failure: the result carries its status.
    """
    from bistiff.ocp.solve import solve

    if neighbour.multipliers is not None and len(neighbour.stages) == problem.n_stages:
        return resolve(problem, neighbour, method, options)
    return solve(problem, method, options, initial_guess=neighbour, throw=False)
