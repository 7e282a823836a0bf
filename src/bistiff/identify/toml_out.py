"""``identified.toml``: the experiment file with the identified values, runnable by ``bistiff run``.

The chain becomes its own ``[[links]]`` tables (a ``preset`` base is replaced), the actuator's per-joint
stiffness and spring inertia lists; the ``[identify]`` table is dropped (its paths are the original file's).
A small writer of the TOML subset experiment files use: tables, arrays of tables, inline tables, strings,
booleans, numbers (to 17 digits) and arrays of them.
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np

from bistiff.experiments.experiment import Experiment

__all__ = ["identified_toml", "dumps"]


def _value(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            raise ValueError(f"TOML has no {v}")
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"TOML: cannot write {type(v).__name__}")


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _table(lines: list[str], path: str, d: dict) -> None:
    scalars = {k: v for k, v in d.items() if not isinstance(v, dict) and not _array_of_tables(v)}
    if path:
        lines.append(f"\n[{path}]")
    lines += [f"{_key(k)} = {_value(v)}" for k, v in scalars.items()]
    for k, v in d.items():
        sub = f"{path}.{_key(k)}" if path else _key(k)
        if isinstance(v, dict):
            _table(lines, sub, v)
        elif _array_of_tables(v):
            for item in v:
                lines.append(f"\n[[{sub}]]")
                lines += [f"{_key(a)} = {_value(b)}" for a, b in item.items()]


def _array_of_tables(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def dumps(data: dict, header: list[str] = ()) -> str:  # type: ignore[assignment]
    """``data`` as TOML, after the ``header`` comment lines."""
    lines = [f"# {h}" for h in header]
    _table(lines, "", data)
    return "\n".join(lines).lstrip("\n") + "\n"


def identified_toml(exp: Experiment, values: dict[str, float], hidden: set[str]) -> str:
    """The experiment with the identified values (module docstring); ``hidden``: those not identified."""
    data = copy.deepcopy(exp.source)
    data.pop("identify", None)
    robot = data.setdefault("robot", {})
    robot.pop("preset", None)
    if not robot:
        data.pop("robot")
    lengths = [float(lk.length) for lk in getattr(exp.chain, "links", ())]
    data["links"] = [{"mass": values[f"mass{i + 1}"], "length": length, "inertia": values[f"inertia{i + 1}"],
                      "com": values[f"com{i + 1}"]} for i, length in enumerate(lengths)]
    act = data.setdefault("actuator", {})
    n = exp.chain.n
    act["stiffness"] = [values[f"stiffness{i + 1}"] for i in range(n)]
    act["spring_inertia"] = [values[f"spring_inertia{i + 1}"] for i in range(n)]
    for key in ("motor_lag", "clutch_latency"):  # the plan is made for them (bistiff run, simulate)
        act.pop(key, None)
        if values[key] > 0:
            act[key] = values[key]
    header = [f"{exp.name}, identified by bistiff identify (identification.json has the estimates, their intervals "
              "and the recordings).",
              f"The motor lag ({values['motor_lag'] * 1e3:.3f} ms) and the clutch latency "
              f"({values['clutch_latency'] * 1e3:.3f} ms) are the plant's: bistiff run plans for them."]
    if hidden:
        header.append(f"Not identified from the recordings: {', '.join(sorted(hidden))}; written at the fit's "
                      "representative values (their ratios are identified, their scale is the nominal's).")
    return dumps(data, header)
