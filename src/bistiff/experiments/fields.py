"""Reading an experiment file's fields: the helpers every table's reader uses (the loader's, the studies').

Each raises ``ConfigError`` naming the file's key, the value and what is allowed.
"""

from __future__ import annotations

import difflib
import math
from typing import Any

from bistiff.errors import ConfigError
from bistiff.params import check_number

__all__ = ["fmt", "relabel", "build", "number", "table", "check_keys", "given", "as_list", "string", "per_joint",
           "pair", "study_table"]

# the owner names the parameter objects use in their messages -> the file's tables and keys
_RELABEL = {"bsa.": "actuator.", "vsa.": "actuator.", "sea.": "actuator.", "rigid.": "actuator.",
            "clutch.": "simulate.friction."}


def fmt(v: Any) -> str:
    """A value as a message shows it."""
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:g}"
    return str(v)


def relabel(msg: str) -> str:
    """A parameter object's message with its owner's name replaced by the file's table."""
    for owner, path in _RELABEL.items():
        if msg.startswith(owner):
            return path + msg[len(owner):]
    return msg


def build(cls, **kwargs):
    """``cls(**kwargs)``; its ValueError becomes a ConfigError that names the file's key."""
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(relabel(str(exc))) from None


def number(owner: str, name: str, value, **bounds) -> None:
    """A finite number within bounds (``params.check_number``'s rules and messages), else ConfigError."""
    try:
        check_number(owner, name, value, **bounds)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def table(data: dict, key: str, path: str, *, required: str | None = None) -> dict:
    """``data[key]`` if it is a table, {} if missing (or ConfigError with ``required``'s hint)."""
    v = data.get(key)
    label = f"{path}.{key}" if path else key
    if v is None:
        if required:
            raise ConfigError(f"{label}: missing; {required}")
        return {}
    if not isinstance(v, dict):
        raise ConfigError(f"{label} = {fmt(v)}: must be a table")
    return v


def check_keys(d: dict, path: str, allowed: tuple[str, ...]) -> None:
    """ConfigError naming the first key of ``d`` not in ``allowed`` (with a "did you mean" hint)."""
    for k in d:
        if k not in allowed:
            near = difflib.get_close_matches(k, allowed, n=1)
            hint = f"; did you mean '{near[0]}'?" if near else f"; allowed: {', '.join(allowed)}"
            raise ConfigError(f"{path + '.' if path else ''}{k}: unknown key{hint}")


def given(d: dict, *keys: str, rename: dict[str, str] | None = None) -> dict:
    """The keys of ``d`` that are present (their defaults belong to the object they configure)."""
    rename = rename or {}
    return {rename.get(k, k): d[k] for k in keys if k in d}


def as_list(d: dict, key: str, path: str) -> list | None:
    """``d[key]`` if it is a list, None if missing; the callers check the length (against the stages or inputs)."""
    v = d.get(key)
    if v is None:
        return None
    if not isinstance(v, list):
        raise ConfigError(f"{path}.{key} = {fmt(v)}: must be a list")
    return v


def string(d: dict, key: str, path: str, *, default: str | None = None, choices: tuple[str, ...] = ()) -> str:
    """``d[key]`` as a string (one of ``choices`` when given), else ConfigError."""
    label = f"{path}.{key}" if path else key
    v = d.get(key, default)
    if v is None:
        raise ConfigError(f"{label}: missing")
    if not isinstance(v, str):
        raise ConfigError(f"{label} = {fmt(v)}: must be a string")
    if choices and v not in choices:
        near = difflib.get_close_matches(v, choices, n=1)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        raise ConfigError(f"{label} = {fmt(v)}: must be one of {', '.join(choices)}{hint}")
    return v


def per_joint(d: dict, key: str, path: str, n: int, default: float) -> tuple:
    """One value for every joint, or one per joint (the parameter object checks each)."""
    v = d.get(key, default)
    vals = v if isinstance(v, list) else [v] * n
    if len(vals) != n:
        raise ConfigError(f"{path}.{key} has {len(vals)} entries: must be one number or one per joint ({n})")
    return tuple(vals)


def pair(v, label: str) -> tuple[float, float]:
    """``[lo, hi]`` with lo <= hi, both finite numbers, else ConfigError."""
    if not isinstance(v, list) or len(v) != 2:
        raise ConfigError(f"{label} = {fmt(v)}: must be [lo, hi]")
    for i, x in enumerate(v):
        number("", f"{label}[{i}]", x)
    if not v[0] <= v[1]:
        raise ConfigError(f"{label} = [{v[0]:g}, {v[1]:g}]: lo must be <= hi")
    return float(v[0]), float(v[1])


def study_table(data: dict, name: str, keys: tuple[str, ...], example: str) -> dict:
    """A study's own table of an experiment file's data, present and with only its ``keys``; else ConfigError.

    ``example``: what the message suggests the table holds.
    """
    d = table(data, name, "")
    if not d:
        raise ConfigError(f"{name}: missing; add a [{name}] table ({example})")
    check_keys(d, name, keys)
    return d
