"""Clutch modes of a chain of bi-stiffness actuators (Table I, generated for any number of joints).

Each joint's switch-and-hold clutch is either DEC (c_i = 0: the spring inertia is braked to the ground,
dpsi_i = 0) or SEA (c_i = 1: the spring inertia is coupled to the link, dpsi_i = dq_i). With
xi = [psi, q] in R^(2n), mode p imposes C_p dxi = 0 with one row per joint:

    DEC:  e_i^T dxi = dpsi_i = 0          SEA:  (e_i - e_(n+i))^T dxi = dpsi_i - dq_i = 0

For n = 2 this reproduces the four constraint matrices of Table I (DEC-DEC, SEA-SEA, DEC-SEA, SEA-DEC).
"""

from __future__ import annotations

import itertools
import string
from dataclasses import dataclass
from enum import Enum

import numpy as np

__all__ = ["Clutch", "Mode", "StickSet", "all_modes", "clutch_index", "clutch_names", "TABLE_II"]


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
        """Number of joints."""
        return len(self.clutches)

    @property
    def name(self) -> str:
        """The mode's name, e.g. ``SEA-DEC``."""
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
            raise ValueError(f"mode {name!r}: each joint must be DEC or SEA, e.g. 'SEA-DEC'{_odd_character(name)}") \
                from None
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


def _odd_character(text: object) -> str:
    """A note naming the first character that is not printable ASCII (a look-alike hyphen, a control code)."""
    import unicodedata

    for i, ch in enumerate(str(text)):
        if not (ch.isascii() and ch.isprintable()):
            what = unicodedata.name(ch, "a control character")
            return f"; character {i + 1} is U+{ord(ch):04X} ({what}), not an ASCII letter or '-'"
    return ""


def clutch_index(joint: int, clutch: Clutch) -> int:
    """Index of the friction clutch that realises ``clutch`` at ``joint`` (0-based).

    The frictional model's order is [brake_1, coupling_1, brake_2, coupling_2, ...]: DEC is the brake,
    SEA the coupling.
    """
    return 2 * joint + (1 if clutch is Clutch.SEA else 0)


def all_modes(n: int) -> tuple[Mode, ...]:
    """All 2^n clutch modes of n joints."""
    return tuple(Mode(tuple(c)) for c in itertools.product(Clutch, repeat=n))


def clutch_names(n: int) -> tuple[str, ...]:
    """A, B, C, D, ... for 2n clutches (brake, coupling per joint)."""
    letters = string.ascii_uppercase
    return tuple(letters[j] if j < 26 else f"K{j}" for j in range(2 * n))


# Table II: the nine modes of the paper, by their stick sets.
TABLE_II = {
    frozenset(): 1, frozenset("A"): 2, frozenset("B"): 3, frozenset("C"): 4, frozenset("D"): 5,
    frozenset("AC"): 6, frozenset("AD"): 7, frozenset("BC"): 8, frozenset("BD"): 9,
}


@dataclass(frozen=True)
class StickSet:
    """The set of sticking clutches of the frictional model (the discrete state of Table II).

    ``mask`` has bit j set when clutch j (order [brake_1, coupling_1, ...], lettered A, B, ...) sticks;
    ``n`` is the number of joints. Written ``{A,C}`` in files and figures.
    """

    mask: int
    n: int

    @classmethod
    def of_mode(cls, mode: Mode) -> StickSet:
        """The clutches an ideal mode engages: DEC -> the brake, SEA -> the coupling."""
        return cls(sum(1 << clutch_index(i, c) for i, c in enumerate(mode.clutches)), mode.n)

    def sticks(self, j: int) -> bool:
        """Whether clutch j sticks."""
        return bool(self.mask >> j & 1)

    @property
    def clutches(self) -> tuple[str, ...]:
        """Names of the sticking clutches."""
        names = clutch_names(self.n)
        return tuple(nm for j, nm in enumerate(names) if self.sticks(j))

    @property
    def name(self) -> str:
        """The stick set as written in files, e.g. ``{A,C}``."""
        return "{" + ",".join(self.clutches) + "}"

    @property
    def table_ii(self) -> int | None:
        """The mode's number in the paper's Table II (two joints; None for other stick sets)."""
        return TABLE_II.get(frozenset(self.clutches)) if self.n == 2 else None

    def __str__(self) -> str:
        return self.name
