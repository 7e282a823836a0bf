"""Each sample's bound (``oracle``): the plan's problem solved again on the sample's plant.

A sample's plant is the nominal robot with relative errors of its links' masses, inertias and centres of mass
and of its springs' stiffnesses and inertias (``spec.plant_of``). Built as a robot of its own, every sample is
a new NLP (its transcription and Ipopt solvers: most of a re-plan's time); the same plant is the
uncertain model at the sample's errors, whose errors are the NLP's parameters
(``bistiff.actuators.parametric.ErrorParameters``): one NLP per process serves every sample of a planar BSA
(the same Functions: the bound equal to the plant's at rounding, a test). Spatial chains, whose plants scale
their inertia tensors, re-plan on the plant as built.
"""

from __future__ import annotations

import numpy as np

from bistiff.engine.cases import worker_cache
from bistiff.params import ChainParams
from bistiff.robustness.spec import RELATIVE, RobustnessSpec, Sample

__all__ = ["oracle", "shared_plant"]


def shared_plant(exp, spec: RobustnessSpec, s: Sample, lag: float):
    """The sample's plant as the uncertain model at its errors (one NLP for all samples), or None.

    None where the chain is not planar or the uncertain model lacks an error the sample has (then the plant as
    built re-plans).
    """
    from bistiff.actuators.bsa import BsaSystem
    from bistiff.actuators.parametric import ErrorParameters

    if not isinstance(exp.chain, ChainParams) or exp.actuator is None:
        return None

    def build():
        return ErrorParameters(BsaSystem(exp.chain, exp.actuator, motor_lag=lag, uncertain=True))

    model = worker_cache("robustness.bound", (exp.chain, exp.actuator, lag), build)
    uncertain = model.model
    scaled = {k for k in RELATIVE if k != "torque_max" and any(v != 0 for v in s.relative.get(k, ()))}
    if not scaled <= set(uncertain.error_keys):
        return None
    return model.at(uncertain.error_state(s.relative))


def oracle(exp, plan, plant, s: Sample, spec: RobustnessSpec) -> dict:
    """The plan's problem solved again on the sample's plant (from its initial state, warm-started from the plan).

    The fastest motion of the same mode sequence within the same bounds and limits that a controller knowing
    the plant exactly could make (ideal clutches, no timing error): what bounds every controller's speed on
    that sample. A motor lag starting from rest is part of the plant: the re-plan is made on the plant with
    the lag as a state (``System.with_motor_lag``), its motors at rest at t = 0, so it plans the commands of
    the lagged motors; a lag "settled" at the first command (whose start the plant leaves to the controller)
    is not modelled, the bound then the plant's with ideal motors (higher: every lagged motion is one of the
    ideal motors'). Its speed and first switch instant (None if Ipopt fails), Ipopt's status, the solve step it
    reports and whether the lag was modelled. The plant is the shared uncertain model at the sample's errors
    where there is one (``shared_plant``).
    """
    from bistiff.ocp.solve import solve

    x0 = plan.x0 + np.asarray(s.x0_offset, float)
    lagged = spec.motor_lag > 0 and spec.motor_start == "rest"
    shared = shared_plant(exp, spec, s, spec.motor_lag if lagged else 0.0)
    if shared is not None:
        plant = shared
    elif lagged:
        plant = plant.with_motor_lag(spec.motor_lag)
    if lagged:
        x0, plan = plant.with_motor_velocity(x0, np.zeros(plant.nu)), plan.with_motor_velocity(plant)
    r = solve(exp.problem(plant, x0=x0), exp.method, exp.ipopt, initial_guess=plan, throw=False)
    return {"v_tcp": r.v_tcp if r.success else None, "ipopt_status": r.status, "reported_step": r.reported_step,
            "lag_modelled": lagged, "switched_at": r.switch_times[0] if r.success and r.switch_times else None}
