"""The constant states of a system (zero rate, kept by every jump): a design's parameters, an uncertain model's errors.

A constant state is the same in every stage and at every collocation point, so the flows, jumps, limits and the
transcription need nothing of their own. A design's (``DesignParameter``: the logarithm of a parameter the
optimiser chooses) has its initial value free within its bounds; an uncertain model's error states (a BSA built
with ``uncertain = True``: the relative error e of a parameter, the model's value its nominal one times 1 + e)
are given by the problem's x0 and pinned, so one NLP serves every value (an estimate, a robustness sample).
They sit last in x, the design's or the errors' (a model has one kind or neither).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

__all__ = ["DesignParameter", "ConstantStates"]


@dataclass(frozen=True)
class DesignParameter:
    """An actuator parameter the optimiser chooses: per joint, its logarithm is a constant state.

    A constant state (zero rate, kept by every jump) is the same in every stage and at every collocation
    point, so the flows, jumps, limits and the transcription need nothing of their own: the optimiser frees
    its initial value within ``bounds`` as it does the VSA's initial stiffness.
    """

    key: str  # DesignSpace's field: stiffness, spring_inertia
    prefix: str  # of the state names: lnK1, lnK2, ... (the natural logarithm of the value in SI units)
    symbol: ca.SX  # (n,)
    bounds: tuple[float, float]  # of the value
    nominal: tuple[float, ...]  # the actuator's value per joint (the rest state holds it)

class ConstantStates:
    """The design and error states of ``System`` (module docstring)."""

    n: int
    x: ca.SX
    kind: Any
    design: Any
    design_parameters: tuple[DesignParameter, ...] = ()
    uncertain: bool = False  # an uncertain model: relative errors of its parameters as constant states (a BSA's)
    _errors: Sequence[tuple[str, ca.SX]] = ()  # (key, symbols) of those error states, in their order in x

    def _designed(self, key: str, prefix: str, nominal: tuple[float, ...]) -> ca.SX | ca.DM:
        """A per-joint parameter: its value (DM), or exp of a new design symbol if ``design`` frees it."""
        bounds = None if self.design is None else getattr(self.design, key)
        if bounds is None:
            return ca.DM(nominal)
        sym = ca.SX.sym(prefix, self.n)
        self.design_parameters += (DesignParameter(key, prefix, sym, bounds, tuple(nominal)),)
        return ca.exp(sym)

    def _error(self, key: str) -> ca.SX:
        """New error states of a parameter (relative errors e, per joint; the model's value times 1 + e)."""
        sym = ca.SX.sym(f"e_{key}", self.n)
        self._errors = [*self._errors, (key, sym)]
        return sym

    def _uncertain_value(self, key: str, nominal: tuple[float, ...]) -> ca.SX | ca.DM:
        """A per-joint actuator parameter: its value, times (1 + its error states) in an uncertain model."""
        return ca.DM(nominal) * (1 + self._error(key)) if self.uncertain else ca.DM(nominal)

    @property
    def error_keys(self) -> tuple[str, ...]:
        """The parameters an uncertain model has error states of, in their order in x (none otherwise)."""
        return tuple(k for k, _ in self._errors)

    def error_state(self, relative: dict[str, tuple[float, ...]]) -> np.ndarray:
        """The error states' values of per-key relative errors (``Sample.relative``), in their order in x."""
        return np.concatenate([np.asarray(relative.get(k, (0.0,) * self.n), float) for k in self.error_keys]) \
            if self._errors else np.zeros(0)

    def _design_check(self, kinds: tuple[str, ...]) -> None:
        for key in () if self.design is None else self.design.keys:
            if key not in kinds:
                raise ValueError(f"design.{key}: the {self.kind} actuator has no {key.replace('_', ' ')}")

    @property
    def design_x(self) -> ca.SX:
        """The constant states, empty without any.

        The design's (the logarithms of the designed parameters) or an uncertain model's error states.
        """
        syms = [p.symbol for p in self.design_parameters] + [sym for _, sym in self._errors]
        return ca.vertcat(*syms) if syms else ca.SX(0, 1)

    def design_names(self) -> tuple[str, ...]:
        """Names of the constant states (``lnK1, lnK2, lnJs1, ...``; ``e_mass1, ..., e_stiffness1, ...``)."""
        return tuple(f"{p.prefix}{i + 1}" for p in self.design_parameters for i in range(self.n)) + \
            tuple(f"e_{k}{i + 1}" for k, _ in self._errors for i in range(self.n))

    def design_slice(self) -> slice:
        """Where the constant states (design or error states) sit in x (always last)."""
        m = (len(self.design_parameters) + len(self._errors)) * self.n
        nx = self.x.shape[0]
        return slice(nx - m, nx)

    def design_values(self, x: ArrayLike) -> dict[str, list[float]]:
        """The designed parameters' values (SI units) at a state, by DesignSpace key."""
        z = np.asarray(x, float).ravel()[self.design_slice()]
        return {p.key: np.exp(z[i * self.n:(i + 1) * self.n]).tolist() for i, p in enumerate(self.design_parameters)}
