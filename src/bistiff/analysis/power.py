"""Power flow through the springs (Section II-D) and the work each actuator does.

Per joint i the simulator records P_out,i (power the spring delivers at its output), P_in,i = P_out,i +
dE_s,i (power into the spring = motor power) and the motor work W_motor = int sum_i P_in,i dt, integrated
with the state. For the BSA, P_out = tau_k dpsi: the spring's output end moves with psi, and when the
spring inertia is braked (DEC) the spring does no work on anything even though the link moves (using dq
would book work on a link the spring is not attached to). For the VSA, P_out = tau_k dq.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bistiff.simulate.trajectory import Trajectory

__all__ = ["WorkSummary", "work_summary", "split_work"]


@dataclass(frozen=True)
class WorkSummary:
    """Motor work per actuator over a run (J): positive, negative, net, and the energy injected."""

    positive: tuple[float, ...]  # J per actuator: integral of max(P_in, 0)
    negative: tuple[float, ...]  # J per actuator: integral of min(P_in, 0)
    injected: float  # J, net motor work (integrated with the state); "energy_injected" in summary.json
    quadrature_error: float  # J, |sum(positive + negative) - injected|: the integration error of the split

    def to_dict(self) -> dict:
        """Plain-data view, for summary.json."""
        return {"positive_work": list(self.positive), "negative_work": list(self.negative),
                "energy_injected": self.injected, "net_motor_work": self.injected,
                "positive_work_total": float(sum(self.positive)),
                "work_split_quadrature_error": self.quadrature_error}


def split_work(t: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """Integrals of the positive and negative parts of a sampled power signal (J).

    Trapezoid rule, with the exact zero crossing of the linear interpolant inside each sample interval.
    """
    pos = neg = 0.0
    for a, b, pa, pb in zip(t[:-1], t[1:], p[:-1], p[1:], strict=True):
        dt = b - a
        if dt <= 0:
            continue
        if pa * pb >= 0:
            area = 0.5 * (pa + pb) * dt
            pos, neg = (pos + area, neg) if (pa + pb) > 0 else (pos, neg + area)
        else:
            tz = dt * pa / (pa - pb)
            a1, a2 = 0.5 * pa * tz, 0.5 * pb * (dt - tz)
            pos += max(a1, 0) + max(a2, 0)
            neg += min(a1, 0) + min(a2, 0)
    return pos, neg


def work_summary(traj: Trajectory, n: int) -> WorkSummary:
    """Positive and negative work per actuator.

    From the quadratures the ideal simulator integrates with the state (W_pos, W_neg, W_motor); a trajectory
    without them (the friction simulator's) raises ValueError. ``split_work`` splits a sampled power instead.
    """
    missing = [c for c in ("W_motor", *(f"W_{s}{i + 1}" for s in ("pos", "neg") for i in range(n)))
               if c not in traj.columns]
    if missing:
        raise ValueError(f"work_summary: the trajectory has no work quadratures ({', '.join(missing)})")
    pos, neg = [], []
    for i in range(n):
        pos.append(traj.final(f"W_pos{i + 1}") - float(traj[f"W_pos{i + 1}"][0]))
        neg.append(traj.final(f"W_neg{i + 1}") - float(traj[f"W_neg{i + 1}"][0]))
    injected = traj.final("W_motor") - float(traj["W_motor"][0])
    return WorkSummary(positive=tuple(pos), negative=tuple(neg), injected=injected,
                       quadrature_error=abs(sum(pos) + sum(neg) - injected))
