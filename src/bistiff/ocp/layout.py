"""Where a transcription's variables sit in the flat decision vector, and the builder that places them."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["StageLayout", "StageValues", "Builder"]


@dataclass(frozen=True)
class StageLayout:
    """Where stage k's variables sit in the flat decision vector."""

    N: int
    h: slice  # the N step lengths
    X: slice  # nx * (N + 1), column-major
    Xc: slice  # nx * N * d
    U: slice  # nu * N
    C: slice | None = None  # n * N relaxed clutch variables (RelaxedClutches stages)
    S: slice | None = None  # n * N d positive-power slacks (a positive_work budget): S >= max(P, 0)


@dataclass(frozen=True)
class StageValues:
    """Stage k's values in a decision vector (``Transcription.unpack`` / ``pack``): its duration and grids."""

    T: float  # s, the stage's duration
    X: np.ndarray  # (nx, N + 1) the states at the grid points
    Xc: np.ndarray  # (nx, N d) at the collocation points
    U: np.ndarray  # (nu, N) the inputs per interval
    C: np.ndarray | None = None  # (n, N) relaxed clutch variables (RelaxedClutches stages; None: 0.5 when packed)


class Builder:
    """Accumulates decision variables with bounds and constraints with bounds, in order."""

    def __init__(self):
        self.w, self.lbw, self.ubw, self.g, self.lbg, self.ubg = [], [], [], [], [], []
        self.offset = 0
        self.tags: list[tuple[int | None, str, int, int]] = []  # per con: (stage or None, kind, first row, rows)

    def var(self, sym, lo, hi) -> slice:
        """Add decision variables lo <= sym <= hi (column-major); their slice of the decision vector."""
        self.w.append(ca.vec(sym))
        n = sym.numel()
        self.lbw.append(np.broadcast_to(lo, sym.shape).ravel(order="F") if np.ndim(lo) else np.full(n, lo))
        self.ubw.append(np.broadcast_to(hi, sym.shape).ravel(order="F") if np.ndim(hi) else np.full(n, hi))
        sl = slice(self.offset, self.offset + n)
        self.offset += n
        return sl

    def con(self, expr, lo=0.0, hi=0.0, *, kind: str, stage: int | None = None) -> int:
        """Add constraints lo <= expr <= hi of a ``kind`` (of a ``stage``, or global); the index of the first."""
        start = sum(e.numel() for e in self.g)
        self.g.append(ca.vec(expr))
        self.lbg.append(np.full(expr.numel(), lo))
        self.ubg.append(np.full(expr.numel(), hi))
        self.tags.append((stage, kind, start, expr.numel()))
        return start
