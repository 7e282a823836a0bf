"""A wall-clock budget for a whole run: every phase (guesses, scans, solves, simulations, sweeps) checks it.

``with wall_budget(60): ...`` sets a deadline for the code inside (a context variable, so it follows the
call, not the process); ``check("phase")`` raises ``BudgetExceeded`` once it has passed, and
``expired()`` tells a loop that cannot raise (Ipopt's iteration callback) to stop. ``phase`` names what
runs, so that a stop says where it happened. Without a budget, nothing is bounded and nothing is checked.
"""

from __future__ import annotations

import contextvars
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from bistiff.errors import BistiffError

__all__ = ["BudgetExceeded", "wall_budget", "check", "expired", "remaining", "phase", "current_phase"]


class BudgetExceeded(BistiffError):
    """The run's wall-clock budget ran out (the CLI's ``--max-seconds``)."""


@dataclass(frozen=True)
class _Budget:
    seconds: float
    deadline: float  # time.monotonic()


_BUDGET: contextvars.ContextVar[_Budget | None] = contextvars.ContextVar("bistiff_budget", default=None)
_PHASE = ["starting"]  # what runs now (read by the CLI's watchdog thread, hence not a context variable)


@contextmanager
def wall_budget(seconds: float | None) -> Iterator[None]:
    """Bound the wall-clock time of the code inside to ``seconds`` (None: unbounded)."""
    if seconds is None:
        yield
        return
    if not seconds > 0:
        raise ValueError(f"budget = {seconds}: must be > 0 s")
    outer = _BUDGET.get()
    deadline = time.monotonic() + seconds
    if outer is not None:
        deadline = min(deadline, outer.deadline)
    token = _BUDGET.set(_Budget(seconds if outer is None else outer.seconds, deadline))
    try:
        yield
    finally:
        _BUDGET.reset(token)


def remaining() -> float | None:
    """Seconds left (None without a budget; may be negative)."""
    b = _BUDGET.get()
    return None if b is None else b.deadline - time.monotonic()


def expired() -> bool:
    """Whether a budget is set and has run out."""
    left = remaining()
    return left is not None and left <= 0


def check(what: str | None = None) -> None:
    """Raise BudgetExceeded if the budget has run out, naming the phase."""
    if expired():
        b = _BUDGET.get()
        if b is None:  # an internal invariant, not bad input
            raise AssertionError("expected b is not None")
        raise BudgetExceeded(f"the run exceeded its budget of {b.seconds:g} s (--max-seconds) while "
                             f"{what or _PHASE[0]}")


@contextmanager
def phase(what: str) -> Iterator[None]:
    """Name the phase that runs inside (for messages), checking the budget on entry."""
    check(what)
    before = _PHASE[0]
    _PHASE[0] = what
    try:
        yield
    finally:
        _PHASE[0] = before


def current_phase() -> str:
    """The innermost phase running now."""
    return _PHASE[0]
