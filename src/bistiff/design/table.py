"""The ``[design]`` table: what ``bistiff design`` may choose (``DesignStudy``), read from the experiment file.

The loader (``bistiff.experiments.config``) leaves the table to this study: ``design_study(exp)`` reads and
checks it, each problem a ``ConfigError`` naming the key; ``designed_system(exp)`` is the experiment's system
with the table's parameters as decision variables.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from bistiff.actuators.base import System
from bistiff.errors import ConfigError
from bistiff.experiments.experiment import Experiment
from bistiff.experiments.fields import as_list, build, check_keys, fmt, number, pair, table
from bistiff.ocp.problem import MAX_T_F
from bistiff.params import ActuatorKind, DesignSpace

__all__ = ["DesignStudy", "KEYS", "DEFAULT_HORIZONS", "MAX_PARETO_POINTS", "design_study", "designed_system"]

KEYS = ("stiffness", "spring_inertia", "horizons", "target_speed", "pareto_points")
DEFAULT_HORIZONS = tuple(round(0.1 * k, 10) for k in range(1, 11))  # s, the actuator map's t_f
MAX_PARETO_POINTS = 100


@dataclass(frozen=True, kw_only=True)
class DesignStudy:
    """The ``[design]`` table: what ``bistiff design`` may choose, and its studies' settings.

    ``space``: the designed parameters' bounds; ``horizons``: the actuator map's t_f values; ``target_speed``:
    the map's minimum-effort task (m/s; the paper's Simulation 2: 3 m/s); ``pareto_points``: points per front.
    """

    space: DesignSpace
    horizons: tuple[float, ...] = DEFAULT_HORIZONS
    target_speed: float = 3.0
    pareto_points: int = 8


def design_study(exp: Experiment) -> DesignStudy:
    """The experiment's ``[design]`` table, read and checked (once per Experiment); ConfigError if absent or bad."""
    return exp.memo("design_study", lambda: _read(exp))


def _read(exp: Experiment) -> DesignStudy:
    des = table(exp.source, "design", "")
    if not des:
        raise ConfigError("design: missing; add a [design] table (stiffness = [lo, hi], spring_inertia = "
                          "[lo, hi])")
    check_keys(des, "design", KEYS)
    bounds = {k: pair(des[k], f"design.{k}") for k in ("stiffness", "spring_inertia") if k in des}
    if not bounds:
        raise ConfigError("design: gives no parameter to design; add stiffness = [lo, hi] or spring_inertia = [lo, hi]")
    allowed = {ActuatorKind.BSA: ("stiffness", "spring_inertia"), ActuatorKind.SEA: ("stiffness",)}.get(exp.kind, ())
    for k in bounds:
        if k not in allowed:
            raise ConfigError(f"design.{k}: the {exp.kind} actuator has no {k.replace('_', ' ')} to design")
    space = build(DesignSpace, **bounds)
    kw: dict[str, Any] = {}
    horizons = as_list(des, "horizons", "design")
    if horizons is not None:
        if not horizons:
            raise ConfigError("design.horizons: is empty; give the actuator map's t_f values, e.g. [0.1, 0.2]")
        for i, t in enumerate(horizons):
            number("design", f"horizons[{i}]", t, low=0.0, high=MAX_T_F, unit="s")
            if i and not t > horizons[i - 1]:
                raise ConfigError(f"design.horizons[{i}] = {t:g}: must be > the one before ({horizons[i - 1]:g})")
        kw["horizons"] = tuple(float(t) for t in horizons)
    if "target_speed" in des:
        number("design", "target_speed", des["target_speed"], low=0.0, unit="m/s")
        kw["target_speed"] = float(des["target_speed"])
    if "pareto_points" in des:
        v = des["pareto_points"]
        if isinstance(v, bool) or not isinstance(v, int) or not 2 <= v <= MAX_PARETO_POINTS:
            raise ConfigError(f"design.pareto_points = {fmt(v)}: must be an integer in 2..{MAX_PARETO_POINTS}")
        kw["pareto_points"] = v
    return DesignStudy(space=space, **kw)


def designed_system(exp: Experiment) -> System:
    """The system whose ``[design]`` parameters are decision variables (built once per Experiment)."""
    return exp.memo("designed_system", lambda: exp.system_with(design=design_study(exp).space))
