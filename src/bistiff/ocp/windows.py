"""The free-duration step: the stage durations released within a trust region that moves while they push on it."""

from __future__ import annotations

from dataclasses import replace

from bistiff.nlp.attempt import ACCEPTABLE, Attempt
from bistiff.ocp.attempt import record, run
from bistiff.ocp.problem import IpoptOptions, OcpProblem
from bistiff.ocp.transcription import Transcription

__all__ = ["free_in_windows", "WINDOW", "WINDOW_MAX_ITER", "MAX_WINDOWS"]

WINDOW = 0.25  # relative trust region on the stage durations in the first free step
WINDOW_MAX_ITER = 500  # Ipopt iterations per trust-region step (Sim. 1's take about 100)
RETRY_SHRINK = 0.25  # the second retry of a failed trust-region step: a region this much smaller
RETRY_PIVTOL = 1e-4  # MUMPS' pivot tolerance in the retries (Ipopt's default: 1e-6)


def _strict_pivoting(options: IpoptOptions) -> IpoptOptions:
    if options.linear_solver != "mumps":
        return options
    return replace(options, extra={**options.extra, "mumps_pivtol": RETRY_PIVTOL})

MAX_WINDOWS = 8  # re-centrings; the region doubles (up to +-100 %) each time a duration ends on its edge


def free_in_windows(tr: Transcription, options: IpoptOptions, problem: OcpProblem, r: Attempt, d0,
                    history: list[dict]) -> Attempt:
    """Free the durations within +-WINDOW of the current ones, from the current solution.

    While a duration ends on the window's edge, re-centre and go on. Unbounded, Ipopt may leave a good basin for
    a worse one (seen: Sim. 1 with K = 120 Nm/rad fell from 3.42 to 2.06 m/s); within a window it cannot, and a
    solution strictly inside the last window is a local optimum of the free problem.
    """
    d = tuple(d0)
    rho = WINDOW
    # each window starts from a converged neighbour: a window that needs more than WINDOW_MAX_ITER will not
    # converge (a cap on the calls, not other options: the solver of the pinned step serves the windows too)
    for k in range(MAX_WINDOWS):
        name = f"free durations, window {k + 1}"
        r_new = record(history, "free durations", run(tr, options, problem, r.w, durations=d, window=rho,
                                                      cap=WINDOW_MAX_ITER, step=name),
                       window=[[x * (1 - rho), x * (1 + rho)] for x in d])
        for shrink in (1.0, RETRY_SHRINK):
            if r_new.status in ACCEPTABLE or r.status not in ACCEPTABLE:
                break
            # recover from the same start with MUMPS pivoting more strictly, then also in a smaller region.
            # Seen: the 4-stage DEC-DEC, SEA-DEC, SEA-SEA, DEC-SEA at 40 intervals per stage ends in
            # Error_In_Step_Computation, Sim. 2 at t_f = 0.2 s in Restoration_Failed (after a round-off change
            # of the model); with mumps_pivtol = 1e-4 (Ipopt's default 1e-6) both converge in 15-21 iterations
            rho = rho * shrink
            r_new = record(history, "free durations", run(tr, _strict_pivoting(options), problem, r.w, durations=d,
                                                          window=rho, cap=WINDOW_MAX_ITER, step=f"{name} (retry)"),
                           window=[[x * (1 - rho), x * (1 + rho)] for x in d], retry=True)
        d_new = tuple(s.T for s in tr.unpack(r_new.w))
        if r_new.status not in ACCEPTABLE:
            return r_new if r.status not in ACCEPTABLE else r
        r = r_new
        on_edge = [abs(a - b) > (1 - 1e-3) * rho * b and a > problem.min_duration * (1 + 1e-3)
                   for a, b in zip(d_new, d, strict=True)]
        d = d_new
        if not any(on_edge):
            break
        rho = min(2 * rho, 1.0)  # lets a useless stage collapse to min_duration in a few steps
    return r
