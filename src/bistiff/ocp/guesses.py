"""Initial guesses of the NLP: the rollout of the guess controls (with the jumps), or a neighbouring solution.

``rollout_guess`` simulates motors at their bound stage by stage and samples the states at the nodes and
collocation points (the scan's candidates with CVODES at a loose tolerance); ``resample_guess`` maps an
``OcpResult`` with the same stages onto another grid or horizon.
"""

from __future__ import annotations

import numpy as np

import bistiff.budget as budget
from bistiff.actuators.base import System
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.ocp.layout import StageValues
from bistiff.ocp.problem import OcpProblem, RelaxedClutches
from bistiff.ocp.result import OcpResult
from bistiff.ocp.transcription import Transcription
from bistiff.simulate.common import DEFAULT_ATOL, DEFAULT_RTOL
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule

__all__ = ["rollout_guess", "resample_guess", "default_guess_input", "default_guess_x0", "GUESS_RTOL", "GUESS_ATOL"]

# the scan candidates' rollout guesses are starts, not results: integrated to 1e-6 by CVODES at the nodes and
# collocation points (``Transcription.rollout_function``; the event-driven simulator at its default, 1e-10, made
# the rollouts 30 % of Sim. 1's solve() in the profile, docs/benchmarks.md). The final start keeps the
# simulator at its default: Sim. 2's VSA at t_f = 0.2 s, whose problem has many local optima, did not converge
# from a 1e-6 one
GUESS_RTOL, GUESS_ATOL = 1e-6, 1e-8


def default_guess_input(system: System) -> np.ndarray:
    """Motors at their upper velocity bound, other inputs (stiffness rates) at zero."""
    _, hi = system.input_bounds()
    u = np.zeros(system.nu)
    u[: system.n] = hi[: system.n]
    return u


def _guess_input(problem: OcpProblem) -> np.ndarray:
    """The problem's guess input, or the default (``default_guess_input``)."""
    if problem.guess_input is not None:
        return np.asarray(problem.guess_input, float)
    return default_guess_input(problem.system)


def default_guess_x0(problem: OcpProblem) -> np.ndarray:
    """The initial state of the rollout: the problem's, free components (the VSA's k0) mid-range.

    Design states keep the problem's values (its ``x0``: the start of a co-design, ``bistiff.design``).
    """
    x0 = problem.rest_or_x0().copy()
    lo, hi = problem.system.state_bounds()
    design = set(range(x0.size)[problem.system.design_slice()])
    for i in problem.system.free_initial_states():
        x0[i] = np.clip(x0[i], lo[i], hi[i]) if i in design else 0.5 * (lo[i] + hi[i])
    return x0


def rollout_guess(tr: Transcription, problem: OcpProblem, durations: tuple[float, ...], *,
                  coarse: bool = False) -> np.ndarray:
    """A dynamically consistent initial guess.

    Simulate the guess controls stage by stage (with the jumps) and sample the states at the interval boundaries
    and collocation points. ``coarse``: integrate to ``GUESS_RTOL`` only, with CVODES (the scan's candidates;
    the event-driven simulator where CVODES fails).
    """
    budget.check("simulating the initial guess")
    system = problem.system
    x = default_guess_x0(problem)
    if coarse:
        try:
            return _integrated_guess(tr, problem, durations, x)
        except RuntimeError:  # CVODES gave up (a stiff or diverging start): the event-driven simulator decides
            pass
    t = 0.0
    stages = []
    rtol, atol = (GUESS_RTOL, GUESS_ATOL) if coarse else (DEFAULT_RTOL, DEFAULT_ATOL)
    for mode, L, T in zip(problem.modes, tr.layouts, durations, strict=True):
        grid = t + T * np.arange(L.N + 1) / L.N
        U = np.tile(_guess_input(problem), (L.N, 1))
        mode = _rollout_mode(system, mode)
        traj = simulate(system, x, Controls(grid, U), Schedule.of((t, mode)) if mode is not None else None,
                        samples_per_interval=8, rtol=rtol, atol=atol)
        X = np.array([np.interp(grid, traj.t, traj[n]) for n in system.state_names])
        tc = (grid[:-1, None] + (T / L.N) * tr.tau[None, :]).ravel()
        Xc = np.array([np.interp(tc, traj.t, traj[n]) for n in system.state_names])
        X[:, -1] = [traj.final(n) for n in system.state_names]
        stages.append(StageValues(T=T, X=X, Xc=Xc, U=U.T))
        x = X[:, -1]
        t += T
    return tr.pack(stages)


def _rollout_mode(system: System, mode):
    """The mode a stage's guess is simulated in: relaxed clutches are guessed all coupled."""
    return Mode((Clutch.SEA,) * system.n) if isinstance(mode, RelaxedClutches) else mode


def _integrated_guess(tr: Transcription, problem: OcpProblem, durations, x: np.ndarray) -> np.ndarray:
    """``rollout_guess`` to ``GUESS_RTOL`` with the transcription's CVODES rollouts (the scan's candidates)."""
    system = problem.system
    u = _guess_input(problem)
    stages = []
    for k, (mode, L, T) in enumerate(zip(problem.modes, tr.layouts, durations, strict=True)):
        mode = _rollout_mode(system, mode)
        x = np.asarray(system.flow(mode).g(x)[0], float).ravel()  # the mode's jump, as the simulator applies it
        F, nodes, coll = tr.rollout_function(k, mode, GUESS_RTOL, GUESS_ATOL)
        Y = np.hstack([x[:, None], np.asarray(F(x0=x, p=np.append(u, T))["xf"])])
        if not np.all(np.isfinite(Y)):
            raise RuntimeError("the rollout diverged")
        stages.append(StageValues(T=T, X=Y[:, nodes], Xc=Y[:, coll], U=np.tile(u, (L.N, 1)).T))
        x = Y[:, -1]
    return tr.pack(stages)


def resample_guess(tr: Transcription, problem: OcpProblem, res: OcpResult, durations) -> np.ndarray:
    """An OcpResult with the same number of stages (possibly another grid or horizon) as initial guess.

    Each stage mapped onto the new one by normalised time, states and controls interpolated.
    """
    if len(res.stages) != len(tr.layouts):
        return rollout_guess(tr, problem, durations)
    stages = []
    for L, src, T in zip(tr.layouts, res.stages, durations, strict=True):
        s_src, X_src = src.sample_normalised(per_interval=8)
        s_nodes = np.arange(L.N + 1) / L.N
        s_coll = (s_nodes[:-1, None] + tr.tau[None, :] / L.N).ravel()
        X = np.array([np.interp(s_nodes, s_src, X_src[i]) for i in range(tr.nx)])
        Xc = np.array([np.interp(s_coll, s_src, X_src[i]) for i in range(tr.nx)])
        mid_src = (np.arange(src.N) + 0.5) / src.N
        mid = (np.arange(L.N) + 0.5) / L.N
        U = np.array([np.interp(mid, mid_src, src.U[i]) for i in range(tr.nu)])
        stages.append(StageValues(T=T, X=X, Xc=Xc, U=U))
    return tr.pack(stages)
