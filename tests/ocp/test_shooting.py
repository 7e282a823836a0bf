"""Multiple shooting (``bistiff.ocp.shooting``): the same optimum as the collocation, on the same grid."""

import numpy as np
import pytest

from bistiff.experiments.config import shipped
from bistiff.ocp.problem import Limits
from bistiff.ocp.shooting import Shooting
from bistiff.ocp.solve import solve


@pytest.fixture(scope="module")
def sim1():
    exp = shipped("sim1")
    problem = exp.problem()
    return exp, problem, solve(problem, exp.method, exp.ipopt)


def test_the_shooting_optimum_is_the_collocation_optimum(sim1):
    """From the collocation optimum's commands played by the integrator, Ipopt on the shooting NLP stays there:
    the speed within 1e-7 and the switching time within 1e-7 s (two RK4 steps per interval)."""
    exp, problem, res = sim1
    ms = Shooting(problem, exp.intervals(), substeps=2)
    durations = [st.duration for st in res.stages]
    start = ms.rollout(problem.system.rest_state(), durations, [st.U for st in res.stages])
    assert ms.speed(start) == pytest.approx(res.v_tcp, rel=1e-7)  # the integrator replays the optimum
    r = ms.solve(start)
    assert r.success
    assert r.v_tcp == pytest.approx(res.v_tcp, rel=1e-7)
    assert r.durations[0] == pytest.approx(durations[0], abs=1e-7)
    for U, st in zip(r.U, res.stages, strict=True):
        assert np.abs(U - st.U).max() < 1e-3 * 2.0  # the commands, to the motor bound's 0.1 %


def test_a_rollout_closes_every_gap_and_packs_back(sim1):
    import casadi as ca

    exp, problem, res = sim1
    ms = Shooting(problem, exp.intervals(), substeps=1)
    w = ms.rollout(problem.system.rest_state(), [0.12, 0.08], [np.full((2, n), 1.5) for n in exp.intervals()])
    g = np.asarray(ca.Function("g", [ms.nlp["x"], ms.nlp["p"]], [ms.nlp["g"]])(w, ms.parameters())).ravel()
    assert np.abs(g).max() < 1e-12
    durations, Z, U = ms.unpack(w)
    assert np.array_equal(ms.pack(durations, Z, U), w)
    assert ms.guess_from(res).size == w.size


def test_what_is_not_formulated_is_refused(sim1):
    exp, problem, _ = sim1
    with pytest.raises(ValueError, match="limits"):
        Shooting(problem.with_(limits=Limits(brake_torque=30.0)), exp.intervals())
    with pytest.raises(ValueError, match="intervals"):
        Shooting(problem, (40,))
