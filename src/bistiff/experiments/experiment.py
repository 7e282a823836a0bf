"""The typed, validated experiment that the loader (``bistiff.experiments.config``) builds from a file."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from bistiff.actuators.base import System
from bistiff.actuators.bsa import BsaSystem
from bistiff.actuators.rigid import RigidSystem
from bistiff.actuators.sea import SeaSystem
from bistiff.actuators.vsa import VsaSystem
from bistiff.errors import ConfigError
from bistiff.experiments.simulate_table import FrictionSpec, SimulateSpec, simulate_spec
from bistiff.hybrid.modes import Mode
from bistiff.model.spatial import SpatialChainParams
from bistiff.ocp.objectives import Objective
from bistiff.ocp.problem import MIN_DURATION, Collocation, IpoptOptions, Limits, OcpProblem
from bistiff.params import ActuatorKind, BsaParams, ChainParams, DesignSpace, RigidParams, SeaParams, VsaParams
from bistiff.simulate.inputs import Schedule

__all__ = ["Experiment", "SimulateSpec", "FrictionSpec", "ACTUATORS", "ConfigError"]

ActuatorParams = BsaParams | VsaParams | SeaParams | RigidParams
# the file's actuator.kind -> its parameter object (the file boundary: strings become kinds here)
ACTUATORS = {ActuatorKind.BSA: BsaParams, ActuatorKind.VSA: VsaParams, ActuatorKind.SEA: SeaParams,
             ActuatorKind.RIGID: RigidParams}


@dataclass(frozen=True, kw_only=True)
class Experiment:
    """A validated experiment: a robot, an actuator, an optimal-control problem, a method, solver options."""

    name: str
    chain: ChainParams | SpatialChainParams
    actuator: ActuatorParams
    t_f: float  # s
    modes: tuple[Mode, ...] | None
    objective: Objective
    durations: tuple[float, ...] | None = None
    free_durations: bool = True
    min_duration: float = MIN_DURATION  # s
    t_f_bounds: tuple[float, float] | None = None
    state_bounds: dict[str, tuple[float, float]] | None = None
    limits: Limits | None = None
    q0: tuple[float, ...] | None = None  # rad, the start configuration (default: 0)
    start: str | None = None  # "rest" or "equilibrium" (default: equilibrium where gravity loads a joint at q0)
    multistart: bool = False  # solve from every pattern of motor directions (bistiff.ocp.directions)
    motor_lag: float = 0.0  # s, the motors' first-order velocity lag: a state the plan starts at rest
    clutch_latency: float = 0.0  # s, from a clutch command to its switch: commands issued this early
    method: Collocation = field(default_factory=Collocation)
    ipopt: IpoptOptions = field(default_factory=IpoptOptions)
    source: dict = field(default_factory=dict, compare=False)
    base_dir: Path | None = field(default=None, compare=False)  # the file's folder: relative paths start there

    @property
    def simulate(self) -> SimulateSpec:
        """The ``[simulate]`` table, read and checked when a command uses it.

        Those are ``simulate``, the robustness study (its friction clutches) and ``check``: ``run`` never reads
        it, so a table written for another horizon does not stop it.
        """
        return self.memo("simulate", lambda: simulate_spec(self.source, self.kind, modes=self.modes, t_f=self.t_f,
                                                           base_dir=self.base_dir))

    @property
    def kind(self) -> ActuatorKind:
        """The actuator kind: bsa, vsa, sea or rigid."""
        return next(k for k, cls in ACTUATORS.items() if isinstance(self.actuator, cls))

    def system(self) -> System:
        """The robot + actuator system (built once per Experiment object)."""
        return self.memo("system", self.system_with)

    def memo(self, name: str, build: Callable[[], Any]) -> Any:
        """``build()``, once per Experiment object and ``name`` (what a study derives from it, e.g. a system)."""
        key = f"_memo_{name}"
        if key not in self.__dict__:
            self.__dict__[key] = build()
        return self.__dict__[key]

    def system_with(self, values: dict[str, list[float]] | None = None, *,
                    design: DesignSpace | None = None) -> System:
        """A new system with actuator parameters replaced (``{"stiffness": [...], ...}``) or designed."""
        a = replace(self.actuator, **{k: tuple(v) for k, v in (values or {}).items()})  # type: ignore[arg-type]
        if isinstance(a, RigidParams):
            return RigidSystem(self.chain, motor_velocity_max=a.motor_velocity_max)
        if isinstance(a, VsaParams):
            return VsaSystem(self.chain, a)
        try:
            return {ActuatorKind.BSA: BsaSystem, ActuatorKind.SEA: SeaSystem}[self.kind](self.chain, a, design,
                                                                                       motor_lag=self.motor_lag)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None

    @property
    def n_stages(self) -> int:
        """Number of stages of the problem (one without clutch modes)."""
        return len(self.modes) if self.modes else 1

    def intervals(self) -> tuple[int, ...]:
        """Collocation intervals of each stage."""
        return self.method.per_stage(self.n_stages)

    def bsa_system(self) -> BsaSystem:
        """The system, which must be a BSA (clutches), else ConfigError."""
        system = self.system()
        if not isinstance(system, BsaSystem):
            raise ConfigError(f"actuator.kind = {self.kind!r}: this needs clutches (the bsa actuator)")
        return system

    def friction(self) -> FrictionSpec:
        """The ``[simulate.friction]`` table, which must be there, else ConfigError."""
        if self.simulate.friction is None:
            raise ConfigError("simulate.friction: missing; add a [simulate.friction] table (torque_max, ...)")
        return self.simulate.friction

    def problem(self, system: System | None = None, **changes: Any) -> OcpProblem:
        """The OcpProblem of this experiment (``changes`` override fields, e.g. ``t_f=0.4``)."""
        system = self.system() if system is None else system
        fields_: dict[str, Any] = dict(t_f=self.t_f, objective=self.objective, modes=self.modes or (None,),
                       durations=self.durations, free_durations=self.free_durations,
                       min_duration=self.min_duration, t_f_bounds=self.t_f_bounds, state_bounds=self.state_bounds,
                       limits=self.limits, first_stage_min=self.clutch_latency)
        fields_.update(changes)
        if "x0" not in fields_ and (self.q0 is not None or self.start is not None):
            fields_["x0"] = self.start_state(system)
        try:
            return OcpProblem(system=system, **fields_)
        except ValueError as exc:
            msg = str(exc)
            raise ConfigError(msg if msg.startswith(("problem.", "limits.")) else f"problem: {msg}") from None

    def start_state(self, system: System | None = None):
        """The state at t = 0 (``bistiff.experiments.start``): at rest at q0, springs relaxed or holding gravity."""
        from bistiff.experiments.start import default_start, start_state

        system = self.system() if system is None else system
        start = self.start or default_start(system, self.q0)
        return start_state(system, self.q0, start, self.modes[0] if self.modes else None)

    def issued(self, schedule: Schedule | None) -> Schedule | None:
        """The clutch commands of a planned ``schedule``: each issued ``clutch_latency`` before its switch."""
        if schedule is None or self.clutch_latency == 0:
            return schedule
        try:
            return schedule.shifted(-self.clutch_latency)
        except ValueError as exc:
            raise ConfigError(f"actuator.clutch_latency = {self.clutch_latency:g} s: {exc}; its command would "
                              "precede the motion (a first stage at least that long: problem.durations or "
                              "min_duration)") from None

    def acting(self, commands: Schedule | None) -> Schedule | None:
        """The switches of clutch ``commands`` as issued: each ``clutch_latency`` after its command."""
        return None if commands is None else commands.shifted(self.clutch_latency)

    def with_intervals(self, intervals: int | tuple[int, ...]) -> Experiment:
        """The same experiment on another grid."""
        return replace(self, method=replace(self.method, intervals=intervals))

    def fingerprint(self) -> str:
        """A hash of the experiment's content (what makes two runs the same experiment)."""
        return hashlib.sha256(json.dumps(self.source, sort_keys=True, default=str).encode()).hexdigest()[:16]
