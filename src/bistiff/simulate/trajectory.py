"""Immutable simulation results: dense samples, segments with their modes, an event log, energies."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Trajectory", "Segment", "Event"]


@dataclass(frozen=True)
class Segment:
    t_start: float
    t_end: float
    mode: str


@dataclass(frozen=True)
class Event:
    """Something that happened at an instant: a commanded switch (with its impulse) or a stick/slip change."""

    t: float
    kind: str  # "switch", "stick", "slip", "reverse"
    detail: str
    energy_jump: float = 0.0  # J, change of total energy at the event (impacts dissipate)


@dataclass(frozen=True)
class Trajectory:
    """Samples of a simulated run. Columns are queried by name: ``traj["q2"]``, ``traj["v_tcp"]``."""

    t: np.ndarray  # (K,)
    columns: dict[str, np.ndarray]  # name -> (K,)
    mode: tuple[str, ...]  # (K,) mode at each sample
    segments: tuple[Segment, ...]
    events: tuple[Event, ...]
    meta: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns are {', '.join(self.columns)}") from None

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.columns)

    def final(self, name: str) -> float:
        return float(self[name][-1])

    @property
    def mode_sequence(self) -> tuple[str, ...]:
        seq: list[str] = []
        for s in self.segments:
            if not seq or seq[-1] != s.mode:
                seq.append(s.mode)
        return tuple(seq)

    def to_csv(self, path: str | Path) -> None:
        """Write t, mode and every column; written to a temporary name, then renamed."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        with tmp.open("w", newline="") as fh:
            w = csv.writer(fh)
            names = list(self.columns)
            w.writerow(["t", "mode", *names])
            data = np.column_stack([self.columns[n] for n in names])
            for k in range(self.t.size):
                w.writerow([repr(float(self.t[k])), self.mode[k], *(repr(float(v)) for v in data[k])])
        tmp.replace(path)
