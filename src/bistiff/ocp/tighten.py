"""Limits that hold on the replayed motion, not only at the collocation points.

Collocation enforces a limit at its points; between them (and at t_f, in the replay's own integration) the
motion can pass it: with ``link_speed = 8`` rad/s the replay of Simulation 1 reached 8.0747 at t_f while every
collocation point kept 8.00000008. ``replay_peaks`` measures each limit kind on a replay with the system's own
measures (``System.measures``), densely; ``hold_on_replay`` re-solves with the violated bounds tightened by
the ratio of limit to replayed peak, warm-started, until the replay holds every limit to ``rtol`` (relative) or
``max_rounds`` re-solves are spent. The limits the plan was solved with are reported beside the user's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from bistiff.actuators.base import System
from bistiff.ocp.problem import TOTAL_KINDS, Collocation, IpoptOptions, Limits, OcpProblem
from bistiff.ocp.result import OcpResult
from bistiff.simulate.trajectory import Trajectory

__all__ = ["replay_peaks", "hold_on_replay", "Held", "RTOL", "MAX_ROUNDS"]

RTOL = 1e-3  # a replayed peak may pass its limit by this much (relative): the collocation's own accuracy
MAX_ROUNDS = 4  # re-solves with tightened bounds


def replay_peaks(system: System, tr: Trajectory) -> dict[str, list[float]]:
    """Per measure of the system (``System.measures``): the largest magnitude per joint over the samples.

    With the ideal simulator's work quadratures (``W_pos*``), also ``positive_work``: the motors' positive
    work over the replay, summed over the actuators (one value; the budget of ``Limits.positive_work``).
    """
    X = np.column_stack([tr[n] for n in system.state_names])
    U = np.column_stack([tr[n] for n in system.input_names])
    peaks: dict[str, np.ndarray] = {}
    modes = list(dict.fromkeys(tr.mode))
    for mode in modes:
        rows = np.array([m == mode for m in tr.mode])
        for kind, fn in system.measures(mode).items():
            vals = np.abs(np.asarray(fn.map(int(rows.sum()))(X[rows].T, U[rows].T)))
            peak = vals.max(axis=1)
            peaks[kind] = peak if kind not in peaks else np.maximum(peaks[kind], peak)
    work = [f"W_pos{i + 1}" for i in range(system.n)]
    if all(c in tr.columns for c in work):  # the quadratures integrated with the state, from their start
        peaks["positive_work"] = np.array([sum(tr.final(c) - float(tr[c][0]) for c in work)])
    return {k: v.tolist() for k, v in peaks.items()}


@dataclass(frozen=True)
class Held:
    """The plan whose replay holds the limits.

    Its result and replay, the limits it was solved with and the rounds on the way (per round: the bounds
    used, Ipopt's status and the replayed peaks of the limited kinds over their limits).
    """

    result: OcpResult
    replay: Trajectory
    solved_with: Limits | None
    rounds: tuple[dict, ...]


def _violations(limits: Limits, peaks: dict[str, list[float]], n: int, rtol: float) -> dict[str, np.ndarray]:
    """Per limited kind whose replayed peak passes its limit by more than rtol: the ratio peak / limit."""
    out = {}
    for kind in limits.kinds:
        cap = limits.per_joint(kind, n)
        ratio = np.asarray(peaks.get(kind, np.zeros(n))) / cap
        if np.any(ratio > 1 + rtol):
            out[kind] = ratio
    return out


def hold_on_replay(problem: OcpProblem, method: Collocation, options: IpoptOptions, res: OcpResult, *,
                   rtol: float = RTOL, max_rounds: int = MAX_ROUNDS,
                   progress: Callable[[str], None] | None = None) -> Held:
    """``res`` and its replay if the replay holds the problem's limits; else re-solved with tighter bounds."""
    from bistiff.ocp.solve import solve

    system = problem.system
    tr = res.replay(system)
    limits = problem.limits
    if limits is None:
        return Held(res, tr, None, ())
    user, bounds = limits, limits
    rounds: list[dict] = []
    for _ in range(max_rounds):
        bad = _violations(user, replay_peaks(system, tr), system.n, rtol)
        if not bad:
            break
        # each violated bound shrinks by the ratio its replay passed the user's limit (per joint, never loosened)
        tighter = {k: bounds.per_joint(k, system.n) / np.maximum(r, 1.0) for k, r in bad.items()}
        tightened: dict[str, Any] = {k: float(v[0]) if k in TOTAL_KINDS else tuple(float(b) for b in v)
                                     for k, v in tighter.items()}
        bounds = replace(bounds, **tightened)
        new = solve(problem.with_(limits=bounds), method, options, initial_guess=res, throw=False)
        rounds.append({"bounds": {k: list(bounds.per_joint(k, system.n)) for k in bounds.kinds},
                       "ipopt_status": new.status, "replay_ratio": {k: v.tolist() for k, v in bad.items()}})
        if progress is not None:
            progress(f"limits: the replay passes {', '.join(bad)}; re-solved with tighter bounds ({new.status})")
        if not new.success:
            break
        res, tr = new, new.replay(system)
    return Held(res, tr, bounds, tuple(rounds))
