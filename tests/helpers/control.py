"""What the closed-loop and re-solve tests share: the grid of their plans (the shipped robustness study's, coarse),
Simulation 1's plan with the problem that remains 5 ms along it, and a plant's measured motion under a plan."""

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


def measured(system, plan, plant):
    """The plant under the plan's controls held on a 1 kHz grid, its exact states at the grid with the modes."""
    from bistiff.simulate.ideal import simulate
    from bistiff.simulate.inputs import Controls

    times = np.arange(0.0, plan.t_f + 1e-12, 1e-3)
    u = plan.controls()
    held = Controls(times, np.array([u(0.5 * (a + c)) for a, c in zip(times[:-1], times[1:], strict=True)]))
    seen = []

    def record(t, x, mode):
        seen.append((t, x.copy(), mode))
        return held(t + 1e-12), None

    simulate(plant, plan.x0, held, plan.schedule(), feedback=record, samples_per_interval=2)
    return np.array([t for t, _, _ in seen]), np.array([x for _, x, _ in seen]), [m for _, _, m in seen]
