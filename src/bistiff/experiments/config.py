"""Experiments described in TOML files: loading, validation with actionable messages, and the typed result.

Every field is typed and range-checked; a message names the field, the value and what is allowed
(``links[1].mass = -4.6: must be > 0 kg``); unknown keys are rejected with a "did you mean" hint.
All problems raise ``ConfigError`` (a ``ValueError``), which the CLI reports in one line (exit code 2).

Layout (all tables optional but ``links``, ``actuator`` and ``problem``; see ``bistiff experiments show``)::

    name = "sim1-bsa"
    gravity = 9.81                       # m/s^2
    [[links]]                            # one table per link, proximal first
    mass = 5.0                           # kg
    length = 0.34                        # m
    inertia = 0.0453                     # kg m^2, about the centre of mass
    com = 0.17                           # m from the proximal joint (default: length / 2)
    [actuator]
    kind = "bsa"                         # bsa | vsa | sea | rigid (the same kind at every joint)
    stiffness = 100.0                    # Nm/rad, one value or one per joint (bsa, sea)
    spring_inertia = 0.001               # kg m^2 (bsa)
    motor_velocity_max = 2.0             # rad/s
    [problem]
    t_f = 0.2                            # s
    modes = ["SEA-DEC", "DEC-SEA"]       # bsa only
    objective = "max_tcp_speed"          # or "min_effort" with target_speed
    [method]
    degree = 3
    scheme = "legendre"
    intervals = [40, 20]
    [solver]
    max_iter = 3000
    max_seconds = 60.0
    [simulate]                           # for `bistiff simulate`
    controls = "optimize"                # or a CSV file (t_start,t_end[,mode],u1..) or constant = [...]
    switch_times = [0.0, 0.157]          # with problem.modes, when the controls file has no mode column
    [simulate.friction]                  # optional: the frictional clutch model (bsa)
    torque_max = 30.0
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import bistiff as b
from bistiff.hybrid.modes import Mode
from bistiff.ocp import Collocation, IpoptOptions, MaxTcpSpeed, MinEffort

__all__ = ["ConfigError", "Experiment", "SimulateSpec", "FrictionSpec", "load", "loads", "parse"]

KINDS = ("bsa", "vsa", "sea", "rigid")


class ConfigError(ValueError):
    """An experiment file that cannot be used as written."""


def _fmt(v) -> str:
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:g}"
    return str(v)


def _check_keys(d: dict, path: str, allowed: tuple[str, ...]) -> None:
    if not isinstance(d, dict):
        raise ConfigError(f"{path or 'file'} = {_fmt(d)}: must be a table")
    for k in d:
        if k not in allowed:
            near = difflib.get_close_matches(k, allowed, n=1)
            hint = f"; did you mean '{near[0]}'?" if near else f"; allowed: {', '.join(allowed)}"
            raise ConfigError(f"{path + '.' if path else ''}{k}: unknown key{hint}")


def _num(d: dict, key: str, path: str, *, default=None, **bounds):
    """The number ``d[key]`` (or ``default`` when absent), checked by ``_value``."""
    label = f"{path}.{key}" if path else key
    if key not in d:
        if default is None:
            unit = bounds.get("unit", "")
            raise ConfigError(f"{label}: missing (a number{' in ' + unit if unit else ''})")
        return default
    return _value(d[key], label, **bounds)


def _value(v, label: str, *, gt=None, ge=None, le=None, unit: str = "", integer: bool = False):
    """A finite number within the bounds, else ConfigError naming ``label``, the value and the range."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{label} = {_fmt(v)}: must be {'an integer' if integer else 'a number'}")
    if integer and not isinstance(v, int):
        raise ConfigError(f"{label} = {_fmt(v)}: must be an integer")
    if not math.isfinite(v):
        raise ConfigError(f"{label} = {v}: must be finite")
    u = f" {unit}" if unit else ""
    if gt is not None and not v > gt:
        raise ConfigError(f"{label} = {_fmt(v)}: must be > {gt:g}{u}")
    if ge is not None and not v >= ge:
        raise ConfigError(f"{label} = {_fmt(v)}: must be >= {ge:g}{u}")
    if le is not None and not v <= le:
        raise ConfigError(f"{label} = {_fmt(v)}: must be <= {le:g}{u}")
    return v


def _per_joint(d: dict, key: str, path: str, n: int, **kw) -> tuple[float, ...]:
    label = f"{path}.{key}"
    v = d.get(key, kw.get("default"))
    if v is None:
        raise ConfigError(f"{label}: missing (one number, or one per joint)")
    vals = v if isinstance(v, list) else [v] * n
    if len(vals) != n:
        raise ConfigError(f"{label} has {len(vals)} entries: must be one number or one per joint ({n})")
    kw.pop("default", None)
    return tuple(float(_value(x, f"{label}[{i}]", **kw)) for i, x in enumerate(vals))


def _str(d: dict, key: str, path: str, *, default=None, choices=None) -> str:
    label = f"{path}.{key}" if path else key
    if key not in d:
        if default is None:
            raise ConfigError(f"{label}: missing")
        return default
    v = d[key]
    if not isinstance(v, str):
        raise ConfigError(f"{label} = {_fmt(v)}: must be a string")
    if choices and v not in choices:
        near = difflib.get_close_matches(v, choices, n=1)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        raise ConfigError(f"{label} = {_fmt(v)}: must be one of {', '.join(choices)}{hint}")
    return v


def _bool(d: dict, key: str, path: str, default: bool) -> bool:
    v = d.get(key, default)
    if not isinstance(v, bool):
        raise ConfigError(f"{path}.{key} = {_fmt(v)}: must be true or false")
    return v


def _list(d: dict, key: str, path: str):
    v = d.get(key)
    if v is not None and not isinstance(v, list):
        raise ConfigError(f"{path}.{key} = {_fmt(v)}: must be a list")
    return v


@dataclass(frozen=True)
class FrictionSpec:
    torque_max: float = 30.0
    t_separate: float = 0.02
    t_connect: float = 0.02
    advance: float = 0.0


@dataclass(frozen=True)
class SimulateSpec:
    controls: str = "optimize"  # "optimize", "constant" or a CSV path (resolved)
    constant: tuple[float, ...] | None = None
    switch_times: tuple[float, ...] | None = None
    friction: FrictionSpec | None = None


@dataclass(frozen=True)
class Experiment:
    """A validated experiment: a system, an optimal-control problem, a method, solver options."""

    name: str
    chain: b.ChainParams
    kind: str
    actuator: object  # BsaParams | VsaParams | SeaParams | float (rigid motor limit)
    t_f: float
    modes: tuple[Mode, ...] | None
    objective: MaxTcpSpeed | MinEffort
    durations: tuple[float, ...] | None
    free_durations: bool
    method: Collocation
    ipopt: IpoptOptions
    simulate: SimulateSpec
    t_f_bounds: tuple[float, float] | None = None
    state_bounds: dict | None = None
    source: dict = field(default_factory=dict, compare=False)

    def system(self) -> b.System:
        if self.kind == "bsa":
            return b.BsaSystem(self.chain, self.actuator)
        if self.kind == "vsa":
            return b.VsaSystem(self.chain, self.actuator)
        if self.kind == "sea":
            return b.SeaSystem(self.chain, self.actuator)
        return b.RigidSystem(self.chain, motor_velocity_max=self.actuator)

    def problem(self, system: b.System | None = None):
        """The OcpProblem of this experiment (state names are checked against the system here)."""
        from bistiff.ocp import OcpProblem

        system = self.system() if system is None else system
        try:
            return OcpProblem(system=system, t_f=self.t_f, objective=self.objective, modes=self.modes or (None,),
                              durations=self.durations, free_durations=self.free_durations,
                              t_f_bounds=self.t_f_bounds, state_bounds=self.state_bounds)
        except ValueError as exc:
            raise ConfigError(f"problem: {exc}") from None

    def fingerprint(self) -> str:
        """A hash of the experiment's content (what makes two runs the same experiment)."""
        return hashlib.sha256(json.dumps(self.source, sort_keys=True, default=str).encode()).hexdigest()[:16]


TOP = ("name", "description", "gravity", "links", "actuator", "problem", "method", "solver", "simulate")


def parse(data: dict, *, base_dir: Path | None = None) -> Experiment:
    """Validate a TOML-shaped dict into an Experiment; raises ConfigError naming the first problem."""
    try:
        return _parse(data, base_dir)
    except ConfigError:
        raise
    except ValueError as exc:  # a parameter dataclass's own check
        raise ConfigError(str(exc)) from None


def _parse(data: dict, base_dir: Path | None) -> Experiment:
    _check_keys(data, "", TOP)
    name = _str(data, "name", "", default="experiment")
    _str(data, "description", "", default="")
    gravity = _num(data, "gravity", "", default=9.81, ge=0, unit="m/s^2")
    links_raw = data.get("links")
    if not isinstance(links_raw, list) or not links_raw:
        raise ConfigError("links: missing or empty; give one [[links]] table per link")
    links = []
    for i, lk in enumerate(links_raw):
        p = f"links[{i}]"
        _check_keys(lk, p, ("mass", "length", "inertia", "com"))
        length = _num(lk, "length", p, gt=0, unit="m")
        com = lk.get("com")
        if com is not None:
            com = _num(lk, "com", p, ge=0, le=length, unit="m")
        links.append(b.LinkParams(mass=_num(lk, "mass", p, gt=0, unit="kg"), length=length,
                                  inertia=_num(lk, "inertia", p, ge=0, unit="kg m^2"), com=com, label=p))
    n = len(links)
    chain = b.ChainParams(links=tuple(links), gravity=gravity)

    act = data.get("actuator")
    if act is None:
        raise ConfigError("actuator: missing; e.g. [actuator] kind = \"bsa\"")
    if not isinstance(act, dict):
        raise ConfigError(f"actuator = {_fmt(act)}: must be a table")
    kind = _str(act, "kind", "actuator", choices=KINDS)
    vmax = _num(act, "motor_velocity_max", "actuator", default=2.0, gt=0, unit="rad/s")
    if kind == "bsa":
        _check_keys(act, "actuator", ("kind", "stiffness", "spring_inertia", "motor_velocity_max"))
        actuator = b.BsaParams(stiffness=_per_joint(act, "stiffness", "actuator", n, default=100.0, ge=0,
                                                    unit="Nm/rad"),
                               spring_inertia=_per_joint(act, "spring_inertia", "actuator", n, default=0.001,
                                                         gt=0, unit="kg m^2"),
                               motor_velocity_max=vmax)
    elif kind == "sea":
        _check_keys(act, "actuator", ("kind", "stiffness", "motor_velocity_max"))
        actuator = b.SeaParams(stiffness=_per_joint(act, "stiffness", "actuator", n, default=100.0, ge=0,
                                                    unit="Nm/rad"), motor_velocity_max=vmax)
    elif kind == "vsa":
        _check_keys(act, "actuator", ("kind", "stiffness_min", "stiffness_max", "stiffness_rate_max",
                                      "motor_velocity_max"))
        kmin = _num(act, "stiffness_min", "actuator", default=0.0, ge=0, unit="Nm/rad")
        actuator = b.VsaParams(stiffness_min=kmin,
                               stiffness_max=_num(act, "stiffness_max", "actuator", default=100.0, gt=kmin,
                                                  unit="Nm/rad"),
                               stiffness_rate_max=_num(act, "stiffness_rate_max", "actuator", default=650.0, gt=0,
                                                       unit="Nm/(rad s)"),
                               motor_velocity_max=vmax)
    else:
        _check_keys(act, "actuator", ("kind", "motor_velocity_max"))
        actuator = vmax

    prob = data.get("problem")
    if prob is None:
        raise ConfigError("problem: missing; e.g. [problem] t_f = 0.2")
    _check_keys(prob, "problem", ("t_f", "modes", "objective", "target_speed", "durations", "free_durations",
                                  "min_duration", "t_f_bounds", "state_bounds"))
    t_f = _num(prob, "t_f", "problem", gt=0, unit="s")
    modes = None
    if kind == "bsa":
        names = _list(prob, "modes", "problem")
        if not names:
            raise ConfigError("problem.modes: missing; the BSA needs a mode sequence, e.g. [\"SEA-DEC\", \"DEC-SEA\"]")
        modes = []
        for i, m in enumerate(names):
            if not isinstance(m, str):
                raise ConfigError(f"problem.modes[{i}] = {_fmt(m)}: must be a mode name such as 'SEA-DEC'")
            try:
                modes.append(Mode.parse(m, n))
            except ValueError as exc:
                raise ConfigError(f"problem.modes[{i}]: {exc}") from None
            if i and modes[-1] == modes[-2]:
                raise ConfigError(f"problem.modes[{i}] = {_fmt(m)}: repeats the mode before it; merge the stages")
        modes = tuple(modes)
    elif "modes" in prob:
        raise ConfigError(f"problem.modes: the {kind} actuator has no clutch modes; remove it")
    objective_name = _str(prob, "objective", "problem", default="max_tcp_speed",
                          choices=("max_tcp_speed", "min_effort"))
    if objective_name == "min_effort":
        objective = MinEffort(target_speed=_num(prob, "target_speed", "problem", gt=0, unit="m/s"))
    else:
        if "target_speed" in prob:
            raise ConfigError("problem.target_speed: only for objective = \"min_effort\"")
        objective = MaxTcpSpeed()
    n_stages = len(modes) if modes else 1
    durations = _list(prob, "durations", "problem")
    if durations is not None:
        if len(durations) != n_stages:
            raise ConfigError(f"problem.durations has {len(durations)} entries: must have one per stage ({n_stages})")
        durations = tuple(float(_value(x, f"problem.durations[{i}]", gt=0, unit="s"))
                          for i, x in enumerate(durations))
        if abs(sum(durations) - t_f) > 1e-9 * t_f:
            raise ConfigError(f"problem.durations sum to {sum(durations):g} s: must sum to t_f = {t_f:g} s")
    free = _bool(prob, "free_durations", "problem", True)
    if not free and durations is None and n_stages > 1:
        raise ConfigError("problem.free_durations = false: give problem.durations")
    min_duration = _num(prob, "min_duration", "problem", default=1e-3, gt=0, unit="s")
    if min_duration * n_stages >= t_f:
        raise ConfigError(f"problem.min_duration = {min_duration:g}: {n_stages} stages do not fit in t_f = {t_f:g} s")

    t_f_bounds = _list(prob, "t_f_bounds", "problem")
    if t_f_bounds is not None:
        if len(t_f_bounds) != 2:
            raise ConfigError(f"problem.t_f_bounds has {len(t_f_bounds)} entries: must be [lo, hi]")
        lo = _value(t_f_bounds[0], "problem.t_f_bounds[0]", gt=0, le=t_f, unit="s")
        hi = _value(t_f_bounds[1], "problem.t_f_bounds[1]", ge=t_f, unit="s")
        t_f_bounds = (float(lo), float(hi))
    state_bounds = prob.get("state_bounds")
    if state_bounds is not None:
        if not isinstance(state_bounds, dict):
            raise ConfigError(f"problem.state_bounds = {_fmt(state_bounds)}: must be a table of name = [lo, hi]")
        parsed = {}
        for name, pair in state_bounds.items():
            label = f"problem.state_bounds.{name}"
            if not isinstance(pair, list) or len(pair) != 2:
                raise ConfigError(f"{label} = {_fmt(pair)}: must be [lo, hi]")
            lo, hi = float(_value(pair[0], f"{label}[0]")), float(_value(pair[1], f"{label}[1]"))
            if not lo <= hi:
                raise ConfigError(f"{label} = [{lo:g}, {hi:g}]: lo must be <= hi")
            parsed[name] = (lo, hi)
        state_bounds = parsed

    meth = data.get("method", {})
    _check_keys(meth, "method", ("degree", "scheme", "intervals"))
    iv = meth.get("intervals", 30 if n_stages == 1 else [40, 20] if n_stages == 2 else 20)
    if isinstance(iv, list):
        if len(iv) != n_stages:
            raise ConfigError(f"method.intervals has {len(iv)} entries: must be one number or one per stage "
                              f"({n_stages})")
        ivs = tuple(int(_value(x, f"method.intervals[{i}]", ge=1, le=2000, integer=True)) for i, x in enumerate(iv))
    else:
        ivs = int(_value(iv, "method.intervals", ge=1, le=2000, integer=True))
    method = Collocation(degree=int(_num(meth, "degree", "method", default=3, ge=1, le=9, integer=True)),
                         scheme=_str(meth, "scheme", "method", default="legendre", choices=("legendre", "radau")),
                         intervals=ivs)

    solv = data.get("solver", {})
    _check_keys(solv, "solver", ("max_iter", "tol", "max_seconds"))
    ipopt = IpoptOptions(max_iter=int(_num(solv, "max_iter", "solver", default=3000, ge=1, integer=True)),
                         tol=float(_num(solv, "tol", "solver", default=1e-8, gt=0)),
                         max_cpu_time=float(_num(solv, "max_seconds", "solver", default=1e6, gt=0, unit="s")))

    sim = data.get("simulate", {})
    _check_keys(sim, "simulate", ("controls", "constant", "switch_times", "friction"))
    controls = _str(sim, "controls", "simulate", default="optimize")
    constant = None
    if controls == "constant":
        c = _list(sim, "constant", "simulate")
        if c is None:
            raise ConfigError("simulate.constant: missing (one value per input) for controls = \"constant\"")
        constant = tuple(float(_value(x, f"simulate.constant[{i}]")) for i, x in enumerate(c))
    elif controls != "optimize":
        path = Path(controls)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        controls = str(path)
    switch_times = _list(sim, "switch_times", "simulate")
    if switch_times is not None:
        if kind != "bsa":
            raise ConfigError(f"simulate.switch_times: the {kind} actuator has no clutches to switch")
        st = tuple(float(_value(x, f"simulate.switch_times[{i}]", ge=0, le=t_f, unit="s"))
                   for i, x in enumerate(switch_times))
        if len(st) != n_stages:
            raise ConfigError(f"simulate.switch_times has {len(st)} entries: must have one per mode ({n_stages}), "
                              "the first 0")
        if st[0] != 0.0:
            raise ConfigError(f"simulate.switch_times[0] = {st[0]:g}: must be 0 (the start of the first mode)")
        for i in range(1, len(st)):
            if not st[i] > st[i - 1]:
                raise ConfigError(f"simulate.switch_times[{i}] = {st[i]:g}: must be > the one before ({st[i - 1]:g})")
        switch_times = st
    friction = None
    if "friction" in sim:
        fr = sim["friction"]
        _check_keys(fr, "simulate.friction", ("torque_max", "t_separate", "t_connect", "advance"))
        if kind != "bsa":
            raise ConfigError(f"simulate.friction: the frictional clutch model is for the bsa actuator, not {kind}")
        friction = FrictionSpec(
            torque_max=_num(fr, "torque_max", "simulate.friction", default=30.0, gt=0, unit="Nm"),
            t_separate=_num(fr, "t_separate", "simulate.friction", default=0.02, ge=0, unit="s"),
            t_connect=_num(fr, "t_connect", "simulate.friction", default=0.02, ge=0, unit="s"),
            advance=_num(fr, "advance", "simulate.friction", default=0.0, ge=0, le=t_f, unit="s"))
    return Experiment(name=name, chain=chain, kind=kind, actuator=actuator, t_f=t_f, modes=modes,
                      objective=objective, durations=durations, free_durations=free, method=method, ipopt=ipopt,
                      t_f_bounds=t_f_bounds, state_bounds=state_bounds,
                      simulate=SimulateSpec(controls=controls, constant=constant, switch_times=switch_times,
                                            friction=friction),
                      source=data)


def loads(text: str, *, base_dir: Path | None = None) -> Experiment:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"malformed TOML: {exc}") from None
    return parse(data, base_dir=base_dir)


def load(path: str | Path) -> Experiment:
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a folder, not an experiment file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc})") from None
    return loads(text, base_dir=path.parent)
