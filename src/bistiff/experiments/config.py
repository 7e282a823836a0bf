"""Experiments described in TOML files: the loader and the typed, validated ``Experiment``.

The loader checks the file's shape (known keys, with a "did you mean" hint; tables, lists and their
lengths) and hands every value to the parameter object that owns it (``LinkParams``, ``BsaParams``,
``Collocation``, ``IpoptOptions``, ...). Defaults and range checks live in those objects only; their
messages name the file's key (``links[1].mass = -4.6: must be > 0 kg``). Every problem raises
``ConfigError`` (a ``ValueError``), which the CLI reports in one line (exit code 2).

The file layout, key by key, is in docs/experiment-files.md (and ``bistiff experiments show sim1``).
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Any

import bistiff as b
from bistiff.experiments.experiment import (
    ACTUATORS,
    ActuatorParams,
    ConfigError,
    DesignStudy,
    Experiment,
    FrictionSpec,
    SimulateSpec,
)
from bistiff.hybrid.modes import Mode
from bistiff.ocp import Collocation, IpoptOptions, MaxTcpSpeed, MinEffort
from bistiff.ocp.problem import MAX_T_F, Limits, check_timing
from bistiff.params import ENGAGE_READINGS, PAPER_SPRING_INERTIA, PAPER_STIFFNESS, _check
from bistiff.robustness.spec import RobustnessSpec

__all__ = ["ConfigError", "Experiment", "SimulateSpec", "FrictionSpec", "KEYS", "load", "loads", "parse",
           "shipped", "shipped_files"]

#: Every key the loader accepts, per table ("actuator.bsa": the actuator table when kind = "bsa").
KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "description", "gravity", "robot", "links", "actuator", "problem", "limits", "method", "solver",
         "simulate", "design", "robustness"),
    "robot": ("preset", "urdf", "tcp_frame"),
    "links": ("mass", "length", "inertia", "com"),
    "actuator.bsa": ("kind", "stiffness", "spring_inertia", "motor_velocity_max"),
    "actuator.sea": ("kind", "stiffness", "motor_velocity_max"),
    "actuator.vsa": ("kind", "stiffness_min", "stiffness_max", "stiffness_rate_max", "motor_velocity_max"),
    "actuator.rigid": ("kind", "motor_velocity_max"),
    "problem": ("t_f", "modes", "objective", "target_speed", "durations", "free_durations", "min_duration",
                "t_f_bounds", "state_bounds"),
    "method": ("degree", "scheme", "intervals"),
    "solver": ("max_iter", "tol", "max_seconds"),
    "limits": ("clutch_torque", "brake_torque", "coupling_torque", "spring_torque", "spring_energy", "link_speed"),
    "simulate": ("controls", "constant", "switch_times", "friction"),
    "simulate.friction": ("torque_max", "t_separate", "t_connect", "engage", "advance"),
    "design": ("stiffness", "spring_inertia", "horizons", "target_speed", "pareto_points"),
    "robustness": ("mass", "inertia", "com", "stiffness", "spring_inertia", "x0_offset", "motor_lag", "noise",
                   "delay", "clutch_latency", "clutch_jitter", "torque_max", "samples", "seed", "one_factor", "oracle",
                   "controllers", "lqr_q", "lqr_r", "lqr_q_final"),
}
PRESETS = {"paper": b.paper_chain}
# the owner names the parameter objects use in their messages -> the file's tables and keys
_RELABEL = {"bsa.": "actuator.", "vsa.": "actuator.", "sea.": "actuator.", "rigid.": "actuator.",
            "clutch.": "simulate.friction."}


def _fmt(v: Any) -> str:
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:g}"
    return str(v)


def _relabel(msg: str) -> str:
    for owner, table in _RELABEL.items():
        if msg.startswith(owner):
            return table + msg[len(owner):]
    return msg


def _build(cls, **kwargs):
    """``cls(**kwargs)``; its ValueError becomes a ConfigError that names the file's key."""
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(_relabel(str(exc))) from None


def _number(owner: str, name: str, value, **bounds) -> None:
    """A finite number within bounds (``params._check``'s rules and messages), else ConfigError."""
    try:
        _check(owner, name, value, **bounds)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _table(data: dict, key: str, path: str, *, required: str | None = None) -> dict:
    v = data.get(key)
    label = f"{path}.{key}" if path else key
    if v is None:
        if required:
            raise ConfigError(f"{label}: missing; {required}")
        return {}
    if not isinstance(v, dict):
        raise ConfigError(f"{label} = {_fmt(v)}: must be a table")
    return v


def _check_keys(d: dict, path: str, schema: str | None = None) -> None:
    allowed = KEYS[path if schema is None else schema]
    for k in d:
        if k not in allowed:
            near = difflib.get_close_matches(k, allowed, n=1)
            hint = f"; did you mean '{near[0]}'?" if near else f"; allowed: {', '.join(allowed)}"
            raise ConfigError(f"{path + '.' if path else ''}{k}: unknown key{hint}")


def _given(d: dict, *keys: str, rename: dict[str, str] | None = None) -> dict:
    """The keys of ``d`` that are present (their defaults belong to the object they configure)."""
    rename = rename or {}
    return {rename.get(k, k): d[k] for k in keys if k in d}


def _list(d: dict, key: str, path: str) -> list | None:
    """``d[key]`` if it is a list, None if missing; the callers check the length (against the stages or inputs)."""
    v = d.get(key)
    if v is None:
        return None
    if not isinstance(v, list):
        raise ConfigError(f"{path}.{key} = {_fmt(v)}: must be a list")
    return v


def _str(d: dict, key: str, path: str, *, default: str | None = None, choices: tuple[str, ...] = ()) -> str:
    label = f"{path}.{key}" if path else key
    v = d.get(key, default)
    if v is None:
        raise ConfigError(f"{label}: missing")
    if not isinstance(v, str):
        raise ConfigError(f"{label} = {_fmt(v)}: must be a string")
    if choices and v not in choices:
        near = difflib.get_close_matches(v, choices, n=1)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        raise ConfigError(f"{label} = {_fmt(v)}: must be one of {', '.join(choices)}{hint}")
    return v


def _per_joint(d: dict, key: str, path: str, n: int, default: float) -> tuple:
    """One value for every joint, or one per joint (the parameter object checks each)."""
    v = d.get(key, default)
    vals = v if isinstance(v, list) else [v] * n
    if len(vals) != n:
        raise ConfigError(f"{path}.{key} has {len(vals)} entries: must be one number or one per joint ({n})")
    return tuple(vals)


def parse(data: dict, *, base_dir: Path | None = None) -> Experiment:
    """Validate a TOML-shaped dict into an Experiment; raises ConfigError naming the first problem."""
    if not isinstance(data, dict):
        raise ConfigError(f"file = {_fmt(data)}: must be a table")
    _check_keys(data, "")
    data = _absolute_urdf(data, base_dir)
    name = _str(data, "name", "", default="experiment")
    _str(data, "description", "", default="")
    chain = _chain(data)
    kind, actuator = _actuator(_table(data, "actuator", "", required='e.g. [actuator] kind = "bsa"'), chain.n)
    prob = _table(data, "problem", "", required="e.g. [problem] t_f = 0.2")
    _check_keys(prob, "problem")
    problem = _problem(prob, kind, chain.n)
    n_stages = len(problem["modes"]) if problem["modes"] else 1
    return Experiment(name=name, chain=chain, actuator=actuator, **problem,
                      limits=_limits(_table(data, "limits", ""), kind, chain.n),
                      method=_method(_table(data, "method", ""), n_stages),
                      ipopt=_solver(_table(data, "solver", "")),
                      simulate=_simulate(_table(data, "simulate", ""), kind, problem, base_dir),
                      design=_design(_table(data, "design", ""), kind),
                      robustness=_robustness(_table(data, "robustness", ""), kind), source=data)


def _limits(lim: dict, kind: str, n: int) -> Limits | None:
    """The [limits] table (each value one number for every joint, or one per joint)."""
    if not lim:
        return None
    _check_keys(lim, "limits")
    kw: dict[str, Any] = {}
    for key in KEYS["limits"]:
        if key in lim:
            v = lim[key]
            kw[key] = tuple(_per_joint(lim, key, "limits", n, 0.0)) if isinstance(v, list) else v
    both = kw.pop("clutch_torque", None)
    if both is not None:
        try:
            Limits(brake_torque=both)
        except (ValueError, TypeError) as exc:
            raise ConfigError(str(exc).replace("brake_torque", "clutch_torque")) from None
        for k in ("brake_torque", "coupling_torque"):
            if k in kw:
                raise ConfigError(f"limits.clutch_torque: sets brake_torque and coupling_torque; give it or {k}")
            kw[k] = both
    if kind != "bsa":
        for k in lim:  # as the file names them (clutch_torque, not the two kinds it sets)
            if k in ("clutch_torque", "brake_torque", "coupling_torque"):
                raise ConfigError(f"limits.{k}: only for the bsa actuator (the {kind} has no clutches)")
            if kind == "rigid" and k != "link_speed":
                raise ConfigError(f"limits.{k}: the rigid actuator has no spring")
    return _build(Limits, **kw)


MAX_PARETO_POINTS = 100


def _design(des: dict, kind: str) -> DesignStudy | None:
    """The [design] table: bounds of the designed parameters and the settings of the design studies."""
    if not des:
        return None
    _check_keys(des, "design")
    bounds = {k: _pair(des[k], f"design.{k}") for k in ("stiffness", "spring_inertia") if k in des}
    if not bounds:
        raise ConfigError("design: gives no parameter to design; add stiffness = [lo, hi] or spring_inertia = [lo, hi]")
    allowed = {"bsa": ("stiffness", "spring_inertia"), "sea": ("stiffness",)}.get(kind, ())
    for k in bounds:
        if k not in allowed:
            raise ConfigError(f"design.{k}: the {kind} actuator has no {k.replace('_', ' ')} to design")
    space = _build(b.DesignSpace, **bounds)
    kw: dict[str, Any] = {}
    horizons = _list(des, "horizons", "design")
    if horizons is not None:
        if not horizons:
            raise ConfigError("design.horizons: is empty; give the actuator map's t_f values, e.g. [0.1, 0.2]")
        for i, t in enumerate(horizons):
            _number("design", f"horizons[{i}]", t, low=0.0, high=MAX_T_F, unit="s")
            if i and not t > horizons[i - 1]:
                raise ConfigError(f"design.horizons[{i}] = {t:g}: must be > the one before ({horizons[i - 1]:g})")
        kw["horizons"] = tuple(float(t) for t in horizons)
    if "target_speed" in des:
        _number("design", "target_speed", des["target_speed"], low=0.0, unit="m/s")
        kw["target_speed"] = float(des["target_speed"])
    if "pareto_points" in des:
        v = des["pareto_points"]
        if isinstance(v, bool) or not isinstance(v, int) or not 2 <= v <= MAX_PARETO_POINTS:
            raise ConfigError(f"design.pareto_points = {_fmt(v)}: must be an integer in 2..{MAX_PARETO_POINTS}")
        kw["pareto_points"] = v
    return DesignStudy(space=space, **kw)


def _robustness(rob: dict, kind: str) -> RobustnessSpec | None:
    """The [robustness] table: the perturbations' distributions (``RobustnessSpec``)."""
    if not rob:
        return None
    _check_keys(rob, "robustness")
    if kind != "bsa":
        raise ConfigError(f"robustness: the study runs a bsa's plan and its clutch controllers, not a {kind}")
    return _build(RobustnessSpec, **_given(rob, *KEYS["robustness"]))


def _absolute_urdf(data: dict, base_dir: Path | None) -> dict:
    """The data with robot.urdf resolved against the experiment file's folder (workers re-read the source)."""
    robot = data.get("robot")
    if not isinstance(robot, dict) or not isinstance(robot.get("urdf"), str) or base_dir is None:
        return data
    path = Path(robot["urdf"])
    return {**data, "robot": {**robot, "urdf": str(path if path.is_absolute() else (base_dir / path).resolve())}}


def _urdf_chain(robot: dict, links_raw: Any, extra: dict) -> b.ChainParams:
    """The chain of [robot] urdf = "...", tcp_frame = "..." (``bistiff.model.urdf``)."""
    from bistiff.model.urdf import UrdfError, chain_from_urdf

    if links_raw is not None or "preset" in robot:
        raise ConfigError("robot.urdf: give either robot.urdf, robot.preset or [[links]] tables, not two of them")
    path = _str(robot, "urdf", "robot")
    frame = _str(robot, "tcp_frame", "robot", default="tcp")
    try:
        links = chain_from_urdf(path, frame).links
    except UrdfError as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith("robot.") else f"robot.urdf: {msg}") from None
    return _build(b.ChainParams, links=links, **extra)  # gravity: the file's, along the URDF's -z


def _chain(data: dict) -> b.ChainParams:
    robot, links_raw = _table(data, "robot", ""), data.get("links")
    _check_keys(robot, "robot")
    extra = _given(data, "gravity")
    if "urdf" in robot:
        return _urdf_chain(robot, links_raw, extra)
    if "tcp_frame" in robot:
        raise ConfigError("robot.tcp_frame: only with robot.urdf (the TOML chain's TCP is its last link's end)")
    if "preset" in robot:
        if links_raw is not None:
            raise ConfigError("robot.preset: give either robot.preset or [[links]] tables, not both")
        preset = _str(robot, "preset", "robot", choices=tuple(PRESETS))
        base = PRESETS[preset]()
        return _build(b.ChainParams, links=base.links, **extra)
    if not isinstance(links_raw, list) or not links_raw:
        raise ConfigError('links: missing or empty; give one [[links]] table per link, or robot.preset = "paper"')
    links = []
    for i, lk in enumerate(links_raw):
        if not isinstance(lk, dict):
            raise ConfigError(f"links[{i}] = {_fmt(lk)}: must be a table")
        _check_keys(lk, f"links[{i}]", "links")
        for key in ("mass", "length", "inertia"):
            if key not in lk:
                raise ConfigError(f"links[{i}].{key}: missing (a number)")
        links.append(_build(b.LinkParams, **_given(lk, *KEYS["links"]), label=f"links[{i}]"))
    return _build(b.ChainParams, links=tuple(links), **extra)


def _actuator(act: dict, n: int) -> tuple[str, ActuatorParams]:
    kind = _str(act, "kind", "actuator", choices=tuple(ACTUATORS))
    _check_keys(act, "actuator", f"actuator.{kind}")
    kw = _given(act, "motor_velocity_max", "stiffness_min", "stiffness_max", "stiffness_rate_max")
    if kind in ("bsa", "sea"):
        kw["stiffness"] = _per_joint(act, "stiffness", "actuator", n, PAPER_STIFFNESS)
    if kind == "bsa":
        kw["spring_inertia"] = _per_joint(act, "spring_inertia", "actuator", n, PAPER_SPRING_INERTIA)
    return kind, _build(ACTUATORS[kind], **kw)


def _modes(prob: dict, kind: str, n: int) -> tuple[Mode, ...] | None:
    names = _list(prob, "modes", "problem")
    if kind != "bsa":
        if names is not None:
            raise ConfigError(f"problem.modes: the {kind} actuator has no clutch modes; remove it")
        return None
    if not names:
        raise ConfigError('problem.modes: missing; the BSA needs a mode sequence, e.g. ["SEA-DEC", "DEC-SEA"]')
    modes: list[Mode] = []
    for i, m in enumerate(names):
        if not isinstance(m, str):
            raise ConfigError(f"problem.modes[{i}] = {_fmt(m)}: must be a mode name such as 'SEA-DEC'")
        try:
            modes.append(Mode.parse(m, n))
        except ValueError as exc:
            raise ConfigError(f"problem.modes[{i}]: {exc}") from None
        if i and modes[-1] == modes[-2]:
            raise ConfigError(f"problem.modes[{i}] = {_fmt(m)}: repeats the mode before it; merge the stages")
    return tuple(modes)


def _objective(prob: dict) -> MaxTcpSpeed | MinEffort:
    name = _str(prob, "objective", "problem", default="max_tcp_speed", choices=("max_tcp_speed", "min_effort"))
    if name == "min_effort":
        if "target_speed" not in prob:
            raise ConfigError("problem.target_speed: missing (a number in m/s) for objective = \"min_effort\"")
        return _build(MinEffort, target_speed=prob["target_speed"])
    if "target_speed" in prob:
        raise ConfigError("problem.target_speed: only for objective = \"min_effort\"")
    return MaxTcpSpeed()


def _pair(v, label: str) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2:
        raise ConfigError(f"{label} = {_fmt(v)}: must be [lo, hi]")
    for i, x in enumerate(v):
        _number("", f"{label}[{i}]", x)
    if not v[0] <= v[1]:
        raise ConfigError(f"{label} = [{v[0]:g}, {v[1]:g}]: lo must be <= hi")
    return float(v[0]), float(v[1])


def _problem(prob: dict, kind: str, n: int) -> dict:
    """The [problem] table as the Experiment's problem fields (checked by ``check_timing``)."""
    if "t_f" not in prob:
        raise ConfigError("problem.t_f: missing (a number in s)")
    modes = _modes(prob, kind, n)
    out: dict[str, Any] = {"t_f": prob["t_f"], "modes": modes, "objective": _objective(prob),
                           **_given(prob, "free_durations", "min_duration")}
    if not isinstance(out.get("free_durations", True), bool):
        raise ConfigError(f"problem.free_durations = {_fmt(out['free_durations'])}: must be true or false")
    durations = _list(prob, "durations", "problem")
    if durations is not None:
        out["durations"] = tuple(durations)
    bounds = _list(prob, "t_f_bounds", "problem")
    if bounds is not None:
        out["t_f_bounds"] = tuple(bounds)
    try:
        check_timing(n_stages=len(modes) if modes else 1, **{k: v for k, v in out.items()
                                                             if k not in ("modes", "objective")})
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if out.get("durations") is not None:
        out["durations"] = tuple(float(v) for v in out["durations"])
    if bounds is not None:
        out["t_f_bounds"] = (float(bounds[0]), float(bounds[1]))
    sb = prob.get("state_bounds")
    if sb is not None:
        if not isinstance(sb, dict):
            raise ConfigError(f"problem.state_bounds = {_fmt(sb)}: must be a table of name = [lo, hi]")
        out["state_bounds"] = {state: _pair(pair, f"problem.state_bounds.{state}") for state, pair in sb.items()}
    return out


def _method(meth: dict, n_stages: int) -> Collocation:
    _check_keys(meth, "method")
    kw = _given(meth, "degree", "scheme", "intervals")
    iv = kw.get("intervals", 30 if n_stages == 1 else [40, 20] if n_stages == 2 else 20)
    if isinstance(iv, list) and len(iv) != n_stages:
        raise ConfigError(f"method.intervals has {len(iv)} entries: must be one number or one per stage ({n_stages})")
    kw["intervals"] = tuple(iv) if isinstance(iv, list) else iv
    return _build(Collocation, **kw)


def _solver(solv: dict) -> IpoptOptions:
    _check_keys(solv, "solver")
    kw = _given(solv, "max_iter", "tol", "max_seconds", rename={"max_seconds": "max_cpu_time"})
    return _build(IpoptOptions, **kw)


def _simulate(sim: dict, kind: str, problem: dict, base_dir: Path | None) -> SimulateSpec:
    _check_keys(sim, "simulate")
    controls = _str(sim, "controls", "simulate", default="optimize")
    constant = None
    if controls == "constant":
        c = _list(sim, "constant", "simulate")
        if c is None:
            raise ConfigError('simulate.constant: missing (one value per input) for controls = "constant"')
        for i, x in enumerate(c):
            _number("simulate", f"constant[{i}]", x)
        constant = tuple(float(x) for x in c)
    elif controls != "optimize":
        path = Path(controls)
        controls = str(base_dir / path if not path.is_absolute() and base_dir is not None else path)
    modes, t_f = problem["modes"], problem["t_f"]
    switch_times = _switch_times(sim, kind, len(modes) if modes else 1, t_f)
    friction = None
    if "friction" in sim:
        fr = _table(sim, "friction", "simulate")
        _check_keys(fr, "simulate.friction")
        if kind != "bsa":
            raise ConfigError(f"simulate.friction: the frictional clutch model is for the bsa actuator, not {kind}")
        if "engage" in fr:
            _str(fr, "engage", "simulate.friction", choices=ENGAGE_READINGS)
        clutch = _build(b.ClutchParams, **_given(fr, "torque_max", "t_separate", "t_connect", "engage"))
        advance = fr.get("advance", 0.0)
        _number("simulate.friction", "advance", advance, low=0.0, strict=False, high=t_f, unit="s")
        friction = FrictionSpec(clutch=clutch, advance=float(advance))
    return SimulateSpec(controls=controls, constant=constant, switch_times=switch_times, friction=friction)


def _switch_times(sim: dict, kind: str, n_stages: int, t_f: float) -> tuple[float, ...] | None:
    raw = _list(sim, "switch_times", "simulate")
    if raw is None:
        return None
    if kind != "bsa":
        raise ConfigError(f"simulate.switch_times: the {kind} actuator has no clutches to switch")
    if len(raw) != n_stages:
        raise ConfigError(f"simulate.switch_times has {len(raw)} entries: must have one per mode ({n_stages}), "
                          "the first 0")
    for i, x in enumerate(raw):
        _number("simulate", f"switch_times[{i}]", x, low=0.0, strict=False, high=t_f, unit="s")
        if i == 0 and x != 0:
            raise ConfigError(f"simulate.switch_times[0] = {x:g}: must be 0 (the start of the first mode)")
        if i and not x > raw[i - 1]:
            raise ConfigError(f"simulate.switch_times[{i}] = {x:g}: must be > the one before ({raw[i - 1]:g})")
    return tuple(float(x) for x in raw)


def loads(text: str, *, base_dir: Path | None = None, name: str = "") -> Experiment:
    """An Experiment from TOML text.

    Relative paths are resolved against ``base_dir``; ``name`` (the file) prefixes the messages.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{name + ': ' if name else ''}malformed TOML: {exc}") from None
    return parse(data, base_dir=base_dir)


MAX_FILE_BYTES = 1_000_000  # an experiment file (the shipped ones are about 1 kB)


def load(path: str | Path) -> Experiment:
    """An Experiment from a TOML file."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES and path.is_file():
            raise ConfigError(f"{path}: {size / 1e6:.0f} MB; an experiment file is at most "
                              f"{MAX_FILE_BYTES / 1e6:.0f} MB (controls belong in a CSV file)")
        text = path.read_text(encoding="utf-8")
        if not any(ln.strip() and not ln.strip().startswith("#") for ln in text.splitlines()):
            raise ConfigError(f"{path}: is empty (comments at most); start from `bistiff experiments show sim1`")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a folder, not an experiment file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: is not UTF-8 text (byte {exc.start}); TOML files are UTF-8") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    return loads(text, base_dir=path.parent, name=str(path))


def shipped_files() -> dict[str, Path]:
    """The experiment files shipped with bistiff, by name (``sim1`` -> .../configs/sim1.toml)."""
    from importlib import resources

    root = resources.files("bistiff.experiments") / "configs"
    return {p.name.removesuffix(".toml"): Path(str(p)) for p in root.iterdir() if p.name.endswith(".toml")}


def shipped(name: str, *, intervals: int | tuple[int, ...] | None = None) -> Experiment:
    """A shipped experiment by name, on its own grid or on ``intervals``.

    The paper's simulations are defined in the shipped files and only there.
    """
    files = shipped_files()
    if name not in files:
        raise ConfigError(f"experiment {name!r}: not shipped; choose one of {', '.join(sorted(files))}")
    exp = load(files[name])
    return exp if intervals is None else exp.with_intervals(intervals)
