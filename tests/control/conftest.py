"""The shipped robustness study's plan on 20 + 10 intervals, shared by the MPC's and the estimator's tests."""

import pytest

from bistiff.control.lqr import plan_reference
from bistiff.experiments.config import shipped
from bistiff.ocp import solve
from tests.helpers.control import METHOD


@pytest.fixture(scope="module")
def study():
    """(experiment, system, problem, plan, reference) of the shipped ``robustness`` experiment."""
    exp = shipped("robustness")
    system = exp.bsa_system()
    problem = exp.problem(system)
    plan = solve(problem, METHOD, exp.ipopt)
    return exp, system, problem, plan, plan_reference(system, plan)
