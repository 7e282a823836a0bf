"""The homotopy loop: solve along decreasing smoothing widths eps, each step warm-started from the last.

``step(eps, warm)`` solves at one width from ``warm`` (None for the first, cold step) and returns a
``Step``: its value, the warm start it offers the next step, and whether it converged. A step that fails
after a converged one is retried from that one half-way (geometrically) to its width, within ``max_calls``
solves in all; a failed first step ends the loop. The result is the last converged step (or the failed
first), with every step's width in order and every converged step with its width (``converged``: a caller
that judges the steps by another measure than the solver's picks among them).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Step", "Homotopy", "homotopy"]


@dataclass(frozen=True)
class Step:
    """One solve of the homotopy: its ``value`` (a result), the ``warm`` start it offers, whether it ``ok``."""

    value: Any
    warm: Any
    ok: bool


@dataclass(frozen=True)
class Homotopy:
    """The last converged step (``best``) at width ``eps``, the widths solved and the converged steps, in order."""

    best: Step
    eps: float
    tried: tuple[float, ...]
    converged: tuple[tuple[Step, float], ...] = ()


def homotopy(widths: Sequence[float], step: Callable[[float, Any], Step], *, max_calls: int | None = None,
             retry: bool = True) -> Homotopy:
    """Run ``step`` along ``widths`` (module docstring); ``retry=False`` takes every step as it comes."""
    targets = list(widths)
    best: tuple[Step, float] | None = None
    tried: list[float] = []
    converged: list[tuple[Step, float]] = []
    while targets and (max_calls is None or len(tried) < max_calls):
        e = targets[0]
        tried.append(e)
        s = step(e, None if best is None else best[0].warm)
        if s.ok:
            converged.append((s, e))
        if s.ok or not retry:
            best = (s, e)
            targets.pop(0)
        elif best is None:
            best = (s, e)
            break
        else:  # too large a step from the last converged width: go half-way (geometrically) first
            targets.insert(0, float(np.sqrt(best[1] * e)))
    if best is None:
        raise ValueError("homotopy: no width to solve")
    return Homotopy(best=best[0], eps=best[1], tried=tuple(tried), converged=tuple(converged))
