"""A contact-implicit formulation: the optimiser decides each joint's clutch state on every interval.

The clutch of joint i is a variable c_i in [0, 1] per interval, with the constraint row
e_i^T dxi - c_i e_(n+i)^T dxi = 0 (c = 0: DEC, dpsi_i = 0; c = 1: SEA, dpsi_i = dq_i): the BSA's own
flow map (eq. 3, 6) and impulsive reset (eq. 5) with C(c) in place of C_p (``BsaSystem.relaxed``), in the
ordinary transcription as one ``RelaxedClutches`` stage (``bistiff.ocp.transcription``). A fractional c is a
continuously variable ratio between psi and q, energy-consistent but not a clutch; a homotopy drives it to 0 or 1 by
the relaxed complementarity c (1 - c) <= eps, eps = 0.25 -> 1e-4 (each step warm-started from the last),
while a penalty on (c_{j+1} - c_j)^2 discourages switching. At each interval boundary the state is reset
into the next interval's constraint (the impact of a switch). The sequence read off the rounded c is then
polished as a fixed-sequence problem with free durations (``bistiff.ocp.solve``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from bistiff.actuators.base import LOAD_TOL
from bistiff.actuators.bsa import BsaSystem
from bistiff.homotopy.driver import Step, homotopy
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.ocp.attempt import bounds, nlp_solver
from bistiff.ocp.objectives import MaxTcpSpeed, Objective
from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem, RelaxedClutches
from bistiff.ocp.result import OcpResult
from bistiff.ocp.solve import rollout_guess, solve
from bistiff.ocp.transcription import transcription_for

__all__ = ["ContactImplicitResult", "contact_implicit"]

EPS_STEPS = (0.25, 0.1, 0.03, 0.01, 1e-3, 1e-4)


@dataclass(frozen=True)
class ContactImplicitResult:
    """What the contact-implicit formulation found: the sequence, its durations and the polished solve."""

    sequence: tuple[str, ...]
    durations: tuple[float, ...]
    relaxed_v_tcp: float  # the last homotopy step's speed (c nearly binary)
    c: np.ndarray  # (n, N) clutch variables of the last homotopy step
    history: tuple[dict, ...]
    polished: OcpResult | None
    seconds: float


def _loaded_stay_coupled(tr, bsa: BsaSystem, x0, lbw: np.ndarray) -> np.ndarray:
    """The bounds with each joint whose spring holds gravity at t = 0 coupled (c = 1) in the first interval."""
    lbw = np.array(lbw, float)
    q = np.asarray(x0, float)[[bsa.index(f"q{i + 1}") for i in range(bsa.n)]]
    first = tr.layouts[0].C
    if first is None:  # an internal invariant, not bad input
        raise AssertionError("expected first is not None")
    for i in np.flatnonzero(np.abs(bsa.gravity_torques(q)) > LOAD_TOL):
        lbw[first.start + i] = 1.0
    return lbw


def contact_implicit(bsa: BsaSystem, t_f: float, *, intervals: int = 40, switch_penalty: float = 0.05,
                     options: IpoptOptions | None = None, polish: bool = True,
                     polish_intervals: int = 20, x0=None, objective: Objective | None = None,
                     state_bounds: dict | None = None) -> ContactImplicitResult:
    """Let the optimiser choose the clutch states, then polish the mode sequence it found.

    One relaxed stage of the ordinary transcription; the homotopy on eps drives the clutch variables to 0
    or 1, the mode sequence is read off and polished as a fixed-sequence problem (module docstring). ``x0``
    (default: rest), ``objective`` (default: the TCP speed) and ``state_bounds`` are the experiment's: the
    same start, task and joint bounds for the relaxed and the polished problem.
    """
    objective = MaxTcpSpeed() if objective is None else objective
    task = {"x0": x0, "objective": objective, "state_bounds": state_bounds}
    t0 = time.perf_counter()
    options = IpoptOptions(max_iter=1000) if options is None else options
    stage = RelaxedClutches(switch_penalty=switch_penalty)
    problem = OcpProblem(system=bsa, t_f=t_f, modes=(stage,), **task)
    tr = transcription_for(bsa, problem.modes, Collocation(degree=3, scheme="legendre", intervals=intervals),
                           problem.objective, problem.min_duration)
    solver = nlp_solver(tr, options)
    lbw, ubw = bounds(tr, problem, durations=(t_f,))  # one stage of fixed length: N equal intervals
    if x0 is not None:
        lbw = _loaded_stay_coupled(tr, bsa, x0, lbw)
    wk = np.clip(rollout_guess(tr, problem, (t_f,)), lbw, ubw)  # all coupled, clutches half-way (c = 0.5)
    history = []

    def step(e: float, warm: np.ndarray | None) -> Step:  # every step from the last, converged or not
        sol = solver(x0=wk if warm is None else warm, p=tr.parameters(t_f, problem.objective, (e,)), lbx=lbw,
                     ubx=ubw, lbg=tr.lbg, ubg=tr.ubg)
        st = solver.stats()
        w = np.asarray(sol["x"]).ravel()
        c = tr.unpack(w)[0].C
        if c is None:  # an internal invariant: the relaxed stage has its clutch variables
            raise AssertionError("the contact-implicit stage has no clutch variables")
        history.append({"eps": e, "status": st["return_status"], "iterations": int(st["iter_count"]),
                        "v_tcp": float(tr.speed_fn(w)), "max_fractional": float(np.max(np.minimum(c, 1 - c)))})
        return Step(value=c, warm=w, ok=bool(st["success"]))

    c_val = homotopy(EPS_STEPS, step, retry=False).best.value
    n, h = bsa.n, t_f / intervals
    c_bin = np.round(c_val).astype(int)
    modes = [Mode(tuple(Clutch.SEA if c_bin[i, j] else Clutch.DEC for i in range(n))) for j in range(intervals)]
    seq: list[Mode] = []
    counts: list[int] = []
    for m in modes:
        if seq and seq[-1] == m:
            counts[-1] += 1
        else:
            seq.append(m)
            counts.append(1)
    durations = tuple(k * h for k in counts)
    polished = None
    if polish:
        pr = OcpProblem(system=bsa, t_f=t_f, modes=tuple(seq), durations=durations if len(seq) > 1 else None,
                        **task)
        polished = solve(pr, Collocation(intervals=polish_intervals), throw=False)
    return ContactImplicitResult(sequence=tuple(m.name for m in seq), durations=durations,
                                 relaxed_v_tcp=history[-1]["v_tcp"],
                                 c=c_val, history=tuple(history), polished=polished,
                                 seconds=time.perf_counter() - t0)
