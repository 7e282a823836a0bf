"""The README's Python example: Simulation 1's BSA optimum, replayed in the event-driven simulator."""

import bistiff as b
from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem, solve
from bistiff.simulate import simulate

bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
res = solve(OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA")),
            Collocation(degree=3, scheme="legendre", intervals=(40, 20)))
print(res.status, res.v_tcp, res.switch_times)        # Solve_Succeeded 3.1255... (0.1574...,)
replay = simulate(bsa, res.x0, res.controls(), res.schedule())
print(replay.final("v_tcp"))                            # the same speed, from the event-driven simulator
assert res.success and abs(replay.final("v_tcp") - res.v_tcp) < 1e-6 * res.v_tcp
