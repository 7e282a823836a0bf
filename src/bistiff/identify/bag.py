"""ROS 2 bags as recordings: a mapping of topics and joint names to the columns of a recording.

    [identify.bag]
    joint_states = "/joint_states"          # sensor_msgs/JointState: the sample times (header stamps)
    columns = {q1 = "link1", q2 = "link2", theta1 = "motor1", theta2 = "motor2"}
    motor_commands = "/motor_commands"      # std_msgs/Float64MultiArray: u1..un
    clutch_commands = "/clutch_commands"    # std_msgs/String: a mode name (SEA-DEC)

A column names the joint whose value it takes from each JointState message: ``q*``, ``theta*``, ``psi*`` its
position, ``dq*``, ``dtheta*``, ``dpsi*`` its velocity, ``tau_spring*`` its effort. The samples are the
JointState messages' stamps; the commands are held from their stamp (the bag's receive time) to the next, and a
sample before the first motor or clutch command is an error. Bags are read with ``rosbags`` (sqlite3 ``.db3``
and ``.mcap`` storage, a bag folder or its file).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bistiff.errors import ConfigError
from bistiff.experiments.fields import fmt
from bistiff.hybrid.modes import Mode
from bistiff.identify.recording import CHANNELS, Recording

__all__ = ["BAG_KEYS", "BagMapping", "bag_mapping", "is_bag", "read_bag"]

BAG_KEYS = ("joint_states", "columns", "motor_commands", "clutch_commands")
FIELD = {"q": "position", "theta": "position", "psi": "position", "dq": "velocity", "dtheta": "velocity",
         "dpsi": "velocity", "tau_spring": "effort"}


class BagMapping:
    """The ``[identify.bag]`` table, read (module docstring)."""

    def __init__(self, joint_states: str, columns: dict[str, str], motor_commands: str, clutch_commands: str):
        self.joint_states, self.columns = joint_states, columns
        self.motor_commands, self.clutch_commands = motor_commands, clutch_commands


def bag_mapping(table: dict, n: int) -> BagMapping:
    """The mapping of an ``[identify.bag]`` table for a robot of n joints; ConfigError naming the key."""
    for k in table:
        if k not in BAG_KEYS:
            raise ConfigError(f"identify.bag.{k}: unknown key; the table has {', '.join(BAG_KEYS)}")
    for k in ("joint_states", "motor_commands", "clutch_commands"):
        if not isinstance(table.get(k), str) or not table[k].startswith("/"):
            raise ConfigError(f"identify.bag.{k} = {fmt(table.get(k))}: give the topic's name, e.g. \"/{k}\"")
    columns = table.get("columns")
    if not isinstance(columns, dict) or not columns:
        raise ConfigError('identify.bag.columns: map columns to joint names, e.g. {q1 = "link1", theta1 = "motor1"}')
    for col, joint in columns.items():
        base = col.rstrip("0123456789")
        if base not in CHANNELS or col == base or not 1 <= int(col[len(base):]) <= n:
            raise ConfigError(f"identify.bag.columns.{col}: not a measured column of a {n}-joint robot "
                              f"({', '.join(f'{c}1..{n}' for c in CHANNELS)})")
        if not isinstance(joint, str):
            raise ConfigError(f"identify.bag.columns.{col} = {fmt(joint)}: a joint name of the JointState topic")
    return BagMapping(table["joint_states"], dict(columns), table["motor_commands"], table["clutch_commands"])


def is_bag(path: Path) -> bool:
    """A ROS 2 bag: a folder with metadata.yaml, or a .db3 / .mcap file."""
    return path.suffix in (".db3", ".mcap") or (path.is_dir() and (path / "metadata.yaml").is_file())


def _messages(reader: Any, topic: str, name: str) -> list[tuple[float, Any]]:
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        have = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
        raise ConfigError(f"{name}: no topic {topic} in the bag (its topics: {have})")
    return [(ts * 1e-9, reader.deserialize(raw, conn.msgtype)) for conn, ts, raw in reader.messages(connections=conns)]


def _held(name: str, what: str, times: np.ndarray, stamps: np.ndarray, values: list) -> list:
    """The latest value at or before each time (zero-order hold)."""
    idx = np.searchsorted(stamps, times + 1e-12, side="right") - 1
    if idx.size and idx[0] < 0:
        raise ConfigError(f"{name}: the first sample ({times[0]:.6f} s) comes before the first {what}")
    return [values[i] for i in idx]


def read_bag(path: str | Path, n: int, mapping: BagMapping) -> Recording:
    """A recording from a ROS 2 bag (module docstring)."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    name = path.name
    if not path.exists():
        raise ConfigError(f"{path}: no such bag")
    bag = path.parent if path.is_file() and (path.parent / "metadata.yaml").is_file() else path
    try:
        with AnyReader([bag]) as reader:
            states = _messages(reader, mapping.joint_states, name)
            motors = _messages(reader, mapping.motor_commands, name)
            clutches = _messages(reader, mapping.clutch_commands, name)
    except ConfigError:
        raise
    except Exception as exc:  # rosbags' own errors: not a bag, a broken one  # noqa: BLE001
        raise ConfigError(f"{name}: not a readable ROS 2 bag ({type(exc).__name__}: {exc})") from None
    if len(states) < 2:
        raise ConfigError(f"{name}: {len(states)} message(s) on {mapping.joint_states}: a recording needs two")
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in states])
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise ConfigError(f"{name}: {mapping.joint_states} message {int(bad[0]) + 2}: its stamp does not increase")
    measured = {}
    for col, joint in mapping.columns.items():
        field = FIELD[col.rstrip("0123456789")]
        vals = []
        for k, (_, m) in enumerate(states):
            names = list(m.name)
            if joint not in names:
                raise ConfigError(f"{name}: {mapping.joint_states} message {k + 1} has no joint {joint!r} "
                                  f"(column {col}; its joints: {', '.join(names)})")
            data = getattr(m, field)
            if len(data) != len(names):
                raise ConfigError(f"{name}: {mapping.joint_states} message {k + 1} has no {field} (column {col})")
            vals.append(float(data[names.index(joint)]))
        measured[col] = np.array(vals)
        if not np.all(np.isfinite(measured[col])):
            k = int(np.flatnonzero(~np.isfinite(measured[col]))[0])
            raise ConfigError(f"{name}: {mapping.joint_states} message {k + 1}, column {col}: {measured[col][k]}")
    u_stamps = np.array([s for s, _ in motors])
    u_vals = [np.asarray(m.data, float) for _, m in motors]
    for k, v in enumerate(u_vals):
        if v.size != n or not np.all(np.isfinite(v)):
            raise ConfigError(f"{name}: {mapping.motor_commands} message {k + 1}: {v.size} values, need {n} finite")
    c_stamps = np.array([s for s, _ in clutches])
    modes = []
    for k, (_, m) in enumerate(clutches):
        try:
            modes.append(Mode.parse(str(m.data), n))
        except ValueError as exc:
            raise ConfigError(f"{name}: {mapping.clutch_commands} message {k + 1}: {exc}") from None
    u = np.array(_held(name, f"motor command on {mapping.motor_commands}", t, u_stamps, u_vals))
    held_modes = tuple(_held(name, f"clutch command on {mapping.clutch_commands}", t, c_stamps, modes))
    return Recording(name=name, t=t, modes=held_modes, u=u, measured=measured)
