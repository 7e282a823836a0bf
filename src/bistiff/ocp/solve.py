"""solve(problem, method, options): rollout-based initial guess, an outer switching-time scan, Ipopt.

Strategy "auto" for a multi-stage problem with free durations (docs/ocp.md has the evidence):

1. scan: on a coarse grid (a quarter of the intervals), solve with the stage durations pinned at each
   candidate of ``scan_candidates`` (switching times at t_f/10, 2 t_f/10, ...), each from a rollout
   guess; keep the best. The free-duration problem has several local optima in the switching time
   (Sim. 1: 2.33 m/s at T_p = 0.106 s beside 3.13 m/s at 0.157 s); a local solver cannot choose between
   them, a scan can.
2. fixed: on the real grid, durations pinned at the best candidate, from its rollout guess.
3. free: the same NLP with the durations released within a trust region of +-25 % around step 2's,
   started from its solution, re-centred (and doubled, up to +-100 %) while a duration ends on the
   region's edge.

With ``initial_guess`` (a neighbouring solution, e.g. another t_f) the scan is skipped and its durations,
scaled to t_f, are used in step 2.

Without ``initial_guess``, the kinds of ``DOWN_FROM`` (the VSA) are also solved from the optimum of a longer
horizon, warm-started down, and the better kept (its ``history`` starts with a ``starts`` row naming each
start): Simulation 1's VSA from the rollout ends at 3.1195 m/s, from the 0.3 s optimum at 3.7149 m/s, whose
controls an independent model replays to 3.71491061 within its bounds. A longer horizon can rest first, so its
optimum is a start no worse than the rollout's (docs/ocp.md); the BSA lands in the same optimum from either
(measured), so it keeps its one start.
"""

from __future__ import annotations

from collections.abc import Callable

from bistiff.errors import expect
from bistiff.ocp.attempt import record, result, run, transcription
from bistiff.ocp.guesses import resample_guess, rollout_guess
from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem
from bistiff.ocp.progress import PROGRESS
from bistiff.ocp.result import OcpResult, SolveFailed
from bistiff.ocp.scan import scan_candidates, scan_durations
from bistiff.ocp.windows import free_in_windows

# the strategy's steps live in their own modules: attempt (one Ipopt call), guesses, scan, windows
__all__ = ["solve", "rollout_guess", "scan_candidates", "DOWN_FROM", "best_start", "solve_starts"]

DOWN_FROM = {"vsa": 1.5}  # actuator kind -> how much longer the horizon the second start comes down from


def solve(problem: OcpProblem, method: Collocation | None = None, options: IpoptOptions | None = None, *,
          initial_guess: OcpResult | None = None, strategy: str = "auto", throw: bool = True,
          progress: Callable[[int, float, float], None] | None = None) -> OcpResult:
    """Solve ``problem`` by multi-stage direct collocation with Ipopt.

    strategy
        "auto" (default): scan, fixed, free (module docstring). "direct": one Ipopt call from the rollout
        guess at equal stage durations (or from ``initial_guess``).
    throw
        raise SolveFailed (carrying the best iterate) when Ipopt fails; else return it with its status.
    progress
        called after every Ipopt iteration of every strategy step as ``progress(iteration, objective,
        seconds)`` (the iteration counts within the current Ipopt call).
    """
    expect("problem", problem, OcpProblem, "an OcpProblem")
    expect("method", method, (Collocation, type(None)), "a Collocation or None")
    expect("options", options, (IpoptOptions, type(None)), "an IpoptOptions or None")
    expect("initial_guess", initial_guess, (OcpResult, type(None)), "an OcpResult (a neighbouring solution) or None")
    token = PROGRESS.set(progress)
    try:
        factor = DOWN_FROM.get(str(problem.system.kind))
        if factor is None or initial_guess is not None or strategy != "auto":
            return _solve(problem, method, options, initial_guess=initial_guess, strategy=strategy, throw=throw)
        best, _ = solve_starts(problem, method, options, factor)
    finally:
        PROGRESS.reset(token)
    if not best.success and throw:
        raise SolveFailed(best, hint="try more intervals, a better initial guess (initial_guess=...) or fixed "
                                     "durations")
    return best


def solve_starts(problem: OcpProblem, method: Collocation | None, options: IpoptOptions | None,
                 factor: float) -> tuple[OcpResult, list[tuple[str, OcpResult]]]:
    """The rollout's optimum and the one warm-started down from a ``factor`` times longer horizon.

    The better (its history starting with the ``starts`` row) and both, named (what ``solve`` does for the
    kinds of ``DOWN_FROM``).
    """
    from dataclasses import replace

    rollout = _solve(problem, method, options, initial_guess=None, strategy="auto", throw=False)
    longer = _solve(problem.with_(t_f=factor * problem.t_f), method, options, initial_guess=None, strategy="auto",
                    throw=False)
    down = _solve(problem, method, options, initial_guess=longer, strategy="auto", throw=False) \
        if longer.success else longer
    tried = [("rollout", rollout), (f"down from t_f = {factor * problem.t_f:g} s", down)]
    best, starts = best_start(tried)
    best = replace(best, history=({"step": "starts", "status": best.status, "starts": list(starts)}, *best.history))
    return best, tried


def best_start(tried: list[tuple[str, OcpResult]]) -> tuple[OcpResult, tuple[dict, ...]]:
    """The best of named results (the lowest objective of the successful ones, else of all), a record per start.

    Each record: the start's name, Ipopt's status, v_TCP and whether it was chosen.
    """
    name, best = min([t for t in tried if t[1].success] or tried, key=lambda t: t[1].objective)
    return best, tuple({"start": n, "ipopt_status": r.status, "v_tcp": r.v_tcp, "chosen": n == name}
                       for n, r in tried)


def _solve(problem: OcpProblem, method: Collocation | None, options: IpoptOptions | None, *,
           initial_guess: OcpResult | None, strategy: str, throw: bool) -> OcpResult:
    method = Collocation() if method is None else method
    options = IpoptOptions() if options is None else options
    if strategy not in ("auto", "direct"):
        raise ValueError(f"strategy = {strategy!r}: must be 'auto' or 'direct'")
    history: list[dict] = []
    tr = transcription(problem, method)
    if problem.durations is not None:
        d0 = tuple(problem.durations)
    elif initial_guess is not None and len(initial_guess.stages) == problem.n_stages:
        d0 = tuple(d * problem.t_f / initial_guess.t_f for d in initial_guess.durations)
    else:
        d0 = (problem.t_f / problem.n_stages,) * problem.n_stages
    staged = strategy == "auto" and problem.n_stages > 1
    if staged and problem.durations is None and initial_guess is None:
        d0 = scan_durations(problem, method, options, history)
    w0 = rollout_guess(tr, problem, d0) if initial_guess is None else resample_guess(tr, problem, initial_guess, d0)
    if not problem.free_durations or staged:
        r = record(history, "fixed durations", run(tr, options, problem, w0, durations=d0, step="fixed durations"),
                   durations=list(d0))
        if staged and problem.free_durations:
            r = (free_in_windows(tr, options, problem, r, d0, history) if r.ok
                 else record(history, "free durations", run(tr, options, problem, w0, step="free durations")))
    else:
        r = record(history, "free durations", run(tr, options, problem, w0, step="free durations"))
    res = result(tr, problem, r, history)
    if not res.success and throw:
        raise SolveFailed(res, hint="try more intervals, a better initial guess (initial_guess=...) or fixed durations")
    return res
