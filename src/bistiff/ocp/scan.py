"""The outer switching-time scan: pinned-duration solves on a coarse grid at candidate durations (step 1)."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np

from bistiff.nlp.attempt import ACCEPTABLE
from bistiff.ocp.attempt import record, run, transcription
from bistiff.ocp.guesses import rollout_guess
from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem
from bistiff.ocp.windows import free_in_windows

__all__ = ["scan_candidates", "simplex_points", "scan_durations", "SCAN_MAX_ITER", "MULTISTART_POINTS",
           "MULTISTART_KEEP", "SCAN"]

SCAN_MAX_ITER = 150  # Ipopt iterations per candidate of the outer switching-time scan
MULTISTART_POINTS = 32  # points over the durations simplex scanned for three or more stages
MULTISTART_KEEP = 4  # best scanned candidates freed on the coarse grid (three or more stages)
SCAN = "grid"  # two stages: "grid" (nine switching fractions) or "refine" (four, then the best's two neighbours)


def scan_candidates(t_f: float, n_stages: int, min_duration: float, points: int = 9) -> list[tuple[float, ...]]:
    """Stage-duration candidates for the outer scan.

    For two stages, switching times at t_f (1..points)/(points+1); for more, the lattice of stage fractions in
    steps of 1/(n + 2).
    """
    out: list[tuple[float, ...]] = []
    if n_stages == 2:
        out = [(t_f * f, t_f * (1 - f)) for f in np.arange(1, points + 1) / (points + 1)]
    else:
        # the compositions of m = n + 2 into n positive parts (stars and bars: C(n + 1, 2) of them, where
        # enumerating all (n + 1)^(n - 1) tuples and filtering does not end for a dozen stages)
        m = n_stages + 2
        for cuts in itertools.combinations(range(1, m), n_stages - 1):
            parts = np.diff((0, *cuts, m))
            out.append(tuple(t_f * c / m for c in parts))
    return [tuple(float(x) for x in c) for c in out if min(c) > min_duration]


def simplex_points(t_f: float, n_stages: int, count: int, min_duration: float) -> list[tuple[float, ...]]:
    """Up to ``count`` stage-duration vectors spread over the simplex {d >= 0, sum d = t_f}.

    An unscrambled (deterministic) Sobol sequence in n - 1 dimensions, mapped by sorting: the spacings of
    sorted uniforms are uniform on the simplex. Points with a stage shorter than ``min_duration`` are dropped.
    """
    from scipy.stats import qmc

    m = max(1, int(np.ceil(np.log2(count))))
    u = qmc.Sobol(d=n_stages - 1, scramble=False).random_base2(m)[:count]  # the origin maps to a corner: dropped
    cuts = np.sort(u, axis=1)
    d = np.diff(np.hstack([np.zeros((len(cuts), 1)), cuts, np.ones((len(cuts), 1))]), axis=1) * t_f
    return [tuple(float(x) for x in row) for row in d if row.min() > min_duration]


def _two_stage_scan(problem: OcpProblem, pinned, runs: list) -> None:
    """The two-stage scan over the switching fraction (``SCAN``).

    ``"grid"``: the nine fractions 0.1 ... 0.9 (``scan_candidates``). ``"refine"``: the even fractions 0.2 ...
    0.8, then the two odd ones beside the best of them (0.1 apart, as the grid's), and the rest of the grid
    only if none of the first four was solved: six solves where the best lies in one basin of the grid's.
    """
    grid = scan_candidates(problem.t_f, 2, problem.min_duration)
    if SCAN == "grid":
        pinned(grid, "")
        return
    key = [round(10 * c[0] / problem.t_f) for c in grid]  # each candidate's fraction in tenths
    even = [c for c, k in zip(grid, key, strict=True) if k % 2 == 0]
    pinned(even, "coarse ")
    if runs:
        best = round(10 * min(runs, key=lambda x: x[0])[1][0] / problem.t_f)
        pinned([c for c, k in zip(grid, key, strict=True) if abs(k - best) == 1], "refine ")
    else:
        pinned([c for c, k in zip(grid, key, strict=True) if k % 2 == 1], "rest ")


def scan_durations(problem: OcpProblem, method: Collocation, options: IpoptOptions, history: list[dict]):
    """Outer search on a coarse grid (a quarter of the intervals).

    Two stages: solve the pinned-duration problem at each candidate switching time; keep the best. Three or
    more: the candidates are the lattice and ``MULTISTART_POINTS`` points spread over the durations simplex
    (a lattice of a few equal splits does not cover a 4-stage simplex); the best ``MULTISTART_KEEP`` of them
    are then freed (trust regions, as on the real grid) and the best free optimum's durations are kept.
    """
    coarse = Collocation(degree=method.degree, scheme=method.scheme,
                         intervals=tuple(max(4, n // 4) for n in method.per_stage(problem.n_stages)))
    # infeasible candidates (a target speed out of reach with that switch) need not be proven so
    tr = transcription(problem, coarse)
    scan_options = replace(options, max_iter=min(options.max_iter, SCAN_MAX_ITER))
    runs = []

    def pinned(cands: list[tuple[float, ...]], label: str) -> None:
        for k, cand in enumerate(cands):
            r = record(history, "scan", run(tr, scan_options, problem, rollout_guess(tr, problem, cand, coarse=True),
                                            durations=cand, step=f"scan {label}{k + 1}/{len(cands)}"),
                       durations=list(cand))
            if r.status in ACCEPTABLE:
                runs.append((r.f, cand, r))

    if problem.n_stages == 2:
        _two_stage_scan(problem, pinned, runs)
    else:
        pinned(scan_candidates(problem.t_f, problem.n_stages, problem.min_duration)
               + simplex_points(problem.t_f, problem.n_stages, MULTISTART_POINTS, problem.min_duration), "")
    if not runs:
        return (problem.t_f / problem.n_stages,) * problem.n_stages
    runs.sort(key=lambda x: x[0])
    if problem.n_stages < 3:
        return runs[0][1]
    best, best_obj = runs[0][1], runs[0][0]
    for _, cand, r in runs[:MULTISTART_KEEP]:
        free = free_in_windows(tr, scan_options, problem, r, cand, history)
        if free.status in ACCEPTABLE and free.f < best_obj:
            best, best_obj = tuple(st.T for st in tr.unpack(free.w)), free.f
    return best
