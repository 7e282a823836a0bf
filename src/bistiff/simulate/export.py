"""A motion as a joint trajectory that a robot stack reads: ``trajectory.csv`` and ``trajectory.npz``.

One row per sample of the simulator's replay (every control interval's ends and the samples inside it):

- ``t`` [s]; ``mode`` (e.g. ``SEA-DEC``); ``clutch1`` .. ``clutchn`` the clutch command per joint (``SEA``:
  coupling engaged, the spring drives the link; ``DEC``: brake engaged, the spring held to the frame; empty
  for actuators without clutches);
- ``q1..qn`` link angles [rad] (0: hanging, counter-clockwise about the joint axis), ``dq1..dqn`` [rad/s];
- ``theta1..thetan`` motor angles [rad] and ``dtheta1..dthetan`` motor velocities [rad/s], where the
  actuator has motors; ``psi``/``dpsi`` the spring output side (BSA);
- ``u1..um``: the system's inputs (BSA, SEA: the motor velocities; VSA: those and the stiffness rates;
  rigid: the link velocities), **held from the row's t to the next row's** (a zero-order hold): what the
  motor drivers are commanded.

At a clutch switch two rows share the time: the state before the jump, then after it (with the new mode).
The ``.npz`` holds the same columns as arrays (``columns`` lists them; ``mode`` and ``clutchK`` as strings).
``load_trajectory`` reads either back into piecewise-constant controls and a switching schedule (the clutch
commands, from the ``clutchK`` columns), so ``[simulate] controls = "trajectory.csv"`` replays it (``bistiff
simulate``). With ``[actuator] clutch_latency`` the ``clutchK`` columns hold the commands as issued (a latency
before the switch, a row there) and ``mode`` the mode the joints are in.
"""

from __future__ import annotations

import csv
import zipfile
from pathlib import Path

import numpy as np

from bistiff.actuators.base import System
from bistiff.files import atomic
from bistiff.hybrid.modes import Mode
from bistiff.simulate.inputs import Controls, Schedule
from bistiff.simulate.trajectory import Trajectory, label_name

__all__ = ["write_trajectory", "load_trajectory", "is_trajectory_file"]


def _columns(system: System) -> list[str]:
    n = system.n
    names = [f"{p}{i + 1}" for p in ("q", "dq", "theta", "dtheta", "psi", "dpsi") for i in range(n)]
    return names


def write_trajectory(tr: Trajectory, system: System, folder: str | Path, stem: str = "trajectory", *,
                     commands: Schedule | None = None) -> list[Path]:
    """Write FOLDER/STEM.csv and FOLDER/STEM.npz of a replayed motion (module docstring); the paths.

    Of the ideal clutch model (``simulate``): a friction replay's stick sets are not clutch commands.
    ``commands``: the clutch commands as issued, when they lead the modes (a clutch latency); the ``clutchK``
    columns then hold them (each from its time on), ``mode`` the mode the joints are in. Default: the modes.
    """
    if tr.meta.get("system") == "bsa-friction":
        raise ValueError("write_trajectory: a friction replay has stick sets, not clutch commands")
    folder = Path(folder)
    n, m = system.n, system.nu
    modes = [label_name(lb) for lb in tr.mode]
    issued = modes if commands is None else [commands.mode_at(float(t)).name for t in tr.t]
    clutches = [[p for p in md.split("-")] if len(md.split("-")) == n and md else [""] * n for md in issued]
    # a lagged motor's velocity is its state omega (the input named dtheta is its command, column u)
    source = {f"dtheta{i + 1}": f"omega{i + 1}" for i in range(n)} if system.motor_lag > 0 else {}
    numeric = [c for c in _columns(system) if c in tr.columns]
    col = {c: np.asarray(tr[source.get(c, c)], float) for c in numeric}
    u_names = list(system.input_names)
    header = ["t", "mode", *[f"clutch{i + 1}" for i in range(n)], *numeric, *[f"u{j + 1}" for j in range(m)]]
    csv_path, npz_path = folder / f"{stem}.csv", folder / f"{stem}.npz"
    with atomic(csv_path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for k in range(tr.t.size):
            w.writerow([repr(float(tr.t[k])), modes[k], *clutches[k], *(repr(float(col[c][k])) for c in numeric),
                        *(repr(float(tr[u][k])) for u in u_names)])
    arrays: dict[str, np.ndarray] = {"t": np.asarray(tr.t, float), "mode": np.array(modes)}
    arrays.update({f"clutch{i + 1}": np.array([c[i] for c in clutches]) for i in range(n)})
    arrays.update(col)
    arrays.update({f"u{j + 1}": np.asarray(tr[u], float) for j, u in enumerate(u_names)})
    arrays["columns"] = np.array(header)
    with atomic(npz_path, suffix=".npz") as tmp:
        np.savez(tmp, **arrays)  # type: ignore[arg-type]  # numpy's stub reads a keyword as allow_pickle
    return [csv_path, npz_path]


def is_trajectory_file(path: str | Path) -> bool:
    """True for a ``.npz`` or a CSV whose header starts with ``t,mode`` (not a controls file's t_start)."""
    path = Path(path)
    if path.suffix == ".npz":
        return True
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            first = fh.readline().strip().split(",")
    except (OSError, UnicodeDecodeError):
        return False
    return first[:2] == ["t", "mode"]


def _numbers(path: Path, cols: dict, name: str) -> np.ndarray:
    """A column as floats; ValueError naming the column, the row (1 is the first after the header) and value."""
    try:
        return cols[name].astype(float)
    except (ValueError, TypeError):
        k, v = next((k, v) for k, v in enumerate(cols[name].ravel()) if not _is_number(v))
        raise ValueError(f"{path}: malformed trajectory: column {name}, row {k + 1}: {str(v)!r} is not a "
                         "number") from None


def _is_number(v) -> bool:
    try:
        float(v)
    except (ValueError, TypeError):
        return False
    return True


def load_trajectory(path: str | Path) -> tuple[Controls, Schedule | None]:
    """The controls (each row's u held to the next row) and the schedule of a trajectory file; ValueError."""
    path = Path(path)
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                cols = {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:  # truncated, not a zip, damaged member
            raise ValueError(f"{path}: not a trajectory .npz numpy reads ({type(exc).__name__}: {exc})") from None
    else:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.DictReader(fh))
        if not rows:
            raise ValueError(f"{path}: no samples")
        cols = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    u_names = sorted((k for k in cols if k.startswith("u") and k[1:].isdigit()), key=lambda k: int(k[1:]))
    if "t" not in cols or not u_names:
        raise ValueError(f"{path}: a trajectory needs the columns t and u1, u2, ... (bistiff.simulate.export)")
    t = _numbers(path, cols, "t")
    U = np.column_stack([_numbers(path, cols, u) for u in u_names])
    if np.any(np.diff(t) < 0):
        raise ValueError(f"{path}: the times must not decrease")
    last = np.append(t[1:] != t[:-1], True)  # of rows sharing a time, the last holds from it on
    times, values = t[last], U[last]
    if times.size < 2:
        raise ValueError(f"{path}: needs two sample times or more")
    schedule = None
    modes = cols.get("mode")
    n = sum(k.startswith("clutch") and k[6:].isdigit() for k in cols)
    clutch = [np.asarray(cols[f"clutch{i + 1}"]) for i in range(n) if f"clutch{i + 1}" in cols]
    if n and len(clutch) == n and all(all(str(v) for v in c) for c in clutch):  # the commands, as issued
        modes = np.array(["-".join(str(c[k]) for c in clutch) for k in range(t.size)])
    if modes is not None and all(str(md) for md in modes):
        entries: list[tuple[float, Mode]] = []
        for tk, md in zip(times, np.asarray(modes)[last], strict=True):
            mode = Mode.parse(str(md))
            if not entries or entries[-1][1] != mode:
                entries.append((float(tk), mode))
        schedule = Schedule(tuple(entries))
    return Controls(times, values[:-1]), schedule
