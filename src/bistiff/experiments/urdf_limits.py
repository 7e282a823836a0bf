"""A spatial arm's URDF ``<limit>``s as the experiment's bounds (``[robot] urdf_limits``).

``urdf_limits`` lists which of the file's limits bound the plan (default ``["position", "velocity", "effort"]``):

- ``"position"``: lower <= q_i <= upper, as ``problem.state_bounds`` on q_i (a bound the file's user gives on
  the same state wins where it is tighter);
- ``"velocity"``: |dq_i| <= velocity, as ``limits.link_speed`` (the smaller of the file's and ``[limits]``'),
  held on the replayed trajectory like every limit;
- ``"motor_velocity"``: the file's velocity bounds the actuator's motor instead (``motor_velocity_max``: the
  smallest over the actuated joints, as the actuators take one bound), the link left free. A URDF's velocity
  limit is its drive's rating: with a rigid joint motor and link turn together, behind a spring the link may
  outrun the motor (what a BSA is built for). Give either "velocity" or "motor_velocity";
- ``"effort"``: the file's effort bounds the torque the drive transmits. For a velocity-sourced motor behind a
  spring that is the spring torque |K_i (theta_i - psi_i)| (``limits.spring_torque``); a rigid chain's joint
  torques are not modelled (its joint rates are the inputs), so "effort" is ignored there, and said so.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from bistiff.errors import ConfigError
from bistiff.experiments.fields import as_list, fmt
from bistiff.model.spatial import SpatialChainParams
from bistiff.ocp.problem import Limits
from bistiff.params import ActuatorKind

__all__ = ["URDF_LIMITS", "DEFAULT_URDF_LIMITS", "apply_urdf_limits"]

URDF_LIMITS = ("position", "velocity", "motor_velocity", "effort")
DEFAULT_URDF_LIMITS = ("position", "velocity", "effort")


def _merged(current: Any, values: np.ndarray, n: int) -> tuple[float, ...] | None:
    """The smaller of a limit already set (one value or one per joint) and the file's, per joint."""
    mine = np.full(n, np.inf) if current is None else np.broadcast_to(np.asarray(current, float), (n,))
    out = np.minimum(mine, values)
    return None if np.all(np.isinf(out)) else tuple(float(v) for v in out)


def apply_urdf_limits(robot: dict, chain: SpatialChainParams, kind: str, act: dict, actuator: Any, problem: dict,
                      limits: Limits | None) -> tuple[Any, dict, Limits | None]:
    """(actuator, problem fields, limits) with the file's limits that ``robot.urdf_limits`` chooses."""
    chosen = as_list(robot, "urdf_limits", "robot")
    chosen = list(DEFAULT_URDF_LIMITS if chosen is None else chosen)
    for i, c in enumerate(chosen):
        if c not in URDF_LIMITS:
            raise ConfigError(f"robot.urdf_limits[{i}] = {fmt(c)}: must be one of {', '.join(URDF_LIMITS)}")
    if "velocity" in chosen and "motor_velocity" in chosen:
        raise ConfigError("robot.urdf_limits: give \"velocity\" (the link's) or \"motor_velocity\" (the motor's), "
                          "not both")
    n = chain.n
    kw: dict[str, Any] = {}
    if "position" in chosen:
        bounds = dict(problem.get("state_bounds") or {})
        for i in range(n):
            lo, hi = chain.lower[i], chain.upper[i]
            if np.isfinite(lo) or np.isfinite(hi):
                user = bounds.get(f"q{i + 1}", (-np.inf, np.inf))
                bounds[f"q{i + 1}"] = (max(lo, user[0]), min(hi, user[1]))
        problem = {**problem, "state_bounds": bounds or None}
    velocity = np.asarray(chain.velocity, float)
    if "velocity" in chosen:
        kw["link_speed"] = _merged(getattr(limits, "link_speed", None), velocity, n)
    if "motor_velocity" in chosen and np.isfinite(velocity).any():
        if "motor_velocity_max" in act:
            raise ConfigError("actuator.motor_velocity_max: robot.urdf_limits has \"motor_velocity\" (the file's); "
                              "remove one of them")
        actuator = replace(actuator, motor_velocity_max=float(velocity[np.isfinite(velocity)].min()))
    if "effort" in chosen and kind != ActuatorKind.RIGID:
        kw["spring_torque"] = _merged(getattr(limits, "spring_torque", None), np.asarray(chain.effort, float), n)
    kw = {k: v for k, v in kw.items() if v is not None}
    if kw:
        limits = replace(limits, **kw) if limits is not None else Limits(**kw)
    return actuator, problem, limits
