"""The robustness study's reference: the experiment's plan and what its controllers are built on.

``planned(data)`` solves an experiment's problem once per process (``bistiff.engine.cases.worker_cache``) and
returns a ``Planned``: the experiment, its BSA system, the plan, the plan's reference trajectory and its hybrid
LQR. The study's chunks and sweeps, the MPC's rows and the re-planned bound all read the same record;
``disturbance_of`` is a sample's disturbance of the plant loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import cast

from bistiff.actuators.bsa import BsaSystem
from bistiff.control.lqr import HybridLqr, Reference, hybrid_lqr, plan_reference
from bistiff.control.plant_loop import Disturbance
from bistiff.control.replan import Replanner
from bistiff.engine.cases import worker_cache
from bistiff.errors import ConfigError
from bistiff.experiments.config import Experiment, parse
from bistiff.experiments.simulate_table import FrictionSpec
from bistiff.ocp.result import OcpResult
from bistiff.params import ClutchParams
from bistiff.robustness.spec import RobustnessSpec, Sample, plant_of, robustness_spec

__all__ = ["Planned", "planned", "disturbance_of", "sample_clutch"]


@dataclass(frozen=True)
class Planned:
    """An experiment's nominal plan with its reference and LQR (the study's common ground)."""

    experiment: Experiment
    system: BsaSystem
    plan: OcpResult
    reference: Reference  # the plan sampled for the controllers (``bistiff.control.lqr.plan_reference``)
    lqr: HybridLqr  # the hybrid LQR for the table's motor lag, with its weights (``lqr_for``)
    designs: dict = field(default_factory=dict, compare=False, repr=False)  # (lag, start) -> LQR (``lqr_for``)
    # with [actuator] motor_lag: the plan as made, the lag a state (``plan`` is it without: the commands and the
    # motion a plant that lags by itself plays and makes), what the MPC re-plans from
    lagged: OcpResult | None = None

    @property
    def mpc_plan(self) -> OcpResult:
        """The plan the MPC starts from: on its model (with the declared motor lag as a state, if any)."""
        return self.plan if self.lagged is None else self.lagged

    def lqr_for(self, motor_lag: float, motor_start: str = "rest") -> HybridLqr:
        """The hybrid LQR for a plant whose motors lag by ``motor_lag`` (s): designed on that model.

        Along the motion the lagged plant makes under the plan (``plan_reference(..., motor_lag=...)``), its
        states the motor velocities too; without a lag, ``lqr``'s own design on the plan. Made once per lag.
        """
        key = (float(motor_lag), motor_start) if motor_lag > 0 else (0.0, "rest")
        if key not in self.designs:
            spec = robustness_spec(self.experiment)
            lagged = plan_reference(self.system, self.plan, motor_lag=motor_lag, motor_start=motor_start)
            self.designs[key] = hybrid_lqr(self.system.with_motor_lag(motor_lag), lagged, spec.weights(),
                                           hold_bounds=spec.lqr_hold_bounds)
        return self.designs[key]

    def plant(self, s: Sample) -> BsaSystem:
        """Sample ``s``'s perturbed plant (``bistiff.robustness.spec.plant_of``)."""
        return plant_of(self.experiment.chain, self.system.params, s)

    def replanner(self) -> Replanner:
        """The MPC's re-planner of the plan: the experiment's problem, method and Ipopt options, the table's MPC."""
        exp = self.experiment
        model = self.system if self.lagged is None else exp.bsa_system()  # the declared lag a state of its plans
        return Replanner(exp.problem(model), exp.method, exp.ipopt, robustness_spec(exp).mpc())

    @property
    def friction(self) -> FrictionSpec:
        """The experiment's friction clutches ([simulate.friction]); ConfigError when it has none."""
        fr = self.experiment.simulate.friction
        if fr is None:
            raise ConfigError(f"{self.experiment.name}: no [simulate.friction] table (the friction clutches)")
        return fr


def planned(data: dict) -> Planned:
    """The ``Planned`` of an experiment file's data (``Experiment.source``): solved once per process."""

    def build() -> Planned:
        from bistiff.ocp.solve import solve

        exp = parse(data)
        model = exp.bsa_system()  # with [actuator] motor_lag, the lag a state
        made = solve(exp.problem(model), exp.method, exp.ipopt)
        lagged = made if model.motor_lag > 0 else None
        # the plant loop lags by itself: its system has ideal motors
        system = cast(BsaSystem, model.with_motor_lag(0.0)) if lagged is not None else model
        plan = made.without_motor_velocity(model)
        ref = plan_reference(system, plan)
        spec = robustness_spec(exp)
        unlagged = hybrid_lqr(system, ref, spec.weights(), hold_bounds=spec.lqr_hold_bounds)
        p = Planned(exp, system, plan, ref, unlagged, designs={(0.0, "rest"): unlagged}, lagged=lagged)
        return replace(p, lqr=p.lqr_for(spec.motor_lag, spec.motor_start))

    return worker_cache("robustness.plan", data, build)


def disturbance_of(spec: RobustnessSpec, s: Sample) -> Disturbance:
    """Sample ``s``'s disturbance of the plant loop: its offsets and jitter, the table's lags, noise and delays."""
    return Disturbance(x0_offset=s.x0_offset, motor_lag=spec.motor_lag, motor_start=spec.motor_start,
                       noise=spec.noise, delay=spec.delay,
                       clutch_latency=spec.clutch_latency, clutch_jitter=s.clutch_jitter, seed=s.index)


def sample_clutch(clutch: ClutchParams, s: Sample | None) -> ClutchParams:
    """The friction clutches of sample ``s``'s plant: the capacity off by its ``torque_max`` error (None: nominal)."""
    if s is None:
        return clutch
    return replace(clutch, torque_max=clutch.torque_max * (1 + s.relative["torque_max"][0]))
