"""Independent tools for the physics tests: a scipy integrator and symbolic time derivatives."""

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp


def integrate(f: ca.Function, x0, u, t_end: float, rtol: float = 1e-12, atol: float = 1e-12):
    """Integrate xdot = f(x, u) with constant u by scipy's DOP853 (not the package's simulator)."""
    u = np.asarray(u, float)
    sol = solve_ivp(lambda t, x: np.asarray(f(x, u)).ravel(), (0.0, t_end), np.asarray(x0, float),
                    method="DOP853", rtol=rtol, atol=atol, dense_output=False)
    assert sol.success, sol.message
    return sol.t, sol.y.T


def energy_rate(system, f: ca.Function) -> ca.Function:
    """dE/dt = dE/dx f(x, u) for constant u, built symbolically from the system's energy function."""
    E = ca.sum1(system.energy(system.x, system.u))
    dE = ca.jtimes(E, system.x, f(system.x, system.u))
    return ca.Function("dE", [system.x, system.u], [dE])


def clutch_rows(n: int, draw_kinds) -> np.ndarray:
    """A constraint matrix of clutch rows on xi = [psi, q] (2n): per joint, from ``draw_kinds()`` (a subset of
    "brake", "coupling"), the brake row e_j and/or the coupling row e_j - e_(n+j); none, some or all."""
    rows = []
    for j in range(n):
        for kind in draw_kinds():
            r = np.zeros(2 * n)
            r[j] = 1.0
            if kind == "coupling":
                r[n + j] = -1.0
            rows.append(r)
    return np.array(rows).reshape(len(rows), 2 * n)


def draw_bsa(draw, st, max_links: int = 3):
    """A random BSA of 1..max_links joints (hypothesis ``draw``, strategies ``st``): masses, lengths,
    inertias, stiffnesses, spring inertias and gravity drawn; the paper's parameters are one point of this."""
    import bistiff as b

    n = draw(st.integers(1, max_links))
    links = tuple(b.LinkParams(mass=draw(st.floats(0.1, 10)), length=draw(st.floats(0.1, 1.0)),
                               inertia=draw(st.floats(0.0, 0.2))) for _ in range(n))
    chain = b.ChainParams(links=links, gravity=draw(st.sampled_from([0.0, 9.81])))
    bsa = b.BsaParams(stiffness=tuple(draw(st.floats(1.0, 500.0)) for _ in range(n)),
                      spring_inertia=tuple(draw(st.floats(1e-4, 0.05)) for _ in range(n)))
    return b.BsaSystem(chain, bsa)


def draw_bsa_case(draw, st):
    """A random BSA (``draw_bsa``) with a mode, a state (angles in [-1.5, 1.5], rates in [-6, 6]) and an input."""
    import numpy as np

    import bistiff as b

    system = draw_bsa(draw, st)
    n = system.n
    mode = draw(st.sampled_from(b.all_modes(n)))
    x = np.array([draw(st.floats(-1.5, 1.5)) for _ in range(3 * n)] + [draw(st.floats(-6, 6)) for _ in range(2 * n)])
    u = np.array([draw(st.floats(-2, 2)) for _ in range(n)])
    return system, mode, x, u
