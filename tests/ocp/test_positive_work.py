"""A budget of positive motor work (``Limits.positive_work``): an epigraph of max(P, 0) in the transcription,
exact when it binds, inactive when it does not, held on the replay, and a curve that cannot fall."""

import pytest

from bistiff.analysis.power import work_summary
from bistiff.errors import ConfigError
from bistiff.experiments.config import loads, shipped
from bistiff.ocp.problem import Limits
from bistiff.ocp.solve import solve
from bistiff.ocp.tighten import replay_peaks
from bistiff.paper.energy import budget_curve


@pytest.fixture(scope="module")
def bsa():
    exp = shipped("sim1", intervals=(12, 6))
    res = solve(exp.problem(), exp.method, exp.ipopt)
    return exp, res, float(sum(work_summary(res.replay(exp.system()), 2).positive))


def _bounded(exp, res, budget):
    return solve(exp.problem().with_(limits=Limits(positive_work=budget)), exp.method, exp.ipopt,
                 initial_guess=res, throw=False)


def test_a_budget_above_the_optimums_work_changes_nothing(bsa):
    exp, res, work = bsa
    r = _bounded(exp, res, 1.5 * work)
    assert r.success and r.v_tcp == pytest.approx(res.v_tcp, rel=1e-7)
    # the plan's own quadrature of max(P, 0) (the report's measure), not the slacks' larger integral
    assert r.peaks["positive_work"][0] == pytest.approx(work, rel=1e-3)


def test_a_binding_budget_holds_on_the_replay_and_costs_speed(bsa):
    exp, res, work = bsa
    budget = 0.6 * work
    r = _bounded(exp, res, budget)
    tr = r.replay(exp.system())
    replayed = replay_peaks(exp.system(), tr)["positive_work"][0]
    assert r.success and replayed == pytest.approx(sum(work_summary(tr, 2).positive))
    assert budget * (1 - 1e-3) <= replayed <= budget * (1 + 1e-3)  # binding, and held
    assert r.v_tcp < res.v_tcp - 0.2


def test_the_speed_energy_curve_does_not_fall(bsa):
    """A larger budget keeps the smaller one's optimum feasible: the best speed cannot fall with the budget."""
    exp, res, work = bsa
    rows = budget_curve(exp, res, (3.0, 6.0, 9.0, 12.0), progress=lambda _: None)
    speeds = [r.replay_v_tcp for r in rows]
    assert [r.budget for r in rows] == [3.0, 6.0, 9.0, 12.0]
    assert all(a < b for a, b in zip(speeds[:2], speeds[1:3], strict=True)) and speeds[3] >= speeds[2]
    assert [r.row()["binding"] for r in rows] == [True, True, True, False]
    assert speeds[3] == pytest.approx(res.v_tcp, rel=1e-6)


def test_the_experiment_file_takes_a_budget():
    head = '[robot]\npreset = "paper"\n[actuator]\nkind = "vsa"\n[problem]\nt_f = 0.2\n[limits]\n'
    exp = loads(head + 'positive_work = 8.0\n')
    assert exp.limits.positive_work == 8.0 and exp.problem().limits.kinds == ("positive_work",)
    with pytest.raises(ConfigError, match="positive_work"):
        loads(head + 'positive_work = [1, 2]\n')
    with pytest.raises(ConfigError, match="positive_work"):
        loads(head + 'positive_work = -1.0\n')
