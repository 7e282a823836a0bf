"""What the closed-loop and re-solve tests share: the grid of their plans (the shipped robustness study's, coarse),
and Simulation 1's plan with the problem that remains 5 ms along it."""

import numpy as np

import bistiff as b
from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem, solve

METHOD = Collocation(degree=3, scheme="legendre", intervals=(20, 10))


def sim1_shifted(method: Collocation, t: float = 0.005) -> tuple:
    """(problem, plan, the problem from the plan's replayed state at t, t) of Simulation 1 on ``method``."""
    system = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    problem = OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA"))
    r = solve(problem, method)
    x = r.replay(system)
    rest = problem.with_(t_f=0.2 - t, x0=np.array([np.interp(t, x.t, x[n]) for n in system.state_names]))
    return problem, r, rest, t
