"""How symbolic expressions become CasADi Functions here (one way, used by every layer)."""

from __future__ import annotations

import casadi as ca

__all__ = ["sx_function"]

_FN_OPTS = {"cse": True}


def sx_function(name: str, inputs: list, outputs: list, in_names: list[str], out_names: list[str]) -> ca.Function:
    """An SX Function with common-subexpression elimination and named inputs and outputs."""
    return ca.Function(name, inputs, outputs, in_names, out_names, _FN_OPTS)
