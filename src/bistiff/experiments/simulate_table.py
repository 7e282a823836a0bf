"""The ``[simulate]`` table: what ``bistiff simulate`` runs (controls, switching times, friction clutches).

Read when a command uses it (``Experiment.simulate``), not when the file loads: ``run`` never reads it, so a
table written for another horizon does not stop it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from bistiff.errors import ConfigError
from bistiff.experiments.fields import as_list, build, check_keys, given, number, string, table
from bistiff.params import ENGAGE_READINGS, ActuatorKind, ClutchParams

__all__ = ["SimulateSpec", "FrictionSpec", "simulate_spec", "KEYS"]

#: The keys of the ``[simulate]`` table and its ``[simulate.friction]`` sub-table.
KEYS: dict[str, tuple[str, ...]] = {
    "simulate": ("controls", "constant", "switch_times", "x0", "friction"),
    "simulate.friction": ("torque_max", "t_separate", "t_connect", "engage", "advance"),
}


@dataclass(frozen=True)
class FrictionSpec:
    """The frictional clutch model of ``bistiff simulate``: clutch parameters and the command advance."""

    clutch: ClutchParams = field(default_factory=ClutchParams)
    advance: float = 0.0  # s, clutch commands this much before the ideal switching times


@dataclass(frozen=True)
class SimulateSpec:
    """What ``bistiff simulate`` runs: the controls, the switching times and optional friction clutches."""

    controls: str = "optimize"  # "optimize", "constant" or a CSV path (resolved)
    constant: tuple[float, ...] | None = None
    switch_times: tuple[float, ...] | None = None
    x0: tuple[float, ...] | None = None  # the start state (None: at rest, springs relaxed)
    friction: FrictionSpec | None = None


def simulate_spec(source: dict, kind: ActuatorKind, *, modes: tuple | None, t_f: float,
                  base_dir: Path | None) -> SimulateSpec:
    """The ``[simulate]`` table of an experiment file's data ``source``, checked against its problem.

    ``Experiment.simulate`` calls it when a command uses the table; ``modes`` and ``t_f`` are the problem's.
    """
    sim = table(source, "simulate", "")
    check_keys(sim, "simulate", KEYS["simulate"])
    controls = string(sim, "controls", "simulate", default="optimize")
    constant = None
    if controls == "constant":
        c = as_list(sim, "constant", "simulate")
        if c is None:
            raise ConfigError('simulate.constant: missing (one value per input) for controls = "constant"')
        for i, x in enumerate(c):
            number("simulate", f"constant[{i}]", x)
        constant = tuple(float(x) for x in c)
    elif controls != "optimize":
        path = Path(controls)
        controls = str(base_dir / path if not path.is_absolute() and base_dir is not None else path)
    switch_times = _switch_times(sim, kind, len(modes) if modes else 1, t_f)
    x0 = as_list(sim, "x0", "simulate")
    for i, x in enumerate(x0 or ()):
        number("simulate", f"x0[{i}]", x)
    friction = None
    if "friction" in sim:
        fr = table(sim, "friction", "simulate")
        check_keys(fr, "simulate.friction", KEYS["simulate.friction"])
        if kind != ActuatorKind.BSA:
            raise ConfigError(f"simulate.friction: the frictional clutch model is for the bsa actuator, not {kind}")
        if "engage" in fr:
            string(fr, "engage", "simulate.friction", choices=ENGAGE_READINGS)
        clutch = build(ClutchParams, **given(fr, "torque_max", "t_separate", "t_connect", "engage"))
        advance = fr.get("advance", 0.0)
        number("simulate.friction", "advance", advance, low=0.0, strict=False, high=t_f, unit="s")
        friction = FrictionSpec(clutch=clutch, advance=float(advance))
    return SimulateSpec(controls=controls, constant=constant, switch_times=switch_times,
                        x0=None if x0 is None else tuple(float(x) for x in x0), friction=friction)


def _switch_times(sim: dict, kind: str, n_stages: int, t_f: float) -> tuple[float, ...] | None:
    raw = as_list(sim, "switch_times", "simulate")
    if raw is None:
        return None
    if kind != ActuatorKind.BSA:
        raise ConfigError(f"simulate.switch_times: the {kind} actuator has no clutches to switch")
    if len(raw) != n_stages:
        raise ConfigError(f"simulate.switch_times has {len(raw)} entries: must have one per mode ({n_stages}), "
                          "the first 0")
    for i, x in enumerate(raw):
        number("simulate", f"switch_times[{i}]", x, low=0.0, strict=False, high=t_f, unit="s")
        if i == 0 and x != 0:
            raise ConfigError(f"simulate.switch_times[0] = {x:g}: must be 0 (the start of the first mode)")
        if i and not x > raw[i - 1]:
            raise ConfigError(f"simulate.switch_times[{i}] = {x:g}: must be > the one before ({raw[i - 1]:g})")
    return tuple(float(x) for x in raw)
