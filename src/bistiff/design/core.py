"""Co-design: the actuator's parameters chosen with the motion.

The ``[design]`` parameters (per joint K_i, J_s,i of a BSA; K_i of an SEA) are constant states of the
system (``bistiff.actuators.base.DesignParameter``): the same NLP as a motion-only problem, with their
initial values free within the bounds. The problem is not convex in them (Sim. 1 with 30 Nm clutches: the
speed has several local maxima over K), so ``co_optimise`` starts from several designs on a coarse grid
(the geometric centre of the bounds, the actuator's own values, a Sobol set), keeps the best, and refines it
once on the real grid. Every result is replayed in the simulator on a system built with the optimum's
values as plain numbers (``replay_speed``), and ``grid`` solves the motion-only problem on a lattice of
designs, the bound the co-design must beat (tests, docs/design.md).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from bistiff.actuators.base import System
from bistiff.design.table import design_study, designed_system
from bistiff.experiments.experiment import Experiment
from bistiff.ocp.problem import Collocation, OcpProblem
from bistiff.ocp.result import OcpResult
from bistiff.ocp.solve import solve
from bistiff.ocp.tighten import hold_on_replay, replay_peaks
from bistiff.params import DesignSpace
from bistiff.simulate.trajectory import Trajectory

__all__ = ["DesignOptimum", "start_designs", "with_design", "co_optimise", "replay_speed", "grid", "design_of"]


def _bounds(space: DesignSpace, key: str) -> tuple[float, float]:
    v = getattr(space, key)
    if v is None:  # an internal invariant, not bad input
        raise AssertionError("keys come from space.keys")
    return v


def _axes(space: DesignSpace, n: int) -> list[tuple[str, int, float, float]]:
    """The design's coordinates: (key, joint, lo, hi) in the order of the system's design states."""
    return [(k, i, *_bounds(space, k)) for k in space.keys for i in range(n)]


def _values(space: DesignSpace, n: int, z: np.ndarray) -> dict[str, list[float]]:
    """Design values from log coordinates (the design states' order)."""
    out: dict[str, list[float]] = {}
    for (k, _, _, _), zi in zip(_axes(space, n), z, strict=True):
        out.setdefault(k, []).append(float(np.exp(zi)))
    return out


def start_designs(space: DesignSpace, n: int, nominal: dict[str, tuple[float, ...]], count: int = 6) -> list[dict]:
    """Up to ``count`` starting designs: the geometric centre, the actuator's values (clipped), Sobol points.

    The Sobol points (unscrambled, so the same every run) are spread over the box of log values.
    """
    from scipy.stats import qmc

    axes = _axes(space, n)
    lo = np.log([a[2] for a in axes])
    hi = np.log([a[3] for a in axes])
    own = np.log([min(max(nominal[k][i], a), b) for k, i, a, b in axes])
    points = [0.5 * (lo + hi), own]
    if count > 2:
        # the origin (a corner) and the centre (given) are the sequence's first two points: skipped
        u = qmc.Sobol(d=len(axes), scramble=False).random_base2(max(1, int(np.ceil(np.log2(count)))))[2:count]
        points += [lo + (hi - lo) * row for row in u]
    out: list[dict] = []
    for z in points[:count]:
        v = _values(space, n, z)
        if v not in out:
            out.append(v)
    return out


def with_design(problem: OcpProblem, values: dict[str, list[float]]) -> OcpProblem:
    """The problem started from a design (its x0's design states; the optimiser frees them)."""
    system = problem.system
    x0 = problem.rest_or_x0().copy()
    z = [np.log(v) for p in system.design_parameters for v in values[p.key]]
    x0[system.design_slice()] = z
    return problem.with_(x0=x0)


def design_of(system: System, res: OcpResult) -> dict[str, list[float]]:
    """The designed parameters' values of a solution (SI units)."""
    return system.design_values(res.x0)


def _coarse(method: Collocation, n_stages: int) -> Collocation:
    return replace(method, intervals=tuple(max(4, n // 4) for n in method.per_stage(n_stages)))


@dataclass(frozen=True)
class DesignOptimum:
    """A co-design's result: the motion (``result``), its design, its replay and what each start gave."""

    result: OcpResult
    design: dict[str, list[float]]
    replay_v_tcp: float
    starts: list[dict] = field(default_factory=list)  # per start: its design, status, v_tcp, objective
    seconds: float = 0.0
    replay_peaks: dict[str, list[float]] = field(default_factory=dict)  # per measure: the replay's peak per joint
    limit_rounds: tuple[dict, ...] = ()  # re-solves with tightened bounds until the replay held the limits

    @property
    def replay_rel_error(self) -> float:
        """|replayed - optimised| / optimised final TCP speed."""
        return abs(self.replay_v_tcp - self.result.v_tcp) / self.result.v_tcp

    def summary(self) -> dict:
        """The optimum as summary.json has it (without the controls file)."""
        return {**{k: self.design.get(k) for k in ("stiffness", "spring_inertia")},
                "v_tcp": self.result.v_tcp, "ipopt_status": self.result.status,
                "reported_step": self.result.reported_step, "objective": self.result.objective,
                "effort": self.result.effort, "durations": list(self.result.durations),
                "replay_v_tcp": self.replay_v_tcp, "replay_rel_error": self.replay_rel_error,
                "iterations": self.result.iterations, "seconds": self.seconds, "starts": self.starts,
                "replay_peaks": self.replay_peaks, "limit_rounds": list(self.limit_rounds)}


def co_optimise(exp: Experiment, problem: OcpProblem | None = None, *, method: Collocation | None = None,
                starts: int = 6, progress: Callable[[str], None] | None = None) -> DesignOptimum:
    """Co-optimise the motion and the ``[design]`` parameters of ``exp``.

    ``problem``: on the designed system (default ``exp.problem(designed_system(exp))``; pass one to change
    the limits, the horizon, ...). Each of ``starts`` designs is solved on the coarse grid (``solve``'s own
    strategy: the switching-time scan, then free durations); the best is refined once on ``method``'s grid
    (default the experiment's), from the coarse solution. Raises SolveFailed if no start converges.
    """
    t0 = time.perf_counter()
    system = designed_system(exp)
    problem = exp.problem(system) if problem is None else problem
    method = exp.method if method is None else method
    coarse = _coarse(method, problem.n_stages)
    space = design_study(exp).space
    nominal = {k: getattr(exp.actuator, k) for k in space.keys}
    rows, best = [], None
    for k, start in enumerate(start_designs(space, system.n, nominal, starts)):
        r = solve(with_design(problem, start), coarse, exp.ipopt, throw=False)
        rows.append({"start": start, "status": r.status, "v_tcp": r.v_tcp, "objective": r.objective,
                     "design": design_of(system, r)})
        if progress:
            progress(f"design: start {k + 1}: {r.status}, v_tcp = {r.v_tcp:.4f} m/s at {_short(design_of(system, r))}")
        if r.success and (best is None or r.objective < best.objective):
            best = r
    fine = solve(problem, method, exp.ipopt, initial_guess=best, throw=best is None)
    if best is not None and not fine.success:  # the refinement failed: from the best start's design, cold
        fine = solve(with_design(problem, design_of(system, best)), method, exp.ipopt)
    held = hold_on_replay(problem, method, exp.ipopt, fine, progress=progress)  # the limits hold on the replay
    fine = held.result
    design = design_of(system, fine)
    plain, tr = _replay(exp, fine)
    return DesignOptimum(result=fine, design=design, replay_v_tcp=tr.final("v_tcp"), starts=rows,
                         seconds=time.perf_counter() - t0, replay_peaks=replay_peaks(plain, tr),
                         limit_rounds=held.rounds)


def _short(design: dict[str, list[float]]) -> str:
    names = {"stiffness": "K", "spring_inertia": "J_s"}
    return ", ".join(f"{names[k]} = {'/'.join(f'{x:.4g}' for x in v)}" for k, v in design.items())


def replay_speed(exp: Experiment, res: OcpResult) -> float:
    """The final TCP speed of a co-design's controls replayed on the plain system with its design's values.

    The plain system takes the values as numbers (no design states): an independent check of the design
    states' bookkeeping as much as of the collocation.
    """
    return _replay(exp, res)[1].final("v_tcp")


def _replay(exp: Experiment, res: OcpResult) -> tuple[System, Trajectory]:
    """The plain system with the design of ``res`` and the replay of its controls on it."""
    plain = exp.system_with(design_of(designed_system(exp), res))
    return plain, res.replay(plain, x0=res.x0[:plain.nx], samples_per_interval=4)


def grid(exp: Experiment, points: int | dict[str, int], problem_changes: dict | None = None, *,
         method: Collocation | None = None, progress: Callable[[str], None] | None = None) -> list[dict]:
    """The motion-only optimum at every design of a lattice: log-spaced values, every joint independently.

    ``points``: values per parameter (or per key). Each cell is solved on a plain system built with its values
    (``solve``'s full strategy), independently of the design states. Rows: the design, status, v_tcp, objective.
    """
    space = design_study(exp).space
    keys = space.keys
    per = {k: points if isinstance(points, int) else points[k] for k in keys}
    axes = [np.geomspace(*_bounds(space, k), per[k]) for k in keys]
    n = exp.chain.n
    method = exp.method if method is None else method
    rows: list[dict] = []
    for cell in itertools.product(*[list(itertools.product(ax, repeat=n)) for ax in axes]):
        values = {k: [float(x) for x in v] for k, v in zip(keys, cell, strict=True)}
        system = exp.system_with(values)
        r = solve(exp.problem(system, **(problem_changes or {})), method, exp.ipopt, throw=False)
        rows.append({**values, "status": r.status, "success": r.success, "v_tcp": r.v_tcp, "objective": r.objective})
        if progress:
            progress(f"design grid: {len(rows)}: {_short(values)}: {r.status}, {r.v_tcp:.4f} m/s")
    return rows
