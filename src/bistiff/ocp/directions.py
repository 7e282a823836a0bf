"""A multistart over the motors' directions: the same problem from each pattern of motor signs.

The default rollout guess turns every motor forward at its velocity bound (``bistiff.ocp.guesses``): the
paper's throw swings that way. A spatial arm's best throw may turn a joint backwards (a Panda's shoulder
winds back while its elbow whips forward), and from the forward guess Ipopt ends in a local optimum: the rigid
Panda throw of examples/panda ended at 0.82 m where constant commands alone reach 1.07 m. ``solve_directions``
solves from each of the 2^n patterns of motor signs at their bounds (other inputs zero) and keeps the best
successful result; every start's status and objective are reported beside it.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem
from bistiff.ocp.result import OcpResult
from bistiff.ocp.solve import solve

__all__ = ["solve_directions", "Directions", "MAX_JOINTS"]

MAX_JOINTS = 6  # 2^6 = 64 solves: beyond, the patterns are more than a run should try


@dataclass(frozen=True)
class Directions:
    """The best result and, per start, the motor signs, Ipopt's status and the objective."""

    best: OcpResult
    starts: tuple[dict, ...]


def solve_directions(problem: OcpProblem, method: Collocation, options: IpoptOptions, *,
                     progress: Callable[[str], None] | None = None,
                     ipopt_progress: Callable[[int, float, float], None] | None = None) -> Directions:
    """Solve from every pattern of motor signs; the best successful result (the first pattern's if none is)."""
    system = problem.system
    n = system.n
    if n > MAX_JOINTS:
        raise ValueError(f"problem.multistart: {2 ** n} motor-direction patterns for {n} joints; bistiff tries at "
                         f"most {2 ** MAX_JOINTS} ({MAX_JOINTS} joints)")
    _, hi = system.input_bounds()
    best: OcpResult | None = None
    starts = []
    patterns = list(itertools.product((1.0, -1.0), repeat=n))
    for k, signs in enumerate(patterns, 1):
        u = np.zeros(system.nu)
        u[:n] = np.asarray(signs) * hi[:n]
        res = solve(replace(problem, guess_input=tuple(u)), method, options, throw=False, progress=ipopt_progress)
        starts.append({"motor_signs": [int(s) for s in signs], "status": res.status, "objective": res.objective,
                       "success": res.success})
        if progress is not None:
            progress(f"multistart {k}/{len(patterns)} (motor signs {' '.join('+-'[s < 0] for s in signs)}): "
                     f"Ipopt {res.status}, objective {res.objective:.6g}")
        if best is None or (res.success and (not best.success or res.objective < best.objective)):
            best = res
    if best is None:  # an internal invariant, not bad input
        raise AssertionError("expected best is not None")
    return Directions(best=best, starts=tuple(starts))
