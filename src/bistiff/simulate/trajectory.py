"""Immutable simulation results: dense samples, segments with their modes, an event log, energies."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bistiff.actuators.friction import StickSet
from bistiff.files import atomic
from bistiff.hybrid.modes import Mode

__all__ = ["Trajectory", "Segment", "Event", "Label", "label_name"]


def label_name(label: Label) -> str:
    """How a mode or stick set is written in files ("" for none)."""
    return "" if label is None else str(label)


Label = Mode | StickSet | None  # the discrete state of a sample: an ideal mode, a stick set, or none


@dataclass(frozen=True)
class Segment:
    """A time span with one mode (or stick set) throughout."""

    t_start: float
    t_end: float
    mode: Label  # an ideal clutch mode (BSA), a stick set (friction model) or None (no clutches)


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
    mode: tuple[Label, ...]  # (K,) mode (or stick set) at each sample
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
        """Names of the columns."""
        return tuple(self.columns)

    def final(self, name: str) -> float:
        """The last sample of a column."""
        return float(self[name][-1])

    @property
    def mode_sequence(self) -> tuple[Label, ...]:
        """The modes (or stick sets) in the order visited, repeats merged."""
        seq: list[Label] = []
        for s in self.segments:
            if not seq or seq[-1] != s.mode:
                seq.append(s.mode)
        return tuple(seq)

    def to_csv(self, path: str | Path) -> None:
        """Write t, mode and every column; written to a temporary name, then renamed."""
        with atomic(Path(path)) as tmp, tmp.open("w", newline="") as fh:
            w = csv.writer(fh)
            names = list(self.columns)
            w.writerow(["t", "mode", *names])
            data = np.column_stack([self.columns[n] for n in names])
            for k in range(self.t.size):
                w.writerow([repr(float(self.t[k])), label_name(self.mode[k]), *(repr(float(v)) for v in data[k])])
