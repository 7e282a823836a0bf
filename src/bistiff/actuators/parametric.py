"""An uncertain BSA's error states as NLP parameters: an estimating MPC's re-plans at the nominal size.

``BsaSystem(..., uncertain=True)`` carries the relative errors e of its parameters as constant states, pinned at
a problem's x0: one NLP serves every value, but it carries them at every node and collocation point (a state
vector twice the plant's, and a KKT factor several times the nominal's). ``ErrorParameters`` is the same model
with e taken out of x: its flows, jumps, constraint torques and measures are the uncertain model's own Functions
at x = (plant state, e) (no second copy of the dynamics), each taking e after its own inputs. e is the system's
flow parameter (``System.flow_parameters``), so a transcription makes it an NLP parameter (``flow_call``) and
``at`` gives the model at another e sharing every NLP built for it.
"""

from __future__ import annotations

import copy
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from bistiff.actuators.base import Flow, System
from bistiff.actuators.bsa import BsaSystem
from bistiff.hybrid.modes import Mode
from bistiff.model.functions import sx_function
from bistiff.params import ActuatorKind

__all__ = ["ErrorParameters"]


class ErrorParameters(System):
    """An uncertain BsaSystem with its error states as the flows' parameter (module docstring).

    State and input: the plant's (the uncertain model's x without its error states, its u); ``e`` the error
    values the model stands at (zero at first; ``at``).
    """

    kind = ActuatorKind.BSA
    hybrid = True

    def __init__(self, model: BsaSystem):
        if not isinstance(model, BsaSystem) or not model.uncertain:
            raise ValueError("model: an uncertain BsaSystem (uncertain=True), whose error states become parameters")
        sl = model.design_slice()
        self.model = model
        self.n, self.chain_params, self.chain, self.params = model.n, model.chain_params, model.chain, model.params
        self.motor_lag = model.motor_lag
        self.x, self.u, self.p_e = model.x[:sl.start], model.u, model.x[sl]
        self.state_names, self.input_names = model.state_names[:sl.start], model.input_names
        self.error_names = model.design_names()
        self.e = np.zeros(sl.stop - sl.start)
        self._flows: dict[Mode, Flow] = {}

    def at(self, e: ArrayLike) -> ErrorParameters:
        """The same model at the errors ``e`` (in ``error_names``' order), sharing its flows and every NLP built."""
        e = np.asarray(e, float).ravel()
        if e.size != self.e.size or not np.all(np.isfinite(e)):
            raise ValueError(f"e: {self.e.size} finite relative errors ({', '.join(self.error_names)}), "
                             f"not {e.size} values")
        self.cache("transcriptions")  # made before the copy, which shares the caches (a shallow copy)
        other = copy.copy(self)
        other.e = e.copy()
        return other

    def flow_parameters(self) -> tuple[float, ...]:
        """The error values e: the flows', jumps' and measures' input after their own (an NLP parameter)."""
        return tuple(float(v) for v in self.e)

    @property
    def _z(self) -> ca.SX:
        """The uncertain model's state: the plant's and the error symbols."""
        return ca.vertcat(self.x, self.p_e)

    def flow(self, mode: Mode | str | None = None) -> Flow:
        """The Flow of a mode: f (x, u, e), g (x, e), extra (x, u, e), the uncertain model's at (x, e)."""
        if isinstance(mode, str):
            mode = Mode.parse(mode, self.n)
        if not (isinstance(mode, Mode) and mode.n == self.n):
            raise ValueError(f"mode {mode}: not a mode of the {self.kind} system")
        if mode not in self._flows:
            F, z, nx = self.model.flow(mode), self._z, self.nx
            tag = mode.name.replace("-", "_")
            x_plus, Lam = F.g(z)
            self._flows[mode] = Flow(
                mode=mode,
                f=sx_function(f"f_{tag}", [self.x, self.u, self.p_e], [F.f(z, self.u)[:nx]], ["x", "u", "e"],
                              ["xdot"]),
                g=sx_function(f"g_{tag}", [self.x, self.p_e], [x_plus[:nx], Lam], ["x", "e"], ["x_plus", "Lam"]),
                extra=sx_function(f"lam_{tag}", [self.x, self.u, self.p_e], [F.extra(z, self.u)], ["x", "u", "e"],
                                  ["lam"]))
        return self._flows[mode]

    def _measures(self, mode: Any) -> dict[str, ca.Function]:
        """The uncertain model's measures, (x, u, e) -> values."""
        z = self._z
        return {kind: ca.Function(kind, [self.x, self.u, self.p_e], [fn(z, self.u)])
                for kind, fn in self.model.measures(mode).items()}

    @cached_property
    def tcp(self) -> ca.Function:
        """``(x, u) -> (p, v, speed)``, the model's (the link lengths carry no error: it does not depend on e)."""
        out = self.model.tcp(self._z, self.u)
        if any(ca.depends_on(o, self.p_e) for o in out):
            raise ValueError("tcp: the uncertain model's TCP depends on its errors (only lengths would)")
        return sx_function("tcp", [self.x, self.u], list(out), ["x", "u"], ["p", "v", "speed"])

    @property
    def has_clutches(self) -> bool:
        """A BSA's."""
        return True

    @property
    def has_spring(self) -> bool:
        """A BSA's."""
        return True

    def link_motion(self) -> tuple[ca.SX, ca.SX]:
        """Not here: energies and powers depend on e (the uncertain model's, ``model``, at x = (state, e))."""
        raise NotImplementedError("ErrorParameters: energies and powers are the uncertain model's (.model), "
                                  "at the state with the errors appended")

    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The BSA's motor velocity bounds."""
        return self.model.input_bounds()

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The plant's (the uncertain model's without its error states)."""
        lo, hi = self.model.state_bounds()
        return lo[:self.nx], hi[:self.nx]

    def describe(self) -> dict:
        """Parameters, for provenance: the uncertain model's and the errors it stands at."""
        return {**self.model.describe(), "error_parameters": dict(zip(self.error_names, self.e.tolist(),
                                                                      strict=True))}
