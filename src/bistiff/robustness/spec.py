"""The ``[robustness]`` table: what differs between the model and the robot, sample by sample.

Relative parameter errors (``mass``, ``inertia``, ``com``, ``stiffness``, ``spring_inertia``) are uniform
in [-r, r] per link or joint: the plant's value is the model's times (1 + e). ``x0_offset`` is the
standard deviation (rad) of a Gaussian offset of the initial motor and link angles; ``clutch_jitter`` the
half-width (s) of a uniform timing error per switch (a clutch acts that much after its command plus
``clutch_latency``, never before it). ``motor_lag``, ``noise``, ``delay`` and ``clutch_latency`` are fixed for
every sample. ``switch_lead``: how long before the plan's instant the time-triggered controllers (open loop,
time-triggered LQR, MPC) command a switch: "auto" (the middle of the clutch's lateness range, so a switch acts
within half of it of the plan, ``bistiff.control.closed_loop.lead_of``) or a time in s (0: at the instant).
Samples are drawn from one seeded generator in a fixed order: the same seed gives the same samples, on any
machine and in any number of processes.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Literal

import numpy as np

from bistiff.actuators.base import System
from bistiff.actuators.bsa import BsaSystem
from bistiff.control.replan import MPC_SOLVERS, SWITCHES, Switch
from bistiff.errors import ConfigError
from bistiff.experiments.experiment import Experiment
from bistiff.experiments.fields import build, given, study_table
from bistiff.model.spatial import SpatialChainParams
from bistiff.ocp.warm import Solver
from bistiff.params import ActuatorKind, BsaParams, ChainParams, check_number

__all__ = ["RobustnessSpec", "KEYS", "RELATIVE", "CONTROLLERS", "DEFAULT_CONTROLLERS", "draw", "plant_of", "Sample",
           "robustness_spec"]

KEYS = ("mass", "inertia", "com", "stiffness", "spring_inertia", "x0_offset", "motor_lag", "noise", "delay",
        "clutch_latency", "clutch_jitter", "torque_max", "samples", "seed", "one_factor", "oracle", "controllers",
        "lqr_q", "lqr_r", "lqr_q_final", "lqr_hold_bounds", "motor_start", "mpc_period", "mpc_max_iter", "mpc_switch",
        "realtime",
        "mpc_replan_in_ramps", "mpc_solver", "mpc_estimate", "mpc_compiled", "mpc_torque_noise", "switch_lead")

RELATIVE = ("mass", "inertia", "com", "stiffness", "spring_inertia")
CONTROLLERS = ("open_loop", "lqr_time", "lqr_state", "mpc")
DEFAULT_CONTROLLERS = ("open_loop", "lqr_time", "lqr_state")  # the MPC re-plans every 5 ms: asked for by name
FLAGS = ("one_factor", "oracle", "realtime", "mpc_replan_in_ramps", "mpc_estimate", "mpc_compiled", "lqr_hold_bounds")
PRIOR_FLOOR = 1e-3  # the estimating MPC's prior std of a parameter the table does not perturb (relative)


@dataclass(frozen=True, kw_only=True)
class RobustnessSpec:
    """The distributions of the perturbations (module docstring) and the study's size."""

    mass: float = 0.0
    inertia: float = 0.0
    com: float = 0.0
    stiffness: float = 0.0
    spring_inertia: float = 0.0
    x0_offset: float = 0.0  # rad, standard deviation
    motor_lag: float = 0.0  # s
    motor_start: str = "rest"  # with a lag: the motor at rest at t = 0, or "settled" at its first command
    noise: float = 0.0  # standard deviation, state units
    delay: float = 0.0  # s
    clutch_latency: float = 0.0  # s
    clutch_jitter: float = 0.0  # s, half-width
    switch_lead: float | str = "auto"  # s before the plan's instant a time-triggered switch is commanded, or "auto"
    torque_max: float = 0.0  # relative error of the clutch capacity M_max (the friction model), every clutch alike
    samples: int = 100
    seed: int = 0
    one_factor: bool = True  # also sweep each perturbation alone (``bistiff.robustness.run``)
    oracle: bool = True  # also re-plan on every sample's plant: what any controller could reach at best
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS  # which of them to run
    mpc_period: float = 0.005  # s between the MPC's re-plans (``bistiff.control.mpc``)
    mpc_max_iter: int = 20  # SQP steps (Ipopt iterations) per MPC step at most
    mpc_switch: Switch = "plan"  # the MPC's clutch switch: when its plan's stage ends, or by the state trigger
    realtime: bool = False  # the MPC's plans apply only after their measured solve time
    mpc_replan_in_ramps: bool = True  # friction clutches: the MPC re-plans while a switch's ramps are under way
    # a real-time iteration of the multiple shooting (``bistiff.control.shooting_mpc``), or of the collocation ("rti":
    # one ``bistiff.nlp.sqp`` step), "sqp", "ipopt"
    mpc_solver: Solver | Literal["shooting"] = "shooting"
    mpc_estimate: bool = False  # the MPC estimates the model errors on line (``bistiff.control.estimate``)
    # its functions as machine code (``bistiff.nlp.compiled``): unset, the shooting blocks compiled where a C compiler
    # is (``MpcOptions.compiled``); true, also the collocation's KKT functions and the estimator; false, none
    mpc_compiled: bool | None = None
    mpc_torque_noise: float | None = None  # Nm: the estimate also reads a spring-torque sensor this noisy (or none)
    lqr_q: tuple[float, ...] | None = None  # the LQR's state weights, one per state (``LqrWeights``)
    lqr_r: float = 1.0  # its input weight, relative to the input bound squared
    lqr_q_final: float = 10.0  # its terminal weight, a multiple of lqr_q
    lqr_hold_bounds: bool = True  # no LQR feedback through an input the plan holds at its bound (``hybrid_lqr``)

    def __post_init__(self) -> None:
        for name in FLAGS:
            if not isinstance(getattr(self, name), bool) and not (name == "mpc_compiled" and self.mpc_compiled is None):
                raise ValueError(f"robustness.{name} = {getattr(self, name)!r}: must be true or false")
        if self.motor_start not in ("rest", "settled"):
            raise ValueError(f"robustness.motor_start = {self.motor_start!r}: must be 'rest' or 'settled'")
        c = self.controllers
        if (not isinstance(c, (list, tuple)) or not c or any(x not in CONTROLLERS for x in c)
                or len(set(c)) != len(c)):
            raise ValueError(f"robustness.controllers = {c!r}: must be a list of distinct names of "
                             f"{', '.join(CONTROLLERS)}")
        object.__setattr__(self, "controllers", tuple(x for x in CONTROLLERS if x in c))
        if self.lqr_q is not None:
            if not isinstance(self.lqr_q, (list, tuple)) or not self.lqr_q:
                raise ValueError(f"robustness.lqr_q = {self.lqr_q!r}: must be a list of weights, one per state")
            for i, v in enumerate(self.lqr_q):
                check_number("robustness", f"lqr_q[{i}]", v, low=0.0, strict=False, high=1e12)
            object.__setattr__(self, "lqr_q", tuple(float(v) for v in self.lqr_q))
        check_number("robustness", "mpc_period", self.mpc_period, low=0.0, high=1.0, unit="s")
        if isinstance(self.mpc_max_iter, bool) or not isinstance(self.mpc_max_iter, int) or self.mpc_max_iter < 1:
            raise ValueError(f"robustness.mpc_max_iter = {self.mpc_max_iter!r}: must be an integer >= 1")
        if self.mpc_switch not in SWITCHES:
            raise ValueError(f"robustness.mpc_switch = {self.mpc_switch!r}: must be 'plan' or 'state'")
        if self.mpc_solver not in MPC_SOLVERS:
            raise ValueError(f"robustness.mpc_solver = {self.mpc_solver!r}: must be one of "
                             f"{', '.join(MPC_SOLVERS)}")
        if self.mpc_torque_noise is not None:
            check_number("robustness", "mpc_torque_noise", self.mpc_torque_noise, low=0.0, strict=False,
                         high=1e3, unit="Nm")
            if not self.mpc_estimate:
                raise ValueError("robustness.mpc_torque_noise: a sensor of the estimating MPC (mpc_estimate = true)")
        check_number("robustness", "lqr_r", self.lqr_r, low=0.0, high=1e12)
        check_number("robustness", "lqr_q_final", self.lqr_q_final, low=0.0, strict=False, high=1e12)
        if isinstance(self.switch_lead, str) and self.switch_lead != "auto":
            raise ValueError(f"robustness.switch_lead = {self.switch_lead!r}: must be 'auto' or a time >= 0 (s)")
        if not isinstance(self.switch_lead, str):
            check_number("robustness", "switch_lead", self.switch_lead, low=0.0, strict=False, high=1.0, unit="s")
        for f in fields(self):
            if f.name in (*FLAGS, "controllers", "motor_start", "switch_lead") or f.name.startswith(("lqr_", "mpc_")):
                continue
            v = getattr(self, f.name)
            if f.name in ("samples", "seed"):
                if isinstance(v, bool) or not isinstance(v, int) or v < (1 if f.name == "samples" else 0):
                    raise ValueError(f"robustness.{f.name} = {v!r}: must be an integer >= "
                                     f"{1 if f.name == 'samples' else 0}")
                continue
            check_number("robustness", f.name, v, low=0.0, strict=False,
                         high=0.9 if f.name in (*RELATIVE, "torque_max") else 1.0)

    def mpc(self):
        """The MPC's options (``bistiff.control.mpc.MpcOptions``)."""
        from bistiff.control.replan import MpcOptions

        # the estimate's prior: the table's uniform errors' standard deviations, r / sqrt(3)
        prior = tuple(max(getattr(self, k) / np.sqrt(3.0), PRIOR_FLOOR) for k in RELATIVE)
        return MpcOptions(period=self.mpc_period, max_iter=self.mpc_max_iter, realtime=self.realtime,
                          switch=self.mpc_switch, replan_in_ramps=self.mpc_replan_in_ramps, solver=self.mpc_solver,
                          estimate=self.mpc_estimate, estimate_prior=prior, compiled=self.mpc_compiled,
                          torque_noise=self.mpc_torque_noise)

    def lead(self) -> float:
        """The time-triggered controllers' switch lead (s): ``switch_lead``, "auto" the middle of the lateness range."""
        from bistiff.control.closed_loop import lead_of

        return lead_of(self.clutch_latency, self.clutch_jitter) if self.switch_lead == "auto" else \
            float(self.switch_lead)

    def weights(self):
        """The LQR's weights (``bistiff.control.lqr.LqrWeights``)."""
        from bistiff.control.lqr import LqrWeights

        return LqrWeights(q=self.lqr_q, r=self.lqr_r, q_final=self.lqr_q_final)

    def with_(self, **changes) -> RobustnessSpec:
        """A copy with some fields changed."""
        return replace(self, **changes)


def robustness_spec(exp: Experiment) -> RobustnessSpec:
    """The experiment's ``[robustness]`` table, read and checked (once per Experiment); ConfigError if absent or bad."""
    return exp.memo("robustness_spec", lambda: _read(exp))


def _read(exp: Experiment) -> RobustnessSpec:
    rob = study_table(exp.source, "robustness", KEYS, "mass = 0.1, clutch_jitter = 0.005, ...")
    if exp.kind is not ActuatorKind.BSA:
        raise ConfigError(f"robustness: the study runs a bsa's plan and its clutch controllers, not a {exp.kind}")
    spec = build(RobustnessSpec, **given(rob, *KEYS))
    spec = _plant_timing(exp, spec, rob)
    for key in ("clutch_jitter", "clutch_latency", "delay"):  # timing errors beyond the motion say nothing
        v = getattr(spec, key)
        if v >= exp.t_f:
            raise ConfigError(f"robustness.{key} = {v:g} s: must be < problem.t_f = {exp.t_f:g} s (an error that "
                              "large moves a switch out of the motion)")
    return spec


def _plant_timing(exp: Experiment, spec: RobustnessSpec, rob: dict) -> RobustnessSpec:
    """The plant's timing: the table's ``motor_lag`` and ``clutch_latency``, by default ``[actuator]``'s.

    With ``[actuator] motor_lag`` the plan is made for it (a state from rest); the table's value, when given, is
    the plant's (a lag error), else the plant lags as declared. Likewise the latency: the plan's commands are
    issued ``[actuator] clutch_latency`` early (the controllers' switch lead), the plant's clutches act the
    table's ``clutch_latency`` (default the declared one) after them.
    """
    if exp.motor_lag > 0:
        if spec.motor_start != "rest":
            raise ConfigError(f"robustness.motor_start = {spec.motor_start!r}: the plan for actuator.motor_lag "
                              "starts its motors at rest; remove it")
        if spec.mpc_estimate and "mpc" in spec.controllers:
            raise ConfigError("robustness.mpc_estimate: the estimating MPC has no motor-lag state; with "
                              "actuator.motor_lag remove it (the MPC then re-plans with the lag as a state)")
        if "motor_lag" not in rob:
            spec = replace(spec, motor_lag=exp.motor_lag)
    if exp.clutch_latency > 0:
        if "clutch_latency" not in rob:
            spec = replace(spec, clutch_latency=exp.clutch_latency)
        if spec.switch_lead == "auto":  # the controllers lead by the latency they know: the declared one
            from bistiff.control.closed_loop import lead_of

            spec = replace(spec, switch_lead=lead_of(exp.clutch_latency, spec.clutch_jitter))
    return spec


@dataclass(frozen=True)
class Sample:
    """One draw: the relative errors per link / joint, the initial offset (nx,) and the clutch jitter."""

    index: int
    relative: dict[str, tuple[float, ...]]
    x0_offset: tuple[float, ...]
    clutch_jitter: tuple[float, ...]

    def row(self) -> dict:
        """Flat, for samples.csv."""
        out: dict = {"sample": self.index}
        for k, v in self.relative.items():
            out.update({f"{k}{i + 1}": x for i, x in enumerate(v)})
        out.update({f"x0_{i + 1}": x for i, x in enumerate(self.x0_offset)})
        out.update({f"clutch_jitter{i + 1}": x for i, x in enumerate(self.clutch_jitter)})
        return out


def draw(spec: RobustnessSpec, system: System, n_switches: int) -> list[Sample]:
    """``spec.samples`` samples, from ``spec.seed`` (in order: a sample's values depend only on its index)."""
    out = []
    for k in range(spec.samples):
        rng = np.random.default_rng([spec.seed, k])
        rel = {name: tuple(float(x) for x in rng.uniform(-1, 1, system.n) * getattr(spec, name)) for name in RELATIVE}
        x0 = np.zeros(system.nx)
        angles = [i for i, s in enumerate(system.state_names) if s.startswith("theta") or
                  (s.startswith("q") and s[1:].isdigit())]  # the motor and link angles
        x0[angles] = rng.normal(0.0, 1.0, len(angles)) * spec.x0_offset
        jitter = tuple(float(x) for x in rng.uniform(-1, 1, n_switches) * spec.clutch_jitter)
        rel["torque_max"] = (float(rng.uniform(-1, 1) * spec.torque_max),) * system.n  # drawn last: the rest
        out.append(Sample(k, rel, tuple(float(x) for x in x0), jitter))  # stays as it was without it
    return out


def plant_of(chain: ChainParams | SpatialChainParams, actuator: BsaParams, sample: Sample) -> BsaSystem:
    """The perturbed robot of a sample (a BSA built with its numbers).

    A spatial link's mass, inertia tensor and centre-of-mass offset (from its joint) are scaled as a planar
    link's mass, inertia and centre-of-mass distance.
    """
    r = sample.relative
    plant: ChainParams | SpatialChainParams
    if isinstance(chain, SpatialChainParams):
        scaled = []
        for i, lk in enumerate(chain.links):
            inertia = np.asarray(lk.inertia, float) * (1 + r["inertia"][i])
            com = np.asarray(lk.com, float) * (1 + r["com"][i])
            scaled.append(replace(lk, mass=lk.mass * (1 + r["mass"][i]),
                                  inertia=tuple(map(tuple, inertia)), com=tuple(com)))  # type: ignore[arg-type]
        plant = replace(chain, links=tuple(scaled))
    else:
        plant = replace(chain, links=tuple(
            replace(lk, mass=lk.mass * (1 + r["mass"][i]), inertia=lk.inertia * (1 + r["inertia"][i]),
                    com=lk.com_distance * (1 + r["com"][i])) for i, lk in enumerate(chain.links)))
    act = replace(actuator, stiffness=_scaled(actuator.stiffness, r["stiffness"]),
                  spring_inertia=_scaled(actuator.spring_inertia, r["spring_inertia"]))
    return BsaSystem(plant, act)


def _scaled(values: tuple[float, ...], errors: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(v * (1 + e) for v, e in zip(values, errors, strict=True))
