"""The exceptions bistiff raises on purpose (the bottom layer: every module may import it).

- ``SolveFailed``: Ipopt did not deliver; carries Ipopt's status and the best iterate (``result``).
- ``CompilerMissing``: compiled functions were asked for and there is no C compiler (``bistiff.nlp.compiled``).
- ``TooLarge``: a problem bigger than bistiff builds (refused before building; bad input, a ValueError).
- ``IntegrationError``: the simulator could not integrate (a stiff or singular model, a blow-up);
  ``ZenoError``, a subclass, for chattering stick/slip events.

Bad input raises ``ValueError`` subclasses naming the field (``ConfigError`` for input the user wrote: an
experiment file, a command's option).
Anything else escaping a command is a bug in bistiff, and the CLI says so.
"""

from __future__ import annotations

from typing import Any

__all__ = ["BistiffError", "SolveFailed", "IntegrationError", "ZenoError", "TooLarge", "ConfigError", "CompilerMissing",
           "expect"]


class BistiffError(Exception):
    """Base of the errors bistiff raises on purpose (not for bad input, which raises ValueError)."""


class SolveFailed(BistiffError, RuntimeError):
    """Ipopt did not converge. ``result`` is the OcpResult of the best iterate, ``status`` Ipopt's status."""

    def __init__(self, result: Any, hint: str = ""):
        self.result = result
        self.status: str = result.status
        self.hint = hint
        msg = f"solver failed: Ipopt status {result.status} after {result.iterations} iterations"
        super().__init__(msg + (f"; {hint}" if hint else ""))


class IntegrationError(BistiffError, RuntimeError):
    """The simulator could not integrate the model (at ``t``, in ``mode`` when known)."""


class ZenoError(IntegrationError):
    """Too many stick/slip events in too short a time (chattering)."""


class CompilerMissing(BistiffError, RuntimeError):
    """Compiled functions (``bistiff.nlp.compiled``) were asked for and no C compiler is on this machine."""


class TooLarge(BistiffError, ValueError):
    """A problem whose estimated size is beyond what bistiff builds; refused before any work."""


class ConfigError(ValueError):
    """Input that cannot be used as written (an experiment file's field, a command's option): exit code 2."""


def expect(name: str, value: Any, types: type | tuple[type, ...], what: str) -> None:
    """TypeError naming the argument unless ``value`` is one of ``types`` (``what`` says what is expected).

    The public entry points check their arguments with it, so a wrong type fails at the call that made it
    (``solve(problem="sim1")``: "problem: expected an OcpProblem, got str 'sim1'"), not deep inside.
    """
    if isinstance(value, bool) and bool not in (types if isinstance(types, tuple) else (types,)):
        ok = False
    else:
        ok = isinstance(value, types)
    if not ok:
        shown = repr(value)
        shown = shown if len(shown) <= 40 else shown[:37] + "..."
        raise TypeError(f"{name}: expected {what}, got {type(value).__name__} {shown}")
