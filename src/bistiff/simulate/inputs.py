"""Inputs to a simulation: piecewise controls over given intervals and a switching schedule."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from bistiff.files import atomic
from bistiff.hybrid.modes import Mode

__all__ = ["Controls", "Schedule", "load_controls_csv", "write_controls_csv", "control_rows", "controls_of_rows",
           "relaxing"]


LAG_STARTS = ("rest", "settled")  # where a lagged motor starts: at rest, or at its first command


def relaxing(t0: float, u0: np.ndarray, u_cmd: np.ndarray, tau: float) -> Callable[[float], np.ndarray]:
    """u(t) = u_cmd + (u0 - u_cmd) exp(-(t - t0) / tau): a first-order lag from u0 towards a held command."""
    gap = u0 - u_cmd
    return lambda t: u_cmd + gap * math.exp((t0 - t) / tau)


@dataclass(frozen=True)
class Controls:
    """Piecewise controls on a grid t_0 < t_1 < ... < t_N.

    ``hold="constant"``: ``values`` has shape (N, nu), value k holds on [t_k, t_k+1).
    ``hold="linear"``: ``values`` has shape (N + 1, nu), linear interpolation between grid points.
    ``lag`` > 0 (constant hold only): the values are commands and the input follows them through an exact
    first-order lag of that time constant: on an interval it relaxes exponentially towards its command
    (smooth across intervals with the same command: no breakpoint). ``lag_start``: where the lagged input
    starts, ``"rest"`` (zero: the motor at rest with the robot, the default) or ``"settled"`` (at the first
    command, as if it had run before t_0). ``marks``: times that are breakpoints though nothing changes there
    (the simulators sample there: a trajectory file then has a row where a clutch command is issued).
    """

    times: np.ndarray
    values: np.ndarray
    hold: str = "constant"
    lag: float = 0.0
    lag_start: str = "rest"
    marks: tuple[float, ...] = ()  # times the simulators sample at (e.g. clutch commands issued ahead of a switch)

    def __post_init__(self) -> None:
        t = np.asarray(self.times, float).ravel()
        v = np.atleast_2d(np.asarray(self.values, float))
        if self.hold not in ("constant", "linear"):
            raise ValueError(f"controls.hold = {self.hold!r}: must be 'constant' or 'linear'")
        if t.size < 2 or not np.all(np.diff(t) > 0):
            raise ValueError("controls.times: need at least two strictly increasing times")
        want = t.size - 1 if self.hold == "constant" else t.size
        if v.shape[0] != want:
            raise ValueError(f"controls.values has {v.shape[0]} rows: {self.hold} hold on {t.size} times needs {want}")
        if not np.all(np.isfinite(v)) or not np.all(np.isfinite(t)):
            raise ValueError("controls: times and values must be finite")
        if not (np.isfinite(self.lag) and self.lag >= 0) or (self.lag > 0 and self.hold != "constant"):
            raise ValueError(f"controls.lag = {self.lag!r}: must be >= 0, and only with constant hold")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", v)
        if self.lag_start not in LAG_STARTS:
            raise ValueError(f"controls.lag_start = {self.lag_start!r}: must be one of {', '.join(LAG_STARTS)}")
        if self.lag > 0:  # the lagged input at every grid time: relaxed from the last towards its command
            start = np.empty_like(v)
            start[0] = 0.0 if self.lag_start == "rest" else v[0]
            decay = np.exp(-np.diff(t) / self.lag)
            for k in range(1, v.shape[0]):
                start[k] = v[k - 1] + (start[k - 1] - v[k - 1]) * decay[k - 1]
            object.__setattr__(self, "_start", start)

    @classmethod
    def constant(cls, value: ArrayLike, t_end: float, t_start: float = 0.0) -> Controls:
        """The same input ``value`` (nu,) over [t_start, t_end]."""
        return cls(np.array([t_start, t_end]), np.atleast_2d(np.asarray(value, float)))

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return self.values.shape[1]

    def breakpoints(self) -> np.ndarray:
        """Grid times where the input actually changes (value, or slope for linear hold), plus both ends.

        The simulators integrate across intervals whose constant values are equal without restarting.
        """
        t = self.times
        if self.hold == "constant":
            change = np.any(self.values[1:] != self.values[:-1], axis=1)
        else:
            slopes = np.diff(self.values, axis=0) / np.diff(t)[:, None]
            change = np.any(slopes[1:] != slopes[:-1], axis=1)
        inner = np.union1d(t[1:-1][change], [m for m in self.marks if t[0] < m < t[-1]])
        return np.concatenate([[t[0]], inner, [t[-1]]])

    def interval(self, t: float) -> int:
        """Index k of the interval [t_k, t_k+1) holding t (the last interval includes its end)."""
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        return min(max(k, 0), self.times.size - 2)

    def on_interval(self, k: int) -> Callable[[float], np.ndarray]:
        """Callable u(t) valid on interval k (no discontinuity inside)."""
        if self.hold == "constant" and self.lag > 0:
            return relaxing(float(self.times[k]), self._start[k], self.values[k],  # type: ignore[attr-defined]
                            self.lag)
        if self.hold == "constant":
            val = self.values[k]
            return lambda t: val
        t0, t1 = self.times[k], self.times[k + 1]
        a, b = self.values[k], self.values[k + 1]
        return lambda t: a + (b - a) * ((t - t0) / (t1 - t0))

    def __call__(self, t: float) -> np.ndarray:
        """The input at time t (nu,)."""
        return self.on_interval(self.interval(t))(t)


@dataclass(frozen=True)
class Schedule:
    """Switching schedule [(time, mode), ...]: the first entry gives the initial mode."""

    entries: tuple[tuple[float, Mode], ...]

    def __post_init__(self) -> None:
        entries = tuple((float(t), m if isinstance(m, Mode) else Mode.parse(m)) for t, m in self.entries)
        if not entries:
            raise ValueError("schedule: needs at least the initial mode")
        times = [t for t, _ in entries]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"schedule: switching times {times} must be strictly increasing")
        for (_, a), (t, b) in zip(entries, entries[1:], strict=False):
            if a == b:
                raise ValueError(f"schedule: mode {a} at t = {t} repeats the mode before it")
        object.__setattr__(self, "entries", entries)

    @classmethod
    def of(cls, *entries: tuple[float, Mode | str]) -> Schedule:
        """A schedule from (time, mode or mode name) pairs."""
        return cls(tuple((t, m if isinstance(m, Mode) else Mode.parse(m)) for t, m in entries))

    @property
    def modes(self) -> tuple[Mode, ...]:
        """The scheduled modes, in order."""
        return tuple(m for _, m in self.entries)

    @property
    def times(self) -> tuple[float, ...]:
        """The switching times, s (the first is the initial mode's start)."""
        return tuple(t for t, _ in self.entries)

    def mode_at(self, t: float) -> Mode:
        """The mode in force at ``t`` (a switch's own instant: the new mode; before the start: the first)."""
        return next((m for s, m in reversed(self.entries) if s <= t + 1e-12), self.entries[0][1])

    def shifted(self, dt: float) -> Schedule:
        """Every switch ``dt`` s later (the first entry, the initial mode at t_0, stays).

        A clutch latency L: the switches of commands issued at ``commands`` happen at ``commands.shifted(L)``,
        and the commands of switches planned at ``plan`` are issued at ``plan.shifted(-L)``. ValueError when a
        switch would move to or before the initial mode's start.
        """
        if dt == 0 or len(self.entries) == 1:
            return self
        t0 = self.entries[0][0]
        first = self.entries[1][0] + dt
        if not first > t0:
            raise ValueError(f"the first switch at t = {self.entries[1][0]:.6g} s moved by {dt * 1e3:+.4g} ms would "
                             f"come at or before the start t = {t0:g} s")
        return Schedule((self.entries[0], *((t + dt, m) for t, m in self.entries[1:])))


def write_controls_csv(path: str | Path, rows: list[dict], *, t_f: float | None = None) -> None:
    """Write controls rows (t_start, t_end[, mode], u1..um) as ``load_controls_csv`` reads them.

    Floats in full precision; written to a temporary name, then renamed. ``t_f``: the horizon the rows cover (a
    plan of a fixed horizon, whose last interval ends there to the solver's tolerance): the last row ends at it
    exactly, so the file goes back into ``bistiff simulate`` as it is; ValueError if it ends more than
    ``END_TOLERANCE`` away.
    """
    import csv
    from pathlib import Path

    if t_f is not None:
        end = float(rows[-1]["t_end"])
        if abs(end - t_f) > END_TOLERANCE:
            raise ValueError(f"controls rows end at t = {end:.12g} s, {end - t_f:+.2e} s from the horizon "
                             f"t_f = {t_f:.12g} s: not a plan of that horizon")
        rows = [*rows[:-1], {**rows[-1], "t_end": float(t_f)}]

    with atomic(Path(path)) as tmp, tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})


END_TOLERANCE = 1e-6  # s: a controls file may end this far from the horizon it is simulated on (solvers: ~1e-8)


def load_controls_csv(path: str | Path) -> tuple[Controls, Schedule | None]:
    """Read a controls file as written by ``OcpResult.write_controls_csv`` (columns t_start, t_end[, mode], u1..um).

    The piecewise-constant controls and, with a mode column, the switching schedule (a new entry wherever the
    mode changes).
    """
    import csv
    from pathlib import Path

    try:
        with Path(path).open(newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
            header = reader.fieldnames or []
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: is not UTF-8 text (byte {exc.start})") from None
    except csv.Error as exc:
        raise ValueError(f"{path}: malformed CSV ({exc})") from None
    missing = [c for c in ("t_start", "t_end") if c not in header]
    if missing:
        raise ValueError(f"{path}: no column {', '.join(missing)}; the header is t_start,t_end[,mode],u1,u2,...")
    if not rows:
        raise ValueError(f"{path}: no control rows")
    for k, r in enumerate(rows):
        if None in r or None in r.values():  # DictReader's marks of extra and of missing values
            given = sum(v is not None for key, v in r.items() if key is not None) + len(r.get(None) or [])
            raise ValueError(f"{path}: row {k + 1} has {given} values, the header {len(header)}")
    if not _input_columns(rows[0]):
        raise ValueError(f"{path}: no input columns u1, u2, ...")
    try:
        for r in rows:
            [float(r[c]) for c in ("t_start", "t_end", *_input_columns(rows[0]))]
    except (KeyError, ValueError, TypeError) as exc:
        raise ValueError(f"{path}: malformed controls file ({exc})") from None
    for k, r in enumerate(rows):
        if not float(r["t_end"]) > float(r["t_start"]):
            raise ValueError(f"{path}: row {k + 1} ends at t = {float(r['t_end']):g} s, not after its start "
                             f"{float(r['t_start']):g} s")
    for k in range(1, len(rows)):  # contiguous intervals: a gap or an overlap is refused, never bridged
        t_end, t_start = float(rows[k - 1]["t_end"]), float(rows[k]["t_start"])
        if abs(t_start - t_end) > 1e-12 * max(1.0, abs(t_end)):
            raise ValueError(f"{path}: row {k + 1} starts at t = {t_start:g} s but row {k} ends at {t_end:g} s; "
                             "the intervals must be contiguous")
    try:
        return controls_of_rows(rows)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def control_rows(controls: Controls, schedule: Schedule | None = None) -> list[dict]:
    """The rows of a controls file (``t_start, t_end[, mode], u1..um``) of piecewise-constant ``controls``.

    An interval that a switch of ``schedule`` falls inside is split there, so ``controls_of_rows`` gives back
    the same controls and the same schedule. ValueError for controls that are not held constant.
    """
    if controls.hold != "constant":
        raise ValueError("control_rows: only piecewise-constant controls make a controls file")
    cuts = np.union1d(controls.times, [] if schedule is None else
                      [t for t in schedule.times if controls.times[0] < t < controls.times[-1]])
    rows = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        u = controls.values[controls.interval(0.5 * (a + b))]
        row: dict = {"t_start": float(a), "t_end": float(b)}
        if schedule is not None:
            row["mode"] = schedule.mode_at(float(a)).name
        rows.append(row | {f"u{i + 1}": float(v) for i, v in enumerate(u)})
    return rows


def _input_columns(row: dict) -> list[str]:
    return sorted((k for k in row if k.startswith("u") and k[1:].isdigit()), key=lambda k: int(k[1:]))


def controls_of_rows(rows: list[dict]) -> tuple[Controls, Schedule | None]:
    """The controls and schedule of control rows (``t_start, t_end[, mode], u1..um``, numbers or their text).

    The rows of a controls file or of a stored plan (``OcpResult.control_rows``), contiguous; with a mode
    column, the schedule has an entry wherever the mode changes. ValueError for a mode that is not one.
    """
    ucols = _input_columns(rows[0])
    times = [float(rows[0]["t_start"])] + [float(r["t_end"]) for r in rows]
    values = [[float(r[c]) for c in ucols] for r in rows]
    schedule = None
    if "mode" in rows[0]:
        entries: list[tuple[float, Mode]] = []
        for r in rows:
            mode = Mode.parse(r["mode"])
            if not entries or entries[-1][1] != mode:
                entries.append((float(r["t_start"]), mode))
        schedule = Schedule(tuple(entries))
    return Controls(np.array(times), np.array(values)), schedule
