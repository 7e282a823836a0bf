"""Experiments described in TOML files: the loader and the typed, validated ``Experiment``.

The loader checks the file's shape (known keys, with a "did you mean" hint; tables, lists and their
lengths) and hands every value to the parameter object that owns it (``LinkParams``, ``BsaParams``,
``Collocation``, ``IpoptOptions``, ...). Defaults and range checks live in those objects only; their
messages name the file's key (``links[1].mass = -4.6: must be > 0 kg``). Every problem raises
``ConfigError`` (a ``ValueError``), which the CLI reports in one line (exit code 2).

The file layout, key by key, is in docs/experiment-files.md (and ``bistiff experiments show sim1``).
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from bistiff.errors import expect
from bistiff.experiments.experiment import ACTUATORS, ActuatorParams, ConfigError, Experiment
from bistiff.experiments.fields import as_list, build, check_keys, fmt, given, number, pair, per_joint, string, table
from bistiff.experiments.robot import LINK_KEYS, ROBOT_KEYS, absolute_urdf, chain_of, start_of
from bistiff.experiments.simulate_table import KEYS as SIMULATE_KEYS
from bistiff.experiments.simulate_table import FrictionSpec, SimulateSpec, simulate_spec
from bistiff.files import read_limited, regular_file
from bistiff.hybrid.modes import Mode
from bistiff.model.spatial import SpatialChainParams
from bistiff.ocp.objectives import MaxTcpSpeed, MaxTcpVelocity, MaxThrowDistance, MinEffort
from bistiff.ocp.problem import Collocation, IpoptOptions, Limits, check_timing
from bistiff.params import PAPER_SPRING_INERTIA, PAPER_STIFFNESS, ActuatorKind

__all__ = ["ConfigError", "Experiment", "SimulateSpec", "FrictionSpec", "KEYS", "STUDY_TABLES", "load", "loads",
           "simulate_spec", "parse", "shipped", "shipped_files"]

#: Every key the loader accepts, per table ("actuator.bsa": the actuator table when kind = "bsa").
KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "description", "gravity", "robot", "links", "actuator", "problem", "limits", "method", "solver",
         "simulate", "design", "robustness", "identify"),
    "robot": ROBOT_KEYS,
    "links": LINK_KEYS,
    "actuator.bsa": ("kind", "stiffness", "spring_inertia", "motor_velocity_max", "motor_lag", "clutch_latency"),
    "actuator.sea": ("kind", "stiffness", "motor_velocity_max", "motor_lag"),
    "actuator.vsa": ("kind", "stiffness_min", "stiffness_max", "stiffness_rate_max", "motor_velocity_max"),
    "actuator.rigid": ("kind", "motor_velocity_max"),
    "problem": ("t_f", "modes", "objective", "target_speed", "direction", "landing_height", "durations",
                "free_durations", "min_duration", "t_f_bounds", "state_bounds", "multistart"),
    "method": ("degree", "scheme", "intervals"),
    "solver": ("max_iter", "tol", "max_seconds"),
    "limits": ("clutch_torque", "brake_torque", "coupling_torque", "spring_torque", "spring_energy", "link_speed",
               "positive_work"),
    **SIMULATE_KEYS,
}
#: The studies' own tables: each is read and checked by the study that uses it (``bistiff.design.table``,
#: ``bistiff.robustness.spec``, ``bistiff.identify.spec``); ``bistiff check`` checks them all. The loader only
#: requires them to be tables.
STUDY_TABLES = ("design", "robustness", "identify")


def _check_keys(d: dict, path: str, schema: str | None = None) -> None:
    check_keys(d, path, KEYS[path if schema is None else schema])


def parse(data: dict, *, base_dir: Path | None = None) -> Experiment:
    """Validate a TOML-shaped dict into an Experiment; raises ConfigError naming the first problem."""
    if not isinstance(data, dict):
        raise ConfigError(f"file = {fmt(data)}: must be a table")
    _check_keys(data, "")
    data = absolute_urdf(data, base_dir)
    name = string(data, "name", "", default="experiment")
    string(data, "description", "", default="")
    chain = chain_of(data)
    act = table(data, "actuator", "", required='e.g. [actuator] kind = "bsa"')
    kind, actuator = _actuator(act, chain.n)
    prob = table(data, "problem", "", required="e.g. [problem] t_f = 0.2")
    _check_keys(prob, "problem")
    problem = _problem(prob, kind, chain.n)
    n_stages = len(problem["modes"]) if problem["modes"] else 1
    for study_table in (*STUDY_TABLES, "simulate"):  # read by the commands that use them; here only their shape
        table(data, study_table, "")
    limits = _limits(table(data, "limits", ""), kind, chain.n)
    start = start_of(table(data, "robot", ""), chain)
    if isinstance(chain, SpatialChainParams):
        from bistiff.experiments.urdf_limits import apply_urdf_limits

        actuator, problem, limits = apply_urdf_limits(table(data, "robot", ""), chain, kind, act, actuator, problem,
                                                      limits)
    return Experiment(name=name, chain=chain, actuator=actuator, **problem, **start, limits=limits,
                      **_plant_timing(act, problem["t_f"]),
                      method=_method(table(data, "method", ""), n_stages),
                      ipopt=_solver(table(data, "solver", "")), source=data, base_dir=base_dir)


def _limits(lim: dict, kind: str, n: int) -> Limits | None:
    """The [limits] table (each value one number for every joint, or one per joint)."""
    if not lim:
        return None
    _check_keys(lim, "limits")
    kw: dict[str, Any] = {}
    for key in KEYS["limits"]:
        if key in lim:
            v = lim[key]
            kw[key] = tuple(per_joint(lim, key, "limits", n, 0.0)) if isinstance(v, list) else v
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
    if kind != ActuatorKind.BSA:
        for k in lim:  # as the file names them (clutch_torque, not the two kinds it sets)
            if k in ("clutch_torque", "brake_torque", "coupling_torque"):
                raise ConfigError(f"limits.{k}: only for the bsa actuator (the {kind} has no clutches)")
            if kind == ActuatorKind.RIGID and k not in ("link_speed", "positive_work"):
                raise ConfigError(f"limits.{k}: the rigid actuator has no spring")
    return build(Limits, **kw)


def _actuator(act: dict, n: int) -> tuple[str, ActuatorParams]:
    kind = ActuatorKind(string(act, "kind", "actuator", choices=tuple(ACTUATORS)))
    _check_keys(act, "actuator", f"actuator.{kind}")
    kw = given(act, "motor_velocity_max", "stiffness_min", "stiffness_max", "stiffness_rate_max")
    if kind in (ActuatorKind.BSA, ActuatorKind.SEA):
        kw["stiffness"] = per_joint(act, "stiffness", "actuator", n, PAPER_STIFFNESS)
    if kind == ActuatorKind.BSA:
        kw["spring_inertia"] = per_joint(act, "spring_inertia", "actuator", n, PAPER_SPRING_INERTIA)
    return kind, build(ACTUATORS[kind], **kw)


def _plant_timing(act: dict, t_f: float) -> dict[str, Any]:
    """``[actuator] motor_lag`` and ``clutch_latency`` (s; 0 when absent): the plant as it is, planned for."""
    out = {}
    for key, high in (("motor_lag", 1.0), ("clutch_latency", t_f)):
        if key in act:
            number("actuator", key, act[key], low=0.0, strict=False, high=high, unit="s")
            out[key] = float(act[key])
    return out


def _modes(prob: dict, kind: str, n: int) -> tuple[Mode, ...] | None:
    names = as_list(prob, "modes", "problem")
    if kind != ActuatorKind.BSA:
        if names is not None:
            raise ConfigError(f"problem.modes: the {kind} actuator has no clutch modes; remove it")
        return None
    if not names:
        raise ConfigError('problem.modes: missing; the BSA needs a mode sequence, e.g. ["SEA-DEC", "DEC-SEA"]')
    modes: list[Mode] = []
    for i, m in enumerate(names):
        if not isinstance(m, str):
            raise ConfigError(f"problem.modes[{i}] = {fmt(m)}: must be a mode name such as 'SEA-DEC'")
        try:
            modes.append(Mode.parse(m, n))
        except ValueError as exc:
            raise ConfigError(f"problem.modes[{i}]: {exc}") from None
        if i and modes[-1] == modes[-2]:
            raise ConfigError(f"problem.modes[{i}] = {fmt(m)}: repeats the mode before it; merge the stages")
    return tuple(modes)


OBJECTIVES = ("max_tcp_speed", "min_effort", "max_tcp_velocity", "max_throw_distance")


def _objective(prob: dict) -> MaxTcpSpeed | MinEffort | MaxTcpVelocity | MaxThrowDistance:
    name = string(prob, "objective", "problem", default="max_tcp_speed", choices=OBJECTIVES)
    for key, owner in (("direction", "max_tcp_velocity"), ("landing_height", "max_throw_distance")):
        if key in prob and name != owner:
            raise ConfigError(f"problem.{key}: only for objective = \"{owner}\"")
    if name == "max_tcp_velocity":
        direction = as_list(prob, "direction", "problem")
        if direction is None:
            raise ConfigError("problem.direction: missing (a vector [x, y] or [x, y, z]) for objective = "
                              "\"max_tcp_velocity\"")
        for i, v in enumerate(direction):
            number("problem", f"direction[{i}]", v)
        return build(MaxTcpVelocity, direction=tuple(float(v) for v in direction))
    if name == "max_throw_distance":
        return build(MaxThrowDistance, **given(prob, "landing_height"))
    if name == "min_effort":
        if "target_speed" not in prob:
            raise ConfigError("problem.target_speed: missing (a number in m/s) for objective = \"min_effort\"")
        return build(MinEffort, target_speed=prob["target_speed"])
    if "target_speed" in prob:
        raise ConfigError("problem.target_speed: only for objective = \"min_effort\"")
    return MaxTcpSpeed()


def _problem(prob: dict, kind: str, n: int) -> dict:
    """The [problem] table as the Experiment's problem fields (checked by ``check_timing``)."""
    if "t_f" not in prob:
        raise ConfigError("problem.t_f: missing (a number in s)")
    modes = _modes(prob, kind, n)
    out: dict[str, Any] = {"t_f": prob["t_f"], "modes": modes, "objective": _objective(prob),
                           **given(prob, "free_durations", "min_duration")}
    for key in ("free_durations", "multistart"):
        if not isinstance(prob.get(key, True), bool):
            raise ConfigError(f"problem.{key} = {fmt(prob[key])}: must be true or false")
    durations = as_list(prob, "durations", "problem")
    if durations is not None:
        out["durations"] = tuple(durations)
    bounds = as_list(prob, "t_f_bounds", "problem")
    if bounds is not None:
        out["t_f_bounds"] = tuple(bounds)
    try:
        check_timing(n_stages=len(modes) if modes else 1, **{k: v for k, v in out.items()
                                                             if k not in ("modes", "objective")})
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if "multistart" in prob:
        out["multistart"] = prob["multistart"]
    if out.get("durations") is not None:
        out["durations"] = tuple(float(v) for v in out["durations"])
    if bounds is not None:
        out["t_f_bounds"] = (float(bounds[0]), float(bounds[1]))
    sb = prob.get("state_bounds")
    if sb is not None:
        if not isinstance(sb, dict):
            raise ConfigError(f"problem.state_bounds = {fmt(sb)}: must be a table of name = [lo, hi]")
        out["state_bounds"] = {state: pair(lo_hi, f"problem.state_bounds.{state}") for state, lo_hi in sb.items()}
    return out


def _method(meth: dict, n_stages: int) -> Collocation:
    _check_keys(meth, "method")
    kw = given(meth, "degree", "scheme", "intervals")
    iv = kw.get("intervals", 30 if n_stages == 1 else [40, 20] if n_stages == 2 else 20)
    if isinstance(iv, list) and len(iv) != n_stages:
        raise ConfigError(f"method.intervals has {len(iv)} entries: must be one number or one per stage ({n_stages})")
    kw["intervals"] = tuple(iv) if isinstance(iv, list) else iv
    return build(Collocation, **kw)


def _solver(solv: dict) -> IpoptOptions:
    _check_keys(solv, "solver")
    kw = given(solv, "max_iter", "tol", "max_seconds", rename={"max_seconds": "max_cpu_time"})
    return build(IpoptOptions, **kw)


def loads(text: str, *, base_dir: Path | None = None, name: str = "") -> Experiment:
    """An Experiment from TOML text.

    Relative paths are resolved against ``base_dir``; ``name`` (the file) prefixes the messages.
    """
    expect("text", text, str, "the text of a TOML file (to read a file: load(path))")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{name + ': ' if name else ''}malformed TOML: {exc}") from None
    return parse(data, base_dir=base_dir)


MAX_FILE_BYTES = 1_000_000  # an experiment file (the shipped ones are about 1 kB)


def load(path: str | Path) -> Experiment:
    """An Experiment from a TOML file."""
    expect("path", path, (str, Path), "a file name or Path")
    path = Path(path)
    try:
        if path.is_dir():
            raise ConfigError(f"{path}: is a folder, not an experiment file")
        regular_file(path, "experiment")
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ConfigError(f"{path}: {size / 1e6:.0f} MB; an experiment file is at most "
                              f"{MAX_FILE_BYTES / 1e6:.0f} MB (controls belong in a CSV file)")
        text = read_limited(path, "experiment", MAX_FILE_BYTES).decode("utf-8-sig")  # a byte order mark is fine
        if not any(ln.strip() and not ln.strip().startswith("#") for ln in text.splitlines()):
            raise ConfigError(f"{path}: is empty (comments at most); start from `bistiff experiments show sim1`")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: is not UTF-8 text (byte {exc.start}); TOML files are UTF-8") from None
    except ConfigError:
        raise
    except ValueError as exc:  # not a regular file, larger than the limit
        raise ConfigError(str(exc).removeprefix("experiment: ")) from None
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
