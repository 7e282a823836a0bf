"""Simulation 2 (Section III-C).

Minimise the control effort for a fixed final TCP speed of 3 m/s, for horizons t_f = 0.2, 0.3, ..., 1.0 s, BSA
(free switching time) and VSA. Effort (eq. 16): integral of sum_i (u_i / u_i,max)^2; for the VSA the motor
velocities are divided by 2 rad/s and the stiffness rates by 650 Nm/(rad s), so both terms matter equally at
full range. Each horizon is warm-started from its solved neighbour (time-scaled). Quantified, per case: the
launch time (from the peak of total potential energy to t_f) and the number of potential-energy oscillations
before the launch (local maxima of the total potential energy with a prominence of at least 10 % of its peak,
the peak itself excluded): 0 for a single wind-up, more for resonant excitation.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.signal import find_peaks

from bistiff.engine.io import save_figure, staged_dir, write_json
from bistiff.engine.provenance import provenance
from bistiff.experiments.config import Experiment, shipped
from bistiff.ocp.result import OcpResult
from bistiff.ocp.solve import solve
from bistiff.ocp.warm import from_neighbour
from bistiff.simulate.trajectory import Trajectory

__all__ = ["Sim2Config", "Sim2Case", "run", "sweep", "write", "launch_metrics"]


@dataclass(frozen=True, kw_only=True)
class Sim2Config:
    """What an experiment file cannot say.

    The horizons of the sweep over the shipped experiments (``sim2.toml``, the BSA, and ``sim2-vsa.toml``; each
    gives one grid for every t_f: one NLP, t_f is a parameter), the warm-start budget, and the coarse grids of
    ``--quick``.
    """

    experiments: tuple[str, ...] = ("sim2", "sim2-vsa")
    horizons: tuple[float, ...] = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
    warm_max_iter: int = 300  # a warm start that needs more than this is abandoned for a fresh start
    intervals: dict[str, Any] = field(default_factory=dict)  # experiment name -> grid overriding the file's

    @classmethod
    def quick(cls) -> Sim2Config:
        """Two horizons on coarse grids (smoke tests)."""
        return cls(horizons=(0.2, 0.4), intervals={"sim2": (16, 6), "sim2-vsa": 20})

    def experiment(self, name: str) -> Experiment:
        """A shipped experiment on this study's grid."""
        return shipped(name, intervals=self.intervals.get(name))

    def record(self) -> dict:
        """The sweep's settings for summary.json."""
        bsa, vsa = (self.experiment(n) for n in self.experiments)
        return {"horizons": list(self.horizons), "target_speed": getattr(bsa.objective, "target_speed", None),
                "bsa_intervals": list(bsa.intervals()), "vsa_intervals": vsa.intervals()[0],
                "ipopt": {k: v for k, v in asdict(bsa.ipopt).items()}, "warm_max_iter": self.warm_max_iter,
                "experiments": {"bsa": bsa.source, "vsa": vsa.source}}


@dataclass(frozen=True)
class Sim2Case:
    """One actuator at one horizon: the kept solution, its replay and what was tried."""

    actuator: str
    t_f: float
    result: OcpResult | None
    replay: Trajectory | None
    error: str = ""
    start: str = ""  # which start gave the kept solution: "warm" (neighbour) or "fresh"
    tried: dict = field(default_factory=dict)
    wall: float = 0.0  # s, all attempts for this case
    upper_bound: float | None = None  # the least effort of a shorter horizon (reachable by resting first)

    def row(self) -> dict:
        """The row of summary.json."""
        r = self.result
        base = {"actuator": self.actuator, "t_f": self.t_f}
        if r is None:
            return {**base, "v_tcp": None, "effort": None, "ipopt_status": self.error, "solve_seconds": None,
                    "launch_seconds": None, "oscillations": None, "success": False}
        m = launch_metrics(self.replay) if self.replay is not None else {}
        return {**base, "v_tcp": r.v_tcp, "effort": r.effort, "ipopt_status": r.status,
                "solve_seconds": r.solve_seconds, "iterations": r.iterations, "success": r.success,
                "switch_times": list(r.switch_times), "start": self.start, "tried": self.tried,
                "effort_upper_bound": self.upper_bound, "reported_step": r.reported_step,
                "durations_optimised": r.durations_optimised,
                "wall_seconds": self.wall, **m}


def launch_metrics(tr: Trajectory) -> dict:
    """Launch time (peak of total potential energy -> t_f) and oscillations before it."""
    Ep = tr["E_gravity_potential"] - tr["E_gravity_potential"][0]
    for name in tr.names:
        if name.startswith("E_spring_potential_"):
            Ep = Ep + tr[name]
    k = int(np.argmax(Ep))
    peak = float(Ep[k])
    # local maxima before the global one that stand out by at least 10 % of the peak (prominence):
    # each is a swing of potential energy into kinetic energy and back
    peaks, _ = find_peaks(Ep[: k + 1], prominence=0.1 * peak)
    return {"launch_seconds": float(tr.t[-1] - tr.t[k]), "oscillations": int(np.sum(peaks < k)),
            "peak_potential": peak}


def _best(candidates: list[tuple[str, OcpResult]]) -> tuple[str, OcpResult]:
    """The successful candidate with the lowest objective; if none succeeded, the lowest objective."""
    ok = [c for c in candidates if c[1].success]
    return min(ok or candidates, key=lambda c: c[1].objective)


def run(cfg: Sim2Config | None = None, progress: Callable[[str], None] = print, workers: int = 2) -> list[Sim2Case]:
    """The minimum-effort sweep over the horizons, each warm-started from its neighbour.

    Each experiment's sweep (the BSA's, the VSA's: independent, each sequential in its horizons) at once when
    ``workers`` > 1: the last experiment's (the VSA's, the longest) in this process, which has its imports and
    needs no start, the others in local processes (their lines reported when they have ended); the same cases
    as one after the other. All in this process with ``workers`` = 1 (``reproduce all`` runs it beside other
    work).
    """
    cfg = Sim2Config() if cfg is None else cfg
    if workers <= 1 or len(cfg.experiments) < 2:
        return [c for name in cfg.experiments for c in sweep(cfg, name, progress)]
    from bistiff import budget
    from bistiff.engine import workers as pools

    *others, here = cfg.experiments
    ex = pools.pool(min(workers - 1, len(others)))
    try:
        jobs = [ex.submit(pools.run_with_budget, budget.remaining(), sweep, cfg, name, None) for name in others]
        last = sweep(cfg, here, progress)
        cases = []
        for job in jobs:
            done = job.result()
            for c in done:
                progress(_line(c))
            cases += done
    except BaseException:
        pools.stop(ex)
        raise
    ex.shutdown()
    return cases + last


def _line(case: Sim2Case) -> str:
    row = case.row()
    return (f"sim2: {case.actuator} t_f = {case.t_f:.1f} s: {row['ipopt_status']}, effort = "
            f"{row['effort'] if row['effort'] is None else round(row['effort'], 4)}, "
            f"oscillations = {row['oscillations']} ({case.wall:.1f} s)")


def sweep(cfg: Sim2Config, experiment: str, progress: Callable[[str], None] | None = print) -> list[Sim2Case]:
    """One experiment's sweep over ``cfg.horizons`` (``run``), each horizon's line to ``progress`` (None: none)."""
    cases: list[Sim2Case] = []
    exp = cfg.experiment(experiment)
    kind, system, method, ipopt = exp.kind, exp.system(), exp.method, exp.ipopt
    prev: OcpResult | None = None
    cheapest: OcpResult | None = None  # the lowest-effort solution of a shorter horizon
    for t_f in cfg.horizons:
        pr = exp.problem(t_f=t_f)
        t0 = time.perf_counter()
        try:
            # Starts: warm from the neighbour (its primal and dual solution: ``from_neighbour``); the
            # cheapest shorter solution with rest prepended, as it is (an exact solution of this horizon on
            # its own grid) and as a start on ours; and fresh (rollout guess; for the BSA with the
            # switching-time scan) only when the warm one fails. The best is kept. Resting first costs
            # nothing (at rest, springs relaxed, zero input), so the minimum effort cannot grow with t_f,
            # and the cheapest shorter effort is the case's upper bound. A fresh start never won by more
            # than round-off where a warm one succeeded (the BSA's at every t_f > 0.4 s, the VSA's at
            # every t_f > 0.2 s in the measured runs): it is no longer tried beside them.
            candidates = []
            warm_opts = replace(ipopt, max_iter=min(ipopt.max_iter, cfg.warm_max_iter))
            if prev is not None:
                candidates.append(("warm", from_neighbour(pr, prev, method, warm_opts)))
            if cheapest is not None:
                # as it is (an exact solution for this horizon, on its own grid), and re-optimised on ours
                pad = t_f - cheapest.t_f
                candidates.append(("rest_then_shorter", cheapest.rest_first(pad)))
                candidates.append(("padded", solve(pr, method, warm_opts, throw=False,
                                                   initial_guess=cheapest.rest_first(pad, exact=False))))
            if not candidates or not candidates[0][1].success:
                candidates.append(("fresh", solve(pr, method, ipopt, throw=False)))
            start, r = _best(candidates)
            tr = r.replay(system, samples_per_interval=6)
            case = Sim2Case(kind, t_f, r, tr, start=start, wall=time.perf_counter() - t0,
                            tried={name: {"status": c.status, "effort": c.effort, "iterations": c.iterations}
                                   for name, c in candidates},
                            upper_bound=None if cheapest is None else cheapest.effort)
            if r.success:
                prev = r
                if cheapest is None or r.effort < cheapest.effort:
                    cheapest = r
        except RuntimeError as exc:  # a solver or integrator error is a reported case, not a crash
            case = Sim2Case(kind, t_f, None, None, error=f"error: {exc}", wall=time.perf_counter() - t0)
        cases.append(case)
        if progress is not None:
            progress(_line(case))
    return cases


def write(cases: list[Sim2Case], cfg: Sim2Config, out: Path, wall: float) -> Path:
    """Write DIR/sim2/: summary.json, energy CSVs and Fig. 12."""
    from bistiff.plotting.sim2 import fig_energies

    final = Path(out) / "sim2"
    with staged_dir(final) as d:
        rows = [c.row() for c in cases]
        write_json(d / "summary.json", {"cases": rows, "config": cfg.record(), "provenance": provenance(wall)})
        for c in cases:
            if c.replay is not None:
                sub = {n: c.replay[n] for n in c.replay.names if n.startswith("E_")}
                _write_energy_csv(d / f"{c.actuator}_energies_tf{c.t_f:.1f}.csv", c.replay.t, sub)
        for kind in ("bsa", "vsa"):
            ok = [c for c in cases if c.actuator == kind and c.replay is not None]
            if ok:
                save_figure(fig_energies(ok, kind.upper()), d / f"fig12_{kind}")
    return final


def _write_energy_csv(path: Path, t, cols: dict) -> None:
    names = list(cols)
    data = np.column_stack([t] + [cols[n] for n in names])
    np.savetxt(path, data, delimiter=",", header=",".join(["t", *names]), comments="", fmt="%.10g")
