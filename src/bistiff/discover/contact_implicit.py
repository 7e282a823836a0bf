"""A contact-implicit formulation: the optimiser decides each joint's clutch state on every interval.

The clutch of joint i is a variable c_i in [0, 1] per interval, with the constraint row
e_i^T dxi - c_i e_(n+i)^T dxi = 0 (c = 0: DEC, dpsi_i = 0; c = 1: SEA, dpsi_i = dq_i): the BSA's own
flow map (eq. 3, 6) and impulsive reset (eq. 5) with C(c) in place of C_p. A fractional c is a continuously
variable ratio between psi and q, energy-consistent but not a clutch; a homotopy drives it to 0 or 1 by
the relaxed complementarity c (1 - c) <= eps, eps = 0.25 -> 1e-4 (each step warm-started from the last),
while a penalty on (c_{j+1} - c_j)^2 discourages switching. At each interval boundary the state is reset
into the next interval's constraint (the impact of a switch). The sequence read off the rounded c is then
polished as a fixed-sequence problem with free durations (``bistiff.ocp.solve``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from bistiff.actuators.bsa import BsaSystem
from bistiff.hybrid.constrained import eliminate, impulsive_reset
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.model.functions import sx_function
from bistiff.ocp import Collocation, IpoptOptions, MaxTcpSpeed, OcpProblem, OcpResult, solve

__all__ = ["ContactImplicitResult", "contact_implicit"]

EPS_STEPS = (0.25, 0.1, 0.03, 0.01, 1e-3, 1e-4)


@dataclass(frozen=True)
class ContactImplicitResult:
    sequence: tuple[str, ...]
    durations: tuple[float, ...]
    relaxed_v_tcp: float  # the last homotopy step's speed (c nearly binary)
    c: np.ndarray  # (n, N) clutch variables of the last homotopy step
    history: tuple[dict, ...]
    polished: OcpResult | None
    seconds: float


def _parametric(bsa: BsaSystem):
    n = bsa.n
    c = ca.SX.sym("c", n)
    C = ca.horzcat(ca.SX.eye(n), -ca.diag(c))
    ddxi, _ = eliminate(bsa.Pi_inv, C, -(bsa.eta + bsa.tau_k))
    f = sx_function("f_c", [bsa.x, bsa.u, c], [ca.vertcat(bsa.u, bsa.dxi, ddxi)], ["x", "u", "c"], ["xdot"])
    dxi_plus, _ = impulsive_reset(bsa.Pi_inv, C, bsa.dxi)
    g = sx_function("g_c", [bsa.x, c], [ca.vertcat(bsa.theta, bsa.xi, dxi_plus)], ["x", "c"], ["x_plus"])
    return f, g


def contact_implicit(bsa: BsaSystem, t_f: float, *, intervals: int = 40, switch_penalty: float = 0.05,
                     options: IpoptOptions | None = None, polish: bool = True,
                     polish_intervals: int = 20) -> ContactImplicitResult:
    t0 = time.perf_counter()
    options = IpoptOptions(max_iter=1000) if options is None else options
    n, nx, nu, d, N = bsa.n, bsa.nx, bsa.nu, 3, intervals
    f, g = _parametric(bsa)
    tau = ca.collocation_points(d, "legendre")
    Cc, Dc, _ = ca.collocation_coeff(tau)
    h = t_f / N
    X = ca.MX.sym("X", nx, N + 1)
    Xc = ca.MX.sym("Xc", nx, N * d)
    U = ca.MX.sym("U", nu, N)
    Cv = ca.MX.sym("C", n, N)
    eps = ca.MX.sym("eps")
    # one interval as a mapped function: defects and the end state
    x0s, xcs, us, cs = ca.SX.sym("x0", nx), ca.SX.sym("xc", nx, d), ca.SX.sym("u", nu), ca.SX.sym("c", n)
    Z = ca.horzcat(x0s, xcs)
    dZ = Z @ Cc
    defects = ca.horzcat(*[dZ[:, j] - h * f(xcs[:, j], us, cs) for j in range(d)])
    F = ca.Function("interval", [x0s, xcs, us, cs], [defects, Z @ Dc]).map(N)
    D, Xend = F(X[:, :N], Xc, U, Cv)
    G = ca.Function("reset", [x0s, cs], [g(x0s, cs)]).map(N)
    resets = G(ca.horzcat(bsa.rest_state(), Xend[:, :N - 1]), Cv)  # into each interval's constraint
    cons = [ca.vec(D), ca.vec(X[:, :N] - resets), ca.vec(X[:, N] - Xend[:, N - 1])]
    comp = ca.vec(Cv * (1 - Cv)) - eps
    speed = bsa.tcp(X[:, N], ca.DM.zeros(nu))[2]
    J = -speed**2 + switch_penalty * ca.sumsqr(Cv[:, 1:] - Cv[:, :-1])
    w = ca.vertcat(ca.vec(X), ca.vec(Xc), ca.vec(U), ca.vec(Cv))
    g_all = ca.vertcat(*cons, comp)
    n_eq = sum(c.numel() for c in cons)
    lbg = np.concatenate([np.zeros(n_eq), np.full(comp.numel(), -np.inf)])
    ubg = np.concatenate([np.zeros(n_eq), np.zeros(comp.numel())])
    lo_u, hi_u = bsa.input_bounds()
    nX, nXc, nU = nx * (N + 1), nx * N * d, nu * N
    lbw = np.concatenate([np.full(nX + nXc, -np.inf), np.tile(lo_u, N), np.zeros(n * N)])
    ubw = np.concatenate([np.full(nX + nXc, np.inf), np.tile(hi_u, N), np.ones(n * N)])
    lbw[:nx] = ubw[:nx] = bsa.rest_state()
    solver = ca.nlpsol("ci", "ipopt", {"x": w, "p": eps, "f": J, "g": g_all}, {"expand": True, **options.as_dict()})
    # initial guess: motors at +2 rad/s, clutches half-way, states from the all-coupled (SEA-SEA) rollout
    from bistiff.simulate import Controls, Schedule, simulate

    grid = np.linspace(0, t_f, N + 1)
    u_guess = np.tile(hi_u, (N, 1))
    tr = simulate(bsa, bsa.rest_state(), Controls(grid, u_guess), Schedule.of((0.0, Mode((Clutch.SEA,) * n))))
    tc = (grid[:-1, None] + h * np.array(tau)[None, :]).ravel()
    Xg = np.array([np.interp(grid, tr.t, tr[s]) for s in bsa.state_names])
    Xcg = np.array([np.interp(tc, tr.t, tr[s]) for s in bsa.state_names])
    wk = np.concatenate([Xg.ravel(order="F"), Xcg.ravel(order="F"), u_guess.ravel(), np.full(n * N, 0.5)])
    history = []
    for e in EPS_STEPS:
        sol = solver(x0=wk, p=e, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
        st = solver.stats()
        wk = np.asarray(sol["x"]).ravel()
        c_val = wk[nX + nXc + nU:].reshape((n, N), order="F")
        history.append({"eps": e, "status": st["return_status"], "iterations": int(st["iter_count"]),
                        "v_tcp": float(np.sqrt(max(0.0, -float(sol["f"]) + switch_penalty
                                                   * float(np.sum(np.diff(c_val, axis=1) ** 2))))),
                        "max_fractional": float(np.max(np.minimum(c_val, 1 - c_val)))})
    c_bin = np.round(c_val).astype(int)
    modes = [Mode(tuple(Clutch.SEA if c_bin[i, j] else Clutch.DEC for i in range(n))).name for j in range(N)]
    seq, counts = [], []
    for m in modes:
        if seq and seq[-1] == m:
            counts[-1] += 1
        else:
            seq.append(m)
            counts.append(1)
    durations = tuple(k * h for k in counts)
    polished = None
    if polish:
        pr = OcpProblem(system=bsa, t_f=t_f, objective=MaxTcpSpeed(), modes=tuple(seq),
                        durations=durations if len(seq) > 1 else None)
        polished = solve(pr, Collocation(intervals=polish_intervals), throw=False)
    return ContactImplicitResult(sequence=tuple(seq), durations=durations, relaxed_v_tcp=history[-1]["v_tcp"],
                                 c=c_val, history=tuple(history), polished=polished,
                                 seconds=time.perf_counter() - t0)
