"""Clutch modes of a chain of bi-stiffness actuators (Table I, generated for any number of joints).

Each joint's switch-and-hold clutch is either DEC (c_i = 0: the spring inertia is braked to the ground,
dpsi_i = 0) or SEA (c_i = 1: the spring inertia is coupled to the link, dpsi_i = dq_i). With
xi = [psi, q] in R^(2n), mode p imposes C_p dxi = 0 with one row per joint:

    DEC:  e_i^T dxi = dpsi_i = 0          SEA:  (e_i - e_(n+i))^T dxi = dpsi_i - dq_i = 0

For n = 2 this reproduces the four constraint matrices of Table I (DEC-DEC, SEA-SEA, DEC-SEA, SEA-DEC).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from enum import Enum

import numpy as np

__all__ = ["Clutch", "Mode", "all_modes"]


class Clutch(Enum):
    """State of one switch-and-hold clutch."""

    DEC = 0  # braked spring inertia, link decoupled
    SEA = 1  # spring inertia coupled to the link


@dataclass(frozen=True)
class Mode:
    """A clutch state per joint, e.g. ``Mode.parse("SEA-DEC")``: joint 1 coupled, joint 2 decoupled."""

    clutches: tuple[Clutch, ...]

    @property
    def n(self) -> int:
        return len(self.clutches)

    @property
    def name(self) -> str:
        return "-".join(c.name for c in self.clutches)

    def __str__(self) -> str:
        return self.name

    @classmethod
    def parse(cls, name: str, n: int | None = None) -> Mode:
        """Mode from a name such as ``"SEA-DEC"``; ``n`` checks the number of joints."""
        parts = [p.strip().upper() for p in str(name).split("-")]
        try:
            clutches = tuple(Clutch[p] for p in parts)
        except KeyError:
            raise ValueError(f"mode {name!r}: each joint must be DEC or SEA, e.g. 'SEA-DEC'") from None
        if n is not None and len(clutches) != n:
            raise ValueError(f"mode {name!r} names {len(clutches)} joints: the robot has {n}")
        return cls(clutches)

    def constraint_matrix(self) -> np.ndarray:
        """C_p, shape (n, 2n), acting on dxi = [dpsi, dq]."""
        n = self.n
        C = np.zeros((n, 2 * n))
        for i, c in enumerate(self.clutches):
            C[i, i] = 1.0
            if c is Clutch.SEA:
                C[i, n + i] = -1.0
        return C


def all_modes(n: int) -> tuple[Mode, ...]:
    """All 2^n clutch modes of n joints."""
    return tuple(Mode(tuple(c)) for c in itertools.product(Clutch, repeat=n))
