"""The design studies of ``bistiff design``: Pareto fronts and the actuator map, as picklable cases.

Each study is a ``DesignCase`` (plain data: the experiment as written, what to run), solved by
``run_case`` in a worker process or on a Dask cluster and stored as one JSON row, so a rerun resumes:

- ``optimum``: ``co_optimise`` (several starts, refined on the real grid, replayed).
- ``pareto``: an epsilon-constraint front, the co-design maximised under a bound on one measure (the peak
  clutch torque, the peak spring energy or the largest stiffness), swept from the loosest bound to the
  tightest, each point warm-started from the one before (a failed warm start is solved cold).
- ``map``: one actuator's best values over the horizons for both tasks (maximum speed; minimum effort at
  the target speed, solved only where the maximum speed reaches it), each horizon the best of the chain of
  warm starts up the horizons and the chain back down; ``bound_by_shorter`` then bounds each by the best
  shorter horizon with rest first (resting at the start costs nothing and keeps the final speed:
  ``OcpResult.rest_first``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from bistiff.design.core import co_optimise, design_of, replay_speed, with_design
from bistiff.design.table import design_study, designed_system
from bistiff.engine.cases import Case, guarded, worker_cache
from bistiff.errors import ConfigError
from bistiff.experiments.experiment import Experiment
from bistiff.hybrid.modes import Mode, all_modes
from bistiff.ocp.objectives import MaxTcpSpeed, MinEffort
from bistiff.ocp.problem import Collocation, Limits, OcpProblem
from bistiff.ocp.result import OcpResult
from bistiff.ocp.solve import solve
from bistiff.params import BsaParams, DesignSpace, RigidParams, SeaParams, VsaParams

__all__ = ["DesignCase", "run_case", "ACTUATOR_SERIES", "TASKS", "FRONTS", "front_bounds", "map_experiment",
           "MAP_SEQUENCES", "bound_by_shorter"]

ACTUATOR_SERIES = ("bsa_paper", "bsa_discovered", "sea_fixed", "sea_designed", "vsa", "rigid")
TASKS = ("max_speed", "min_effort")
FRONTS = ("clutch_torque", "spring_energy", "stiffness")
PAPER_SEQUENCE = ("SEA-DEC", "DEC-SEA")
MAP_SEQUENCES = 2  # "bsa_discovered": the best sequence of at most this many stages, per horizon and task
# the coarse grid ranks the sequences only roughly: at t_f = 0.7 s its first (SEA-DEC -> SEA-SEA, 6.4795 m/s on
# the real grid) was beaten by its second (SEA-SEA, 6.5169): the best MAP_REFINE are refined, the best of them kept
MAP_REFINE = 3


@dataclass(frozen=True)
class DesignCase(Case):
    """One study: ``kind`` (optimum, pareto, map) and its arguments, on the experiment's data."""

    experiment: dict  # ``Experiment.source`` (paths resolved)
    kind: str
    args: tuple = ()

    def label(self) -> dict:
        """The study's kind and arguments."""
        return {"kind": self.kind, "args": list(self.args)}


def _experiment(data: dict) -> Experiment:
    from bistiff.experiments.config import parse

    return worker_cache("design.experiment", data, lambda: parse(data))


def run_case(case: DesignCase) -> dict:
    """Solve one case; a plain-data row (a solver failure is a status, never an exception)."""
    studies: dict[str, Callable[..., dict]] = {"optimum": _optimum, "pareto": _pareto, "map": _map}
    return guarded(case, lambda row: row.update(studies[case.kind](_experiment(case.experiment), *case.args)))


def _optimum(exp: Experiment) -> dict:
    opt = co_optimise(exp)
    r = opt.result
    return {"status": r.status, "success": r.success, **opt.summary(), "controls": r.control_rows(),
            "x0": r.x0.tolist(), "peaks": r.peaks}


# --- Pareto fronts -----------------------------------------------------------------------------------------

def front_bounds(exp: Experiment, front: str, optimum: dict, points: int) -> list[float]:
    """The bounds swept on a front, loosest first.

    clutch_torque: from twice the experiment's clutch limit (or the optimum's peak) down to a sixth of it;
    spring_energy: from the optimum's peak spring energy down to a tenth; stiffness: the largest K_i from
    the design's upper bound down to its lower.
    """
    if front == "clutch_torque":
        lim = exp.limits
        ref = max(lim.per_joint(k, exp.chain.n).max() for k in ("brake_torque", "coupling_torque")) \
            if lim is not None and lim.brake_torque is not None else max(
                max(optimum["peaks"]["brake_torque"]), max(optimum["peaks"]["coupling_torque"]))
        return [float(x) for x in np.geomspace(2 * ref, ref / 6, points)]
    if front == "spring_energy":
        ref = max(optimum["peaks"]["spring_energy"])
        return [float(x) for x in np.geomspace(ref, ref / 10, points)]
    if front == "stiffness":
        lo, hi = design_study(exp).space.stiffness or (np.nan, np.nan)
        return [float(x) for x in np.geomspace(hi, lo, points)]
    raise ValueError(f"front {front!r}: must be one of {', '.join(FRONTS)}")


def _front_problem(exp: Experiment, front: str, eps: float) -> OcpProblem:
    system = designed_system(exp)
    limits = exp.limits or Limits()
    if front == "clutch_torque":
        return exp.problem(system, limits=replace(limits, brake_torque=eps, coupling_torque=eps))
    if front == "spring_energy":
        return exp.problem(system, limits=replace(limits, spring_energy=eps))
    names = [f"lnK{i + 1}" for i in range(system.n)]
    return exp.problem(system, state_bounds={**(exp.state_bounds or {}),
                                             **{n: (-np.inf, float(np.log(eps))) for n in names}})


def _warm_or_cold(problem: OcpProblem, method: Collocation, exp: Experiment, prev: OcpResult | None,
                  design: dict) -> tuple[str, OcpResult]:
    """From the neighbour's solution; if that fails (or there is none), cold from ``design``."""
    if prev is not None:
        r = solve(problem, method, exp.ipopt, initial_guess=prev, throw=False)
        if r.success:
            return "warm", r
    return "cold", solve(with_design(problem, design), method, exp.ipopt, throw=False)


def _pareto(exp: Experiment, front: str, bounds: list[float], start: dict) -> dict:
    system = designed_system(exp)
    prev, design, points = None, start, []
    for eps in bounds:
        how, r = _warm_or_cold(_front_problem(exp, front, eps), exp.method, exp, prev, design)
        d = design_of(system, r)
        points.append({"front": front, "bound": eps, **d, "v_tcp": r.v_tcp, "ipopt_status": r.status,
                       "reported_step": r.reported_step,
                       "start": how, "peak": _peak(r, front, d),
                       "replay_v_tcp": replay_speed(exp, r) if r.success else None})
        if r.success:
            prev, design = r, d
    return {"status": "done", "success": any(p["ipopt_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
                                             for p in points), "points": points}


def _peak(r: OcpResult, front: str, design: dict) -> float:
    """The measure a front bounds, at a solution (the largest over joints)."""
    if front == "stiffness":
        return max(design["stiffness"])
    if front == "clutch_torque":
        return max(max(r.peaks["brake_torque"]), max(r.peaks["coupling_torque"]))
    return max(r.peaks["spring_energy"])


# --- the actuator map --------------------------------------------------------------------------------------

def map_experiment(exp: Experiment, actuator: str) -> Experiment:
    """The experiment of one series of the actuator map: the same robot, motor limit, horizon and grid.

    The BSAs keep the experiment's actuator and clutch limits; the SEA takes its stiffness (``sea_designed``:
    within the [design] table's bounds), the VSA the paper's (K in [0, 100] Nm/rad, 650 Nm/(rad s)); the
    single-stage actuators are solved on as many intervals as all the BSA's stages together.
    """
    a = exp.actuator
    if not isinstance(a, BsaParams):
        raise ConfigError("bistiff design compares actuators against a bsa: the experiment's actuator must be one")
    if actuator in ("bsa_paper", "bsa_discovered"):
        return replace(exp, modes=tuple(Mode.parse(m, exp.chain.n) for m in PAPER_SEQUENCE)
                       if exp.chain.n == 2 else exp.modes)
    vmax = a.motor_velocity_max
    lim = exp.limits or Limits()
    cap = [lim.per_joint(k, exp.chain.n) for k in ("brake_torque", "coupling_torque") if getattr(lim, k) is not None]
    # what reaches the link is bounded alike: the BSA's through its clutches, the SEA's and VSA's springs
    spring = None if not cap or actuator == "rigid" else tuple(float(x) for x in np.max(cap, axis=0))
    limits = Limits(link_speed=lim.link_speed, spring_torque=spring)
    single = replace(exp, modes=None, durations=None, limits=limits if limits.kinds else None,
                     method=replace(exp.method, intervals=sum(exp.intervals())))
    study = design_study(exp)  # the map's settings hold for every series; the space only for the designed SEA
    if actuator == "sea_fixed":
        sub = replace(single, actuator=SeaParams(stiffness=a.stiffness, motor_velocity_max=vmax))
    elif actuator == "sea_designed":
        sub = replace(single, actuator=SeaParams(stiffness=a.stiffness, motor_velocity_max=vmax))
        study = replace(study, space=DesignSpace(stiffness=study.space.stiffness))  # the stiffness alone
    elif actuator == "vsa":
        sub = replace(single, actuator=VsaParams(motor_velocity_max=vmax))
    elif actuator == "rigid":
        sub = replace(single, actuator=RigidParams(motor_velocity_max=vmax))
    else:
        raise ValueError(f"actuator {actuator!r}: must be one of {', '.join(ACTUATOR_SERIES)}")
    sub.memo("design_study", lambda: study)
    return sub


def _objective(exp: Experiment, task: str):
    return MaxTcpSpeed() if task == "max_speed" else MinEffort(target_speed=design_study(exp).target_speed)


def _value(task: str, r: OcpResult) -> float:
    return r.v_tcp if task == "max_speed" else r.effort


def _sequences(n: int) -> list[tuple[Mode, ...]]:
    modes = all_modes(n)
    out: list[tuple[Mode, ...]] = [(m,) for m in modes]
    if MAP_SEQUENCES >= 2:
        out += [(m, p) for m in modes for p in modes if m != p]
    return out


def _series_problem(exp: Experiment, actuator: str, t_f: float, task: str) -> OcpProblem:
    system = designed_system(exp) if actuator == "sea_designed" else exp.system()
    return exp.problem(system, t_f=t_f, objective=_objective(exp, task))


def _solve_series(exp: Experiment, actuator: str, t_f: float, prev: dict[str, OcpResult | None]) -> dict:
    """One horizon of one series, both tasks, on the way up the horizons.

    Maximum speed: fresh (the rollout guess and, for the BSA, the scan) and warm from the shorter horizon;
    the better. Minimum effort only if that speed reaches the target (else nothing can: ``None``), from
    the shorter horizon's minimum-effort motion and from this horizon's fastest one (which reaches the
    target); fresh only if both fail. (A fresh solve of every cell alone was tried: it moved three cells
    down.) ``_both_ways`` then walks back down from the longest horizon.
    """
    fastest = _series_problem(exp, actuator, t_f, "max_speed")
    tried = [solve(fastest, exp.method, exp.ipopt, throw=False)]
    if prev["max_speed"] is not None:
        tried.append(solve(fastest, exp.method, exp.ipopt, initial_guess=prev["max_speed"], throw=False))
    fast = _better(tried)
    out: dict[str, OcpResult | None] = {"max_speed": fast, "min_effort": None}
    if not (fast.success and fast.v_tcp >= design_study(exp).target_speed):
        return out
    cheapest = _series_problem(exp, actuator, t_f, "min_effort")
    starts = [r for r in (prev["min_effort"], fast) if r is not None]
    tried = [solve(cheapest, exp.method, exp.ipopt, initial_guess=r, throw=False) for r in starts]
    if not any(r.success for r in tried):
        tried.append(solve(cheapest, exp.method, exp.ipopt, throw=False))
    out["min_effort"] = _better(tried)
    return out


def _both_ways(exp: Experiment, actuator: str, horizons: list[float]) -> dict[float, dict]:
    """Every horizon's cells, the best of the chain up the horizons and the chain back down.

    Up (``_solve_series``): each horizon fresh and warm from the shorter one. Down: each cell warm from the
    longer horizon's (best) motion, the better kept. A cell is thus the best of both chains, whatever order
    the horizons were given in (the paper sequence at 1.0 s was 5.048 m/s in one run and 5.114 in one with
    other horizons before it).
    """
    def chain(prev: dict, cell: dict) -> dict:
        return {k: r if r is not None and r.success else prev[k] for k, r in cell.items()}

    hs = sorted(horizons)
    cells: dict[float, dict] = {}
    prev: dict[str, OcpResult | None] = dict.fromkeys(TASKS)
    for t_f in hs:
        cells[t_f] = _solve_series(exp, actuator, t_f, prev)
        prev = chain(prev, cells[t_f])
    prev = dict.fromkeys(TASKS)
    for t_f in reversed(hs):
        for k, r in cells[t_f].items():
            if r is not None and prev[k] is not None:  # None: the target is out of reach at this horizon
                warm = solve(_series_problem(exp, actuator, t_f, k), exp.method, exp.ipopt, initial_guess=prev[k],
                             throw=False)
                cells[t_f][k] = _better([r, warm])
        prev = chain(prev, cells[t_f])
    return cells


def _better(tried: list[OcpResult]) -> OcpResult:
    ok = [r for r in tried if r.success]
    return min(ok or tried, key=lambda r: r.objective)


def _discovered(exp: Experiment, t_f: float) -> dict[str, OcpResult | None]:
    """Per task, the best BSA motion over every sequence of up to ``MAP_SEQUENCES`` stages at one horizon.

    Each sequence's maximum speed on a coarse grid (half the intervals of the shortest stage); the best
    ``MAP_REFINE`` refined on the real grid, the best refined one kept.
    The minimum effort is solved only for the sequences whose maximum speed reaches the target (the others
    are infeasible: nothing to solve), each warm-started from its maximum-speed motion, the best refined.
    """
    system, method = exp.system(), exp.method
    coarse = replace(method, intervals=max(4, min(exp.intervals()) // 2))
    target = design_study(exp).target_speed
    fast = {}
    for seq in _sequences(system.n):
        fast[seq] = solve(exp.problem(system, modes=seq, t_f=t_f, objective=MaxTcpSpeed()), coarse, exp.ipopt,
                          throw=False)
    out: dict[str, OcpResult | None] = {}
    for task in TASKS:
        cands = {}
        for seq, r in fast.items():
            if not r.success:
                continue
            if task == "max_speed":
                cands[seq] = r
            elif r.v_tcp >= target:
                pr = exp.problem(system, modes=seq, t_f=t_f, objective=_objective(exp, task))
                cands[seq] = solve(pr, coarse, exp.ipopt, initial_guess=r, throw=False)
        ok = {seq: r for seq, r in cands.items() if r.success}
        if not ok:  # no sequence reaches the target (or, for the speed, none converged)
            out[task] = None if task == "min_effort" else _better(list(fast.values()))
            continue
        intervals = exp.intervals()
        refined = []
        for seq, coarse_r in sorted(ok.items(), key=lambda kv: kv[1].objective)[:MAP_REFINE]:
            grid = intervals if len(seq) == len(intervals) else (sum(intervals) // len(seq),) * len(seq)
            pr = exp.problem(system, modes=seq, t_f=t_f, objective=_objective(exp, task))
            refined.append(solve(pr, replace(method, intervals=grid), exp.ipopt, initial_guess=coarse_r, throw=False))
        out[task] = _better(refined) if any(r.success for r in refined) else _better(list(ok.values()))
    return out


def _unreachable(exp: Experiment, fastest: OcpResult) -> str:
    return (f"not solved: unreachable (the maximum speed at this horizon is {fastest.v_tcp:.4g} m/s < "
            f"{design_study(exp).target_speed:g} m/s)" if fastest.success else
            f"not solved: the maximum-speed problem failed ({fastest.status})")


def _map(exp: Experiment, actuator: str, horizons: tuple[float, ...] | None = None) -> dict:
    """A series of the map over ``horizons`` (default the [design] table's), both tasks.

    Each horizon the best of the chains up and down the horizons (``_both_ways``; ``bsa_discovered`` searches
    the sequences anew at each).
    """
    # one series experiment (its system, and so its built NLP solvers) per worker and series: the horizons are
    # NLP parameters, so the cases of one series (bsa_discovered has one per horizon) share every solver
    sub = exp.memo(f"map_experiment.{actuator}", lambda: map_experiment(exp, actuator))
    hs = sorted(design_study(exp).horizons if horizons is None else horizons)
    cells = ({t_f: _discovered(sub, t_f) for t_f in hs} if actuator == "bsa_discovered"
             else _both_ways(sub, actuator, hs))
    points = []
    for t_f in hs:
        solved = cells[t_f]
        for k in TASKS:
            r = solved[k]
            if r is None:  # the target is out of reach: nothing to solve
                points.append({"actuator": actuator, "task": k, "t_f": t_f, "value": None,
                               "ipopt_status": _unreachable(exp, solved["max_speed"]),  # type: ignore[arg-type]
                               "start": "none"})
                continue
            points.append({"actuator": actuator, "task": k, "t_f": t_f, "value": _value(k, r) if r.success else None,
                           "ipopt_status": r.status, "reported_step": r.reported_step, "v_tcp": r.v_tcp,
                           "effort": r.effort, "start": "solved",
                           "mode_sequence": [m.name if m else "" for m in r.mode_sequence],
                           **({"design": designed_system(sub).design_values(r.x0)}
                              if actuator == "sea_designed" and r.success else {})})
    return {"status": "done", "success": True, "points": points}


def bound_by_shorter(points: list[dict]) -> list[dict]:
    """Each series' value at least its best at a shorter horizon (rest first: ``OcpResult.rest_first``).

    Resting at the start (at rest, springs relaxed, zero input) costs nothing and keeps the motion, so the
    best speed cannot fall and the least effort cannot rise with t_f; a point beaten by a shorter horizon
    takes that value, with ``start`` saying so.
    """
    out: list[dict] = []
    best: dict[tuple[str, str], dict] = {}
    for p in sorted(points, key=lambda p: (p["actuator"], p["task"], p["t_f"])):
        key = (p["actuator"], p["task"])
        b_ = best.get(key)
        better = (lambda a, c: a > c) if p["task"] == "max_speed" else (lambda a, c: a < c)
        if b_ is not None and (p["value"] is None or better(b_["value"], p["value"])):
            p = {**b_, "t_f": p["t_f"], "start": f"rest then t_f = {b_['t_f']:g} s"}
        elif p["value"] is not None:
            best[key] = p
        out.append(p)
    return out
