"""The README's Python example: Simulation 1's BSA optimum, replayed in the event-driven simulator."""

import bistiff as b

bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
res = b.solve(b.OcpProblem(system=bsa, t_f=0.2, objective=b.MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA")),
              b.Collocation(degree=3, scheme="legendre", intervals=(40, 20)))
print(res.status, res.v_tcp, res.switch_times)        # Solve_Succeeded 3.1255... (0.1574...,)
replay = b.simulate(bsa, res.x0, res.controls(), res.schedule())
print(replay.final("v_tcp"))                            # the same speed, from the event-driven simulator
t, q2 = res.sample("q2")                                # any state or input by name
assert res.success and abs(replay.final("v_tcp") - res.v_tcp) < 1e-6 * res.v_tcp and len(t) == len(q2) > 1
