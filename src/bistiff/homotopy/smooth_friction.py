"""The frictional clutch model made smooth for the optimiser, and the phases of a commanded schedule.

``phases_of`` cuts a commanded mode schedule into *phases*, the pieces between consecutive breakpoints of the
clutches' capacity ramps (Section II-E: ``ClutchCommands.from_schedule``, the judge's own), over which every
capacity M_j(t) is linear in time. ``SmoothFriction`` is the BSA with a ramp clock r and every clutch slipping
with Coulomb's direction smoothed, zeta_j = -M_j(t) tanh(g_j / eps): one system whose flows are the phases,
at any width eps (``at``), so that one NLP serves every step of the homotopy
(``bistiff.homotopy.friction_plan``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from bistiff.actuators.base import Flow, System
from bistiff.actuators.bsa import BsaSystem
from bistiff.actuators.friction import FrictionModel
from bistiff.hybrid.modes import Mode
from bistiff.model.functions import sx_function
from bistiff.params import ActuatorKind, ClutchParams
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.inputs import Schedule

__all__ = ["Phase", "SmoothFriction", "phases_of"]


@dataclass(frozen=True)
class Phase:
    """A piece of the horizon on which every clutch capacity is linear in time.

    From ``M_start`` to ``M_end`` (2n, Nm) over ``ramp`` seconds (pinned), or constant (``ramp`` None, free
    duration). ``index`` keeps phases of equal capacities apart; ``commanded``: the commanded mode then.
    """

    index: int
    M_start: tuple[float, ...]
    M_end: tuple[float, ...]
    ramp: float | None
    commanded: Mode

    @property
    def name(self) -> str:
        """For the record: the commanded mode and the phase's kind."""
        return f"{self.commanded.name}:{'ramp' if self.ramp is not None else 'hold'}{self.index}"


def phases_of(schedule: Schedule, clutch: ClutchParams, t_f: float) -> tuple[tuple[Phase, ...], tuple[float, ...]]:
    """The phases of a commanded schedule (command times = the schedule's switching times) and their durations.

    ValueError when the ramps of two switches overlap or a ramp runs past t_f (a commanded plan this
    formulation cannot represent).
    """
    cmd = ClutchCommands.from_schedule(schedule, clutch)
    t0 = schedule.times[0]
    cuts = np.unique(np.concatenate([[t0, t_f], cmd.breakpoints()]))
    if cuts[-1] > t_f + 1e-12:
        raise ValueError(f"a clutch ramp ends at {cuts[-1]:.4g} s, after t_f = {t_f:g} s: command the switch earlier")
    phases, durations = [], []
    for k, (a, b) in enumerate(zip(cuts[:-1], cuts[1:], strict=True)):
        Ma, Mb = cmd.capacity(a), cmd.capacity(b)
        ramp = None if np.array_equal(Ma, Mb) else float(b - a)
        mode = [m for t, m in schedule.entries if t <= a + 1e-12][-1]
        phases.append(Phase(k, tuple(map(float, Ma)), tuple(map(float, Mb)), ramp, mode))
        durations.append(float(b - a))
    for p, q in zip(phases, phases[1:], strict=False):
        if p.ramp is not None and q.ramp is not None and p.commanded != q.commanded:
            raise ValueError("the ramps of two switches overlap: command them at least one ramp apart")
    return tuple(phases), tuple(durations)


class SmoothFriction(System):
    """The BSA on friction clutches with smoothed Coulomb friction, one flow per ``Phase`` (module docstring).

    State: the BSA's and the ramp clock ``ramp``; inputs: the motor velocities. Built from the BSA's own
    ``FrictionModel`` (no second copy of the dynamics). Its modes are the ``phases`` of one plan
    (``phases_of``): a phase holds the capacities of its clutches, so the model is built for them.
    """

    kind = ActuatorKind.BSA_FRICTION
    hybrid = True

    def __init__(self, bsa: BsaSystem, eps: float, phases: tuple[Phase, ...]):
        if not eps > 0:
            raise ValueError(f"eps = {eps}: must be > 0 rad/s")
        if not phases or not all(isinstance(p, Phase) for p in phases):
            raise ValueError("phases: give the plan's phases (phases_of)")
        self.bsa, self.eps, self.phases = bsa, float(eps), tuple(phases)
        self.p_eps = ca.SX.sym("eps")  # the width is a parameter of the flows: ``at`` shares them (and the NLPs)
        self.model = FrictionModel(bsa)
        self.chain_params, self.chain, self.n = bsa.chain_params, bsa.chain, bsa.n
        self.clock = ca.SX.sym("ramp")
        self.x = ca.vertcat(bsa.x, self.clock)
        self.u = bsa.u
        self.state_names = (*bsa.state_names, "ramp")
        self.input_names = bsa.input_names

    def at(self, eps: float) -> SmoothFriction:
        """The same model at another smoothing width, sharing its flows and everything built of them.

        The transcriptions and their solvers too: eps is an NLP parameter (``flow_parameters``).
        """
        if not eps > 0:
            raise ValueError(f"eps = {eps}: must be > 0 rad/s")
        self.cache("transcriptions"), self._phase_flows, self.direction  # made before the copy, which shares them
        other = copy.copy(self)  # a shallow copy: the dicts of flows and caches are the same objects
        other.eps = float(eps)
        return other

    def flow_parameters(self) -> tuple[float, ...]:
        """The smoothing width eps (rad/s), the flows' input after (x, u)."""
        return (self.eps,)

    def link_motion(self):
        """Link angles and rates (q, dq) as expressions in (x, u)."""
        return self.bsa.link_motion()

    def spring_terms(self):
        """(spring kinetic, spring potential per joint, P_out per joint, dE_s per joint) in (x, u)."""
        return self.bsa.spring_terms()

    def _motor_power_expr(self):
        return self.bsa._motor_power_expr()

    def input_bounds(self):
        """The BSA's motor velocity bounds."""
        return self.bsa.input_bounds()

    def state_bounds(self):
        """Unbounded (the BSA's) and the clock."""
        lo, hi = self.bsa.state_bounds()
        return np.append(lo, -np.inf), np.append(hi, np.inf)

    @property
    def modes(self) -> tuple[Phase, ...]:  # type: ignore[override]  # a plan's phases, not clutch modes
        """The phases of the plan the model was built for."""
        return self.phases

    def flow(self, mode=None) -> Flow:
        """The Flow of one of its phases (built on first use and kept)."""
        if mode not in self.phases:
            raise ValueError(f"mode {mode}: not a phase of this SmoothFriction (its modes are its phases)")
        if mode not in self._phase_flows:
            self._phase_flows[mode] = self._build_flow(mode)
        return self._phase_flows[mode]

    @cached_property
    def _phase_flows(self) -> dict[Phase, Flow]:
        return {}

    @cached_property
    def direction(self) -> ca.SX:
        """Coulomb's sign made smooth, tanh(g / eps), for every clutch's slip velocity g (2n), eps symbolic."""
        return ca.tanh(ca.DM(self.model.Gamma) @ self.bsa.dxi / self.p_eps)

    def zeta(self, M: ca.SX) -> ca.SX:
        """Every clutch's friction torque at the state, capacities M (2n): -M tanh(g / eps)."""
        return -M * self.direction

    def _capacity(self, phase: Phase) -> ca.SX:
        a, b = ca.DM(phase.M_start), ca.DM(phase.M_end)
        return a + (b - a) * self.clock if phase.ramp is not None else a

    def _build_flow(self, mode) -> Flow:
        phase: Phase = mode
        b = self.bsa
        M = self._capacity(phase)
        z_dot = self.model.stick(0).f(b.x, b.u, M, self.direction)[0]
        rate = 1.0 / phase.ramp if phase.ramp is not None else 0.0
        xdot = ca.vertcat(z_dot[:b.nx], rate)
        tag = f"phase{phase.index}"
        f = sx_function(f"f_{tag}", [self.x, self.u, self.p_eps], [xdot], ["x", "u", "eps"], ["xdot"])
        g = sx_function(f"g_{tag}", [self.x], [ca.vertcat(b.x, 0.0), ca.SX.zeros(0, 1)], ["x"], ["x_plus", "Lam"])
        lam = sx_function(f"lam_{tag}", [self.x, self.u, self.p_eps], [self.zeta(M)], ["x", "u", "eps"], ["lam"])
        return Flow(mode=None, f=f, g=g, extra=lam)

    def describe(self) -> dict:
        """Parameters, for provenance."""
        return {**self.bsa.describe(), "smooth_friction": {"eps": self.eps}}
