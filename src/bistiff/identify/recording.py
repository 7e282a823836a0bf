"""Recordings of a robot: the commands it was given and what its sensors measured, read and checked.

A recording is a table with the column names of ``trajectory.csv``: ``t`` [s] (increasing, any rate, not
necessarily uniform), the clutch commands as ``mode`` (``SEA-DEC``, ...) and/or ``clutch1..n`` (``SEA`` or
``DEC`` per joint; where both are given they must agree), the motor velocity commands ``u1..un`` [rad/s], and
the measured channels the robot has: ``q*``, ``theta*``, ``psi*``, ``dq*``, ``dtheta*``, ``dpsi*`` and
``tau_spring*`` (spring torque sensors, Nm), each one column per joint or absent. The commands are held from
their sample to the next (zero-order hold); a clutch command acts after the clutch latency. ``.csv`` and
``.npz`` (one array per column). Columns that bistiff's own ``trajectory.csv`` derives (energies, powers, the
TCP) are ignored; any other unknown column is an error.

Every problem is a ``ConfigError`` of one line naming the file, and the row and column where there is one.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bistiff.errors import ConfigError
from bistiff.hybrid.modes import Clutch, Mode

__all__ = ["Recording", "CHANNELS", "read_recording", "write_recording"]

CHANNELS = ("q", "theta", "psi", "dq", "dtheta", "dpsi", "tau_spring")  # measured, one column per joint
DERIVED = ("E_", "tcp_", "P_", "W_", "v_tcp")  # trajectory.csv's derived columns: not measurements, ignored


@dataclass(frozen=True)
class Recording:
    """One recording: sample times, the clutch mode commanded at each sample, motor commands and measurements."""

    name: str  # the file's name
    t: np.ndarray  # (N,)
    modes: tuple[Mode, ...]  # the commanded mode from each sample on (N)
    u: np.ndarray  # (N, n) motor velocity commands, held from each sample to the next
    measured: dict[str, np.ndarray]  # channel column (q1, tau_spring2, ...) -> (N,) values

    @property
    def samples(self) -> int:
        """How many samples."""
        return self.t.size

    def switches(self) -> list[tuple[float, Mode, Mode]]:
        """Each clutch command: (its time, the mode before, the mode commanded)."""
        return [(float(self.t[k]), self.modes[k - 1], self.modes[k]) for k in range(1, self.samples)
                if self.modes[k] != self.modes[k - 1]]


def _columns(path: Path) -> tuple[list[str], list[list[str]] | dict[str, np.ndarray]]:
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: np.asarray(data[k]) for k in data.files}
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{path.name}: not a readable .npz file ({exc})") from None
        return list(arrays), arrays
    if path.suffix != ".csv":
        raise ConfigError(f"{path.name}: a recording is a .csv or .npz file (or a ROS 2 bag with a mapping)")
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path.name}: not a readable CSV file ({exc})") from None
    if not rows:
        raise ConfigError(f"{path.name}: empty (no header row)")
    return [c.strip() for c in rows[0]], rows[1:]


def _number(path: Path, row: int, column: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ConfigError(f"{path.name}: row {row}, column {column}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise ConfigError(f"{path.name}: row {row}, column {column}: {text} (values must be finite)")
    return v


def _known(n: int) -> set[str]:
    return {"t", "mode", *(f"clutch{i + 1}" for i in range(n)), *(f"u{i + 1}" for i in range(n)),
            *(f"{c}{i + 1}" for c in CHANNELS for i in range(n))}


def _check_header(path: Path, header: list[str], n: int, *, measured: bool = True) -> list[str]:
    """The columns bistiff reads, after checking the header (missing, unknown, a joint count not the robot's)."""
    if len(set(header)) != len(header):
        dup = next(c for c in header if header.count(c) > 1)
        raise ConfigError(f"{path.name}: column {dup!r} appears twice")
    known = _known(n)
    for c in header:
        if c in known or c.startswith(DERIVED):
            continue
        base = c.rstrip("0123456789")
        if base in (*CHANNELS, "u", "clutch") and c != base:
            raise ConfigError(f"{path.name}: column {c!r}: the robot has {n} joints ({base}1..{base}{n})")
        raise ConfigError(f"{path.name}: unknown column {c!r} (a recording has t, mode or clutch1..{n}, u1..{n} and "
                          f"measured channels {', '.join(f'{ch}1..{n}' for ch in CHANNELS)})")
    for c in ("t", *(f"u{i + 1}" for i in range(n))):
        if c not in header:
            raise ConfigError(f"{path.name}: no column {c!r} (the sample times t and the motor commands u1..{n})")
    if "mode" not in header and not all(f"clutch{i + 1}" in header for i in range(n)):
        raise ConfigError(f"{path.name}: no clutch commands (a column mode, or clutch1..{n})")
    for ch in CHANNELS:
        have = [f"{ch}{i + 1}" in header for i in range(n)]
        if any(have) and not all(have):
            raise ConfigError(f"{path.name}: channel {ch} has {sum(have)} of {n} joints' columns")
    if measured and not any(f"{ch}1" in header for ch in CHANNELS):
        raise ConfigError(f"{path.name}: no measured channel ({', '.join(CHANNELS)})")
    return [c for c in header if c in known]


def _mode_of(path: Path, row: int, n: int, mode: str | None, clutches: list[str] | None) -> Mode:
    by_mode = None
    if mode is not None:
        try:
            by_mode = Mode.parse(mode, n)
        except ValueError as exc:
            raise ConfigError(f"{path.name}: row {row}, column mode: {exc}") from None
    if clutches is None:
        if by_mode is None:  # an internal invariant (_check_header: mode or clutch1..n), not bad input
            raise AssertionError("a mode or clutch columns")
        return by_mode
    parts = []
    for i, c in enumerate(clutches):
        name = str(c).strip().upper()
        if name not in Clutch.__members__:
            raise ConfigError(f"{path.name}: row {row}, column clutch{i + 1}: {c!r} is not SEA or DEC")
        parts.append(Clutch[name])
    by_clutch = Mode(tuple(parts))
    if by_mode is not None and by_mode != by_clutch:
        raise ConfigError(f"{path.name}: row {row}: mode {by_mode} and clutch1..{n} ({by_clutch}) disagree")
    return by_clutch


def read_recording(path: str | Path, n: int, *, commands_only: bool = False) -> Recording:
    """Read and check a recording (module docstring) of a robot with ``n`` joints.

    ``commands_only``: a file of commands to play (``bistiff excite``'s ``excitation.csv``), no channel measured.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such recording")
    header, body = _columns(path)
    used = _check_header(path, header, n, measured=not commands_only)
    text: dict[str, list] = {c: [] for c in used}
    if isinstance(body, dict):
        lengths = {c: np.asarray(body[c]).reshape(-1).size for c in used}
        if len(set(lengths.values())) > 1:
            raise ConfigError(f"{path.name}: columns of different lengths ({lengths})")
        for c in used:
            text[c] = [str(v) for v in np.asarray(body[c]).reshape(-1)]
    else:
        where = {c: header.index(c) for c in used}
        for r, line in enumerate(body, start=2):
            if len(line) != len(header):
                raise ConfigError(f"{path.name}: row {r} has {len(line)} values for {len(header)} columns")
            for c in used:
                text[c].append(line[where[c]].strip())
    rows = len(text["t"])
    if rows < 2:
        raise ConfigError(f"{path.name}: {rows} sample(s): a recording needs at least two")
    values = {c: np.array([_number(path, r + 2, c, v) for r, v in enumerate(text[c])])
              for c in used if c != "mode" and not c.startswith("clutch")}
    t = values.pop("t")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        r = int(bad[0]) + 1
        raise ConfigError(f"{path.name}: row {r + 2}, column t: {t[r]:.12g} s does not increase "
                          f"(the row before: {t[r - 1]:.12g} s)")
    clutch_cols = [f"clutch{i + 1}" for i in range(n)]
    have_clutches = all(c in text for c in clutch_cols)
    modes = tuple(_mode_of(path, r + 2, n, text["mode"][r] if "mode" in text else None,
                           [text[c][r] for c in clutch_cols] if have_clutches else None) for r in range(rows))
    u = np.column_stack([values.pop(f"u{i + 1}") for i in range(n)])
    return Recording(name=path.name, t=t, modes=modes, u=u, measured=values)


def write_recording(rec: Recording, path: str | Path, *, commands_only: bool = False) -> None:
    """The recording as a CSV file (``t``, ``mode``, ``u1..n`` and its measured columns, or only the commands)."""
    measured = [] if commands_only else list(rec.measured)
    cols = ["t", "mode", *(f"u{i + 1}" for i in range(rec.u.shape[1])), *measured]
    with Path(path).open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for k in range(rec.samples):
            w.writerow([repr(float(rec.t[k])), rec.modes[k].name, *(repr(float(x)) for x in rec.u[k]),
                        *(repr(float(rec.measured[c][k])) for c in measured)])
