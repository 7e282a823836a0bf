"""The closed-loop controllers' names, and the statistics of an MPC's re-plans (``bistiff.control.mpc``'s steps).

``NAMES``: what the figures and the report call each controller of ``bistiff robustness`` (its key in
``summary.json`` -> a label); ``step_statistics``: solve times, iterations, failures.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

__all__ = ["step_statistics", "NAMES"]

NAMES = {"open_loop": "open loop", "lqr_time": "LQR, time-triggered clutches",
         "lqr_state": "LQR, state-triggered clutches", "mpc": "MPC, re-planning the switch"}


def step_statistics(steps: list[dict]) -> dict:
    """Per MPC step: the solve time (ms: median, p99, max), iterations (median, max), steps and failures.

    ``step_solvers``: how many steps each solver's result made (``"ipopt"`` where an SQP step fell back to Ipopt;
    ``"unrecorded"`` for steps kept by a version before the solver was recorded); ``steps_applied``: how many
    steps' plans took over (all accepted ones but those dropped with their stage; with ``realtime``, once solved).
    Steps that record their feedback phase (the shooting MPC's): ``step_solve_ms`` also has ``feedback_median`` and
    ``feedback_p99``, and ``feedback_ms`` has both.
    """
    if not steps:
        return {"step_solve_ms": {"median": None, "p99": None, "max": None}, "step_iterations": {"median": None,
                "max": None}, "steps": 0, "step_failures": 0, "step_solvers": {}, "steps_applied": 0}
    ms = np.array([s["seconds"] for s in steps]) * 1e3
    it = np.array([s["iterations"] for s in steps])
    fb = _feedback(steps)
    # the feedback phase (measurement to command) beside the whole step's, where the steps record it
    phase = {} if not fb else {"feedback_median": fb["feedback_ms"]["median"], "feedback_p99": fb["feedback_ms"]["p99"]}
    return {"step_solve_ms": {"median": float(np.median(ms)), "p99": float(np.percentile(ms, 99)),
                              "max": float(ms.max()), **phase},
            "step_iterations": {"median": float(np.median(it)), "max": int(it.max())},
            "steps": len(steps), "step_failures": int(sum(not s["accepted"] for s in steps)),
            "step_solvers": dict(sorted(Counter(s.get("solver", "unrecorded") for s in steps).items())),
            "steps_applied": sum(s.get("applied_at") is not None for s in steps), **fb}


def _feedback(steps: list[dict]) -> dict:
    """The feedback phase (ms: median, p99) of the steps that record it (the shooting MPC's), else nothing."""
    fb = np.array([s["feedback_seconds"] for s in steps if s.get("feedback_seconds") is not None]) * 1e3
    return {} if fb.size == 0 else {"feedback_ms": {"median": float(np.median(fb)),
                                                    "p99": float(np.percentile(fb, 99))}}
