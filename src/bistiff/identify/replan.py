"""Plan for the plant as identified, and say what the nominal plan keeps there.

A plan is judged on a plant (an experiment: its parameters, ``motor_lag`` and ``clutch_latency``): its commands
played from the plant's start, each clutch command switching the plant's latency later, its motor commands
through the plant's lag (``judge``). ``replan(identified, nominal)`` plans on both and judges both on the
identified plant, the best judge a user has; the study (benchmarks/studies/identify.py) judges them on the
synthetic truth as well. Planning is ``bistiff run``'s (``solve_experiment``, limits held on the replay).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from bistiff.experiments.experiment import Experiment
from bistiff.experiments.runner import solve_experiment
from bistiff.ocp.tighten import hold_on_replay
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule

__all__ = ["Plan", "plan_for", "judge", "replan"]


@dataclass(frozen=True)
class Plan:
    """What a robot is given: motor commands and clutch commands as issued, and the speed its planner expects."""

    controls: Controls
    commands: Schedule | None
    v_planned: float  # m/s, the optimiser's final TCP speed on the plant it planned for


def plan_for(exp: Experiment, progress: Callable[[str], None] = lambda _m: None) -> Plan:
    """``bistiff run``'s plan of ``exp`` (its limits held on the replay), its clutch commands as issued."""
    system = exp.system()
    res = hold_on_replay(exp.problem(system), exp.method, exp.ipopt, solve_experiment(exp, system, progress),
                         progress=progress).result
    return Plan(res.controls(), exp.issued(res.schedule()), res.v_tcp)


def judge(plan: Plan, plant: Experiment) -> float:
    """The final TCP speed (m/s) ``plan`` reaches on ``plant``, from the plant's start."""
    system = plant.system()
    return simulate(system, plant.start_state(system), plan.controls, plant.acting(plan.commands)).final("v_tcp")


def replan(identified: Experiment, nominal: Experiment, progress: Callable[[str], None] = lambda _m: None) -> dict:
    """The plan on the identified plant and the nominal plan, both judged on the identified plant.

    ``identified_plan`` / ``nominal_plan``: each ``v_planned`` (what its planner expected) and ``v_on_identified``;
    ``nominal_keeps``: the nominal plan's speed there over the identified plan's.
    """
    progress("identify: planning on the identified plant and on the nominal one ...")
    ours, theirs = plan_for(identified, progress), plan_for(nominal, progress)
    v_ours, v_theirs = judge(ours, identified), judge(theirs, identified)
    return {"judge": "identified",
            "identified_plan": {"v_planned": ours.v_planned, "v_on_identified": v_ours},
            "nominal_plan": {"v_planned": theirs.v_planned, "v_on_identified": v_theirs},
            "nominal_keeps": v_theirs / v_ours}
