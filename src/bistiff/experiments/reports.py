"""What a run's summary says beyond the TCP speed: the task's own number and the joints' position bounds.

``task_report``: for ``max_throw_distance`` the throw distance (m) and for ``max_tcp_velocity`` the velocity
along the direction (m/s), of the optimiser's final state and of the replay's (the simulator's), with the TCP's
release state. ``position_report``: per joint with a position bound (``problem.state_bounds`` on q_i; a URDF's
limits), the bound and the replayed motion's range, densely sampled, and whether it held (to ``RTOL`` of the
joint's range). ``joint_names``: the actuated joints' names (a URDF's; ``joint1..n`` for a TOML chain).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bistiff.model.spatial import SpatialChainParams

__all__ = ["task_report", "position_report", "joint_names", "RTOL"]

RTOL = 1e-3  # of the joint's range (or 1 rad): as the limits' replay tolerance (``bistiff.ocp.tighten``)


def joint_names(chain: Any) -> list[str]:
    """The actuated joints' names, in the order of q1..qn."""
    if isinstance(chain, SpatialChainParams) and chain.names:
        return list(chain.names)
    return [f"joint{i + 1}" for i in range(chain.n)]


def _tcp_state(tr: Any, spatial: bool) -> tuple[np.ndarray, np.ndarray]:
    axes = "xyz" if spatial else "xy"
    return (np.array([tr.final(f"tcp_{a}") for a in axes]), np.array([tr.final(f"tcp_v{a}") for a in axes]))


def task_report(objective: Any, system: Any, res: Any, tr: Any) -> dict:
    """The objective's own measure of the optimiser's and the replay's final state (empty for a speed)."""
    value = getattr(objective, "value", None)
    if value is None:
        return {}
    key = {"max_throw_distance": "throw_distance", "max_tcp_velocity": "tcp_velocity_along"}[objective.name]
    final = res.stages[-1]
    p, v, _ = system.tcp(final.X[:, -1], final.U[:, -1])
    p, v = np.asarray(p, float).ravel(), np.asarray(v, float).ravel()
    rp, rv = _tcp_state(tr, system.spatial)
    out: dict[str, Any] = {"optimiser": value(p, v, system.gravity), "replay": value(rp, rv, system.gravity),
                           "release_position": rp.tolist(), "release_velocity": rv.tolist()}
    if objective.name == "max_throw_distance":
        out["landing_height"] = objective.landing_height
    else:
        out["direction"] = list(objective.direction)
    return {key: out}


def position_report(bounds: dict | None, tr: Any, n: int) -> dict:
    """Per bounded joint: lower, upper, the replay's min and max, and whether the replay held the bound."""
    out = {}
    for i in range(n):
        name = f"q{i + 1}"
        if not bounds or name not in bounds:
            continue
        lo, hi = bounds[name]
        q = np.asarray(tr[name], float)
        tol = RTOL * (hi - lo if np.isfinite(hi - lo) and hi > lo else 1.0)
        out[name] = {"lower": _num(lo), "upper": _num(hi), "replay_min": float(q.min()), "replay_max": float(q.max()),
                     "held": bool(q.min() >= lo - tol and q.max() <= hi + tol)}
    return out


def _num(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None
