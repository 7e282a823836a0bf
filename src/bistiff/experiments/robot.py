"""The ``[robot]`` table and ``[[links]]``: the chain of an experiment (planar, or a spatial arm from URDF).

``robot.preset`` or ``[[links]]`` tables give a planar chain; ``robot.urdf`` (a path, relative to the file, or
``package://``) a chain read from URDF: planar when the file's moving joints are parallel, horizontal and hang
at q = 0 and no joint is chosen or locked, else spatial (``joints``, ``locked``; docs/spatial.md). ``q0`` and
``start`` give the start (``bistiff.experiments.start``); ``urdf_limits`` the file's limits that bound the plan
(``bistiff.experiments.urdf_limits``). Key by key: docs/experiment-files.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bistiff.errors import ConfigError
from bistiff.experiments.fields import as_list, build, check_keys, fmt, given, number, per_joint, string, table
from bistiff.model.spatial import SpatialChainParams
from bistiff.params import ChainParams, LinkParams, paper_chain

__all__ = ["PRESETS", "SPATIAL_KEYS", "ROBOT_KEYS", "LINK_KEYS", "chain_of", "start_of", "absolute_urdf"]

PRESETS = {"paper": paper_chain}
ROBOT_KEYS = ("preset", "urdf", "tcp_frame", "joints", "locked", "q0", "start", "urdf_limits")
LINK_KEYS = ("mass", "length", "inertia", "com")


def start_of(robot: dict, chain: ChainParams | SpatialChainParams) -> dict:
    """robot.q0 (one angle per actuated joint, rad) and robot.start ("rest" or "equilibrium")."""
    from bistiff.experiments.start import START_READINGS

    out: dict[str, Any] = {}
    if "q0" in robot:
        q0 = per_joint(robot, "q0", "robot", chain.n, 0.0)
        for i, v in enumerate(q0):
            number("robot", f"q0[{i}]", v, unit="rad")
        out["q0"] = tuple(float(v) for v in q0)
    if "start" in robot:
        out["start"] = string(robot, "start", "robot", choices=START_READINGS)
    return out


def absolute_urdf(data: dict, base_dir: Path | None) -> dict:
    """The data with robot.urdf resolved against the experiment file's folder (workers re-read the source)."""
    robot = data.get("robot")
    if not isinstance(robot, dict) or not isinstance(robot.get("urdf"), str) or base_dir is None:
        return data
    if robot["urdf"].startswith("package://"):
        return data
    path = Path(robot["urdf"])
    return {**data, "robot": {**robot, "urdf": str(path if path.is_absolute() else (base_dir / path).resolve())}}


SPATIAL_KEYS = ("joints", "locked")


def _urdf_chain(robot: dict, links_raw: Any, extra: dict) -> ChainParams | SpatialChainParams:
    """The chain of [robot] urdf = "...", tcp_frame = "..." (``bistiff.model.urdf``, ``bistiff.model.urdf_spatial``).

    Planar when the file's moving joints are parallel, horizontal and hang at q = 0 and no joint is chosen or
    locked (the planar reader: 2-D files and figures); else spatial (any axes; ``joints``, ``locked``).
    """
    from bistiff.model.urdf import PlanarGeometryError, UrdfError, chain_from_urdf, resolve_package
    from bistiff.model.urdf_spatial import spatial_from_urdf

    if links_raw is not None or "preset" in robot:
        raise ConfigError("robot.urdf: give either robot.urdf, robot.preset or [[links]] tables, not two of them")
    path = string(robot, "urdf", "robot")
    frame = string(robot, "tcp_frame", "robot", default="tcp")
    try:
        if path.startswith("package://"):
            path = str(resolve_package(path))
        if not any(k in robot for k in SPATIAL_KEYS):
            try:
                links = chain_from_urdf(path, frame).links
                return build(ChainParams, links=links, **extra)  # gravity: the file's, along the URDF's -z
            except PlanarGeometryError:
                pass  # not planar: the spatial reader's
        if "gravity" in extra:
            raise ConfigError("gravity: a spatial arm's gravity is the URDF's (along its -z); remove the key")
        joints = as_list(robot, "joints", "robot")
        for i, j in enumerate(joints or []):
            if not isinstance(j, str):
                raise ConfigError(f"robot.joints[{i}] = {fmt(j)}: must be a joint's name")
        locked = robot.get("locked", {})
        if not isinstance(locked, dict):
            raise ConfigError(f"robot.locked = {fmt(locked)}: must be a table of joint name = value")
        for name, value in locked.items():
            number("robot.locked", name, value, unit="rad or m")
        return spatial_from_urdf(path, frame, joints=joints, locked={k: float(v) for k, v in locked.items()})
    except UrdfError as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith("robot.") else f"robot.urdf: {msg}") from None


def chain_of(data: dict) -> ChainParams | SpatialChainParams:
    """The experiment's chain: robot.preset, robot.urdf or [[links]] (module docstring)."""
    robot, links_raw = table(data, "robot", ""), data.get("links")
    check_keys(robot, "robot", ROBOT_KEYS)
    extra = given(data, "gravity")
    if "urdf" in robot:
        return _urdf_chain(robot, links_raw, extra)
    for key in ("tcp_frame", *SPATIAL_KEYS, "urdf_limits"):
        if key in robot:
            raise ConfigError(f"robot.{key}: only with robot.urdf (the TOML chain's joints are its links')")
    if "preset" in robot:
        if links_raw is not None:
            raise ConfigError("robot.preset: give either robot.preset or [[links]] tables, not both")
        preset = string(robot, "preset", "robot", choices=tuple(PRESETS))
        base = PRESETS[preset]()
        return build(ChainParams, links=base.links, **extra)
    if not isinstance(links_raw, list) or not links_raw:
        raise ConfigError('links: missing or empty; give one [[links]] table per link, or robot.preset = "paper"')
    links = []
    for i, lk in enumerate(links_raw):
        if not isinstance(lk, dict):
            raise ConfigError(f"links[{i}] = {fmt(lk)}: must be a table")
        check_keys(lk, f"links[{i}]", LINK_KEYS)
        for key in ("mass", "length", "inertia"):
            if key not in lk:
                raise ConfigError(f"links[{i}].{key}: missing (a number)")
        links.append(build(LinkParams, **given(lk, *LINK_KEYS), label=f"links[{i}]"))
    return build(ChainParams, links=tuple(links), **extra)
