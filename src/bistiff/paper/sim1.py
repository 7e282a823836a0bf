"""Simulation 1 (Section III-C): maximise the end-link velocity at t_f = 0.2 s, BSA vs VSA.

BSA: two stages SEA-DEC then DEC-SEA, stage durations free. VSA: one stage, K_i in [0, 100] Nm/rad,
|dK_i| <= 650 Nm/(rad s), the initial stiffness a decision variable. The optimal controls are replayed in
the event-driven simulator; energies, power flow and work are computed from the replay.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from bistiff.actuators.base import System
from bistiff.analysis.power import WorkSummary, work_summary
from bistiff.engine.io import save_figure, staged_dir, write_json
from bistiff.engine.plans import PlanEntry, write_plans
from bistiff.engine.provenance import provenance
from bistiff.experiments.config import Experiment, shipped
from bistiff.ocp.result import OcpResult, SolveFailed
from bistiff.ocp.solve import DOWN_FROM, best_start, solve, solve_starts
from bistiff.paper.describe import ASSUMPTIONS
from bistiff.paper.energy import BUDGETS, Budgeted, budget_curve, conclusion, equal_energy
from bistiff.params import BsaParams, ChainParams, SeaParams, as_dict
from bistiff.simulate.trajectory import Trajectory

__all__ = ["Sim1Config", "ActuatorRun", "Sim1Result", "run", "write", "PAPER"]

EQUAL_ENERGY_CONTROLS = {"vsa_at_bsa_work": "vsa_at_bsa_work_controls.csv",
                         "bsa_at_vsa_work": "bsa_at_vsa_work_controls.csv"}
PAPER = {"bsa_v_tcp": 2.99, "vsa_v_tcp": 2.97, "T_p": 0.157, "bsa_energy": 10.16, "vsa_energy": 9.92}


@dataclass(frozen=True, kw_only=True)
class Sim1Config:
    """What an experiment file cannot say.

    The studies around the two shipped experiments (``sim1.toml``, the BSA, and ``sim1-vsa.toml``), and the
    coarse grids of ``--quick``.
    """

    bsa: str = "sim1"  # shipped experiment names
    vsa: str = "sim1-vsa"
    refinement: bool = True  # grid-refinement table
    sensitivity: bool = True  # v_TCP and T_p over K and gravity
    sensitivity_stiffness: tuple[float, ...] = (60.0, 80.0, 100.0, 120.0)
    intervals: dict[str, Any] = field(default_factory=dict)  # experiment name -> grid overriding the file's
    # J, the speed-energy curve's budgets (``bistiff.paper.energy``; None: only each actuator at the other's work)
    energy_budgets: tuple[float, ...] | None = BUDGETS

    @classmethod
    def quick(cls) -> Sim1Config:
        """No refinement or sensitivity study, the BSA on a coarse grid (smoke tests).

        The BSA's 12 + 6 intervals give the full grid's figures to the printed digits (the refinement study:
        3e-8 between 10 + 5 and 40 + 20); the VSA keeps its file's grid (16 intervals were 0.4 % off), so the
        quick run reproduces what docs/results.md prints of Simulation 1 (tests/paper/test_docs_numbers.py).
        """
        return cls(intervals={"sim1": (12, 6)}, refinement=False, sensitivity=False, energy_budgets=None)

    def experiment(self, name: str) -> Experiment:
        """A shipped experiment on this study's grid."""
        return shipped(name, intervals=self.intervals.get(name))


@dataclass(frozen=True)
class ActuatorRun:
    """One actuator's optimum, its replay in the simulator and its work."""

    system: System
    result: OcpResult
    replay: Trajectory
    work: WorkSummary
    starts: tuple[dict, ...] = ()  # per start tried: its name, Ipopt's status, the speed (the best is reported)

    def summary(self) -> dict:
        """The figures of summary.json."""
        r = self.result
        out = {
            "v_tcp": r.v_tcp, "replay_v_tcp": self.replay.final("v_tcp"),
            "replay_rel_error": abs(self.replay.final("v_tcp") - r.v_tcp) / r.v_tcp,
            "ipopt_status": r.status, "iterations": r.iterations, "solve_seconds": r.solve_seconds,
            **self.work.to_dict(),
            "intervals": [s.N for s in r.stages], "strategy": list(r.history),
            "reported_step": r.reported_step, "durations_optimised": r.durations_optimised,
            "starts": list(self.starts),
        }
        if r.stages[0].mode is not None:
            out["mode_sequence"] = [str(m) for m in r.mode_sequence]
            out["switch_times"] = list(r.switch_times)
            out["durations"] = list(r.durations)
        return out


@dataclass(frozen=True)
class Sim1Result:
    """Simulation 1: both actuators' optima and the studies around them."""

    config: Sim1Config
    experiments: tuple[Experiment, Experiment]  # BSA, VSA
    bsa: ActuatorRun
    vsa: ActuatorRun
    refinement: list[dict]
    sensitivity: list[dict]
    wall_seconds: float
    energy: dict[str, list[Budgeted]] = field(default_factory=dict)  # per actuator, its budgeted optima

    def works(self) -> dict[str, float]:
        """Each actuator's positive motor work at its unbounded optimum (J)."""
        return {"bsa": float(sum(self.bsa.work.positive)), "vsa": float(sum(self.vsa.work.positive))}


def solve_actuator(exp: Experiment, *, intervals=None, throw: bool = True,
                   coarser: OcpResult | None = None) -> ActuatorRun:
    """Solve an experiment's problem (on its own grid or ``intervals``) and replay it in the simulator.

    ``solve`` tries both of its starts for the kinds in ``DOWN_FROM`` (the rollout, and the optimum of a longer
    horizon warm-started down); from a ``coarser`` grid's optimum too when given; the best (``starts`` records
    each, ``chosen`` the one reported).
    """
    method = exp.method if intervals is None else replace(exp.method, intervals=intervals)
    problem = exp.problem()
    factor = DOWN_FROM.get(exp.kind)
    if factor is not None and coarser is None:  # solve()'s two starts, each one's positive work recorded
        res, tried = solve_starts(problem, method, exp.ipopt, factor)
        if throw and not res.success:
            raise SolveFailed(res, hint="try more intervals or a better initial guess")
        works = [sum(work_summary(r.replay(exp.system()), exp.chain.n).positive) for _, r in tried]
        return replace(replay(exp.system(), res), starts=tuple({**row, "positive_work": w} for row, w in
                                                               zip(_starts(res), works, strict=True)))
    res = solve(problem, method, exp.ipopt, throw=throw and coarser is None)
    if coarser is None:
        return replace(replay(exp.system(), res), starts=_starts(res))
    tried = [("solve()", res), ("the coarser grid's optimum", solve(problem, method, exp.ipopt,
                                                                    initial_guess=coarser, throw=False))]
    if throw and not any(r.success for _, r in tried):
        solve(problem, method, exp.ipopt)  # raises SolveFailed with Ipopt's status
    best, (first, second) = best_start(tried)
    inner = tuple({**r, "chosen": r["chosen"] and first["chosen"]} for r in _starts(res)) or (first,)
    return replace(replay(exp.system(), best), starts=(*inner, second))


def _starts(res: OcpResult) -> tuple[dict, ...]:
    """The starts ``solve`` tried (its history's ``starts`` row; none for a kind with one start)."""
    row = next((h for h in res.history if h.get("step") == "starts"), None)
    return () if row is None else tuple(row["starts"])


def variant(exp: Experiment, *, stiffness: float | None = None, gravity: float | None = None) -> Experiment:
    """The same experiment with every joint's spring stiffness and/or the gravity changed."""
    if not isinstance(exp.chain, ChainParams):  # an internal invariant, not bad input
        raise AssertionError("the paper's planar chain")
    chain = exp.chain if gravity is None else replace(exp.chain, gravity=gravity)
    act = exp.actuator
    if stiffness is not None:
        if not isinstance(act, BsaParams | SeaParams):
            raise ValueError(f"variant: the {exp.kind} actuator has no fixed spring stiffness")
        act = replace(act, stiffness=(stiffness,) * exp.chain.n)
    return replace(exp, chain=chain, actuator=act)


def replay(system: System, res: OcpResult) -> ActuatorRun:
    tr = res.replay(system)
    return ActuatorRun(system=system, result=res, replay=tr, work=work_summary(tr, system.n))


def _refinement(exp: Experiment, base, progress) -> list[dict]:
    rows, prev, coarser = [], None, None
    for level in (1, 2, 4, 8):
        ivs = tuple(n * level for n in base) if isinstance(base, tuple) else base * level
        r = solve_actuator(exp, intervals=ivs, throw=False, coarser=coarser).result
        coarser = r if r.success else coarser
        row = {"actuator": exp.kind, "intervals": list(ivs) if isinstance(ivs, tuple) else [ivs],
               "v_tcp": r.v_tcp, "T_p": r.switch_times[0] if r.switch_times else None,
               "ipopt_status": r.status, "iterations": r.iterations, "solve_seconds": r.solve_seconds,
               "rel_change": None if prev is None else abs(r.v_tcp - prev) / prev}
        rows.append(row)
        prev = r.v_tcp
        progress(f"  refinement {exp.kind} {row['intervals']}: v_tcp = {r.v_tcp:.5f} m/s ({r.status})")
    return rows


def run(cfg: Sim1Config | None = None, progress: Callable[[str], None] = print) -> Sim1Result:
    """Solve and replay Simulation 1 (BSA and VSA), then the refinement and sensitivity studies."""
    cfg = Sim1Config() if cfg is None else cfg
    t0 = time.perf_counter()
    bsa_exp, vsa_exp = cfg.experiment(cfg.bsa), cfg.experiment(cfg.vsa)
    progress("sim1: BSA, maximise v_TCP (free switching time) ...")
    bsa = solve_actuator(bsa_exp)
    progress(f"sim1: BSA v_TCP = {bsa.result.v_tcp:.4f} m/s, T_p = {bsa.result.switch_times[0]:.4f} s, "
             f"{bsa.result.status}, {bsa.result.iterations} iterations, {bsa.result.solve_seconds:.2f} s")
    progress("sim1: VSA, maximise v_TCP ...")
    vsa = solve_actuator(vsa_exp)
    progress(f"sim1: VSA v_TCP = {vsa.result.v_tcp:.4f} m/s, {vsa.result.status}, "
             f"{vsa.result.iterations} iterations, {vsa.result.solve_seconds:.2f} s")
    energy = _energy(cfg, (bsa_exp, bsa), (vsa_exp, vsa), progress)
    refinement: list[dict] = []
    if cfg.refinement:
        progress("sim1: grid refinement ...")
        refinement += _refinement(bsa_exp, tuple(max(1, n // 4) for n in bsa_exp.intervals()), progress)
        refinement += _refinement(vsa_exp, max(1, vsa_exp.intervals()[0] // 4), progress)
    sensitivity: list[dict] = []
    if cfg.sensitivity:
        progress("sim1: sensitivity of the BSA optimum to K and gravity ...")
        if not isinstance(bsa_exp.chain, ChainParams):  # an internal invariant, not bad input
            raise AssertionError("the paper's planar chain")
        for g in (bsa_exp.chain.gravity, 0.0):
            for k in cfg.sensitivity_stiffness:
                r = solve_actuator(variant(bsa_exp, stiffness=k, gravity=g), throw=False).result
                sensitivity.append({"stiffness": k, "gravity": g, "v_tcp": r.v_tcp, "T_p": r.switch_times[0],
                                    "ipopt_status": r.status})
                progress(f"  K = {k:g} Nm/rad, g = {g:g}: v_tcp = {r.v_tcp:.4f} m/s, T_p = {r.switch_times[0]:.4f} s")
    return Sim1Result(config=cfg, experiments=(bsa_exp, vsa_exp), bsa=bsa, vsa=vsa, refinement=refinement,
                      sensitivity=sensitivity, wall_seconds=time.perf_counter() - t0, energy=energy)


def _energy(cfg: Sim1Config, bsa: tuple[Experiment, ActuatorRun], vsa: tuple[Experiment, ActuatorRun],
            progress: Callable[[str], None]) -> dict[str, list[Budgeted]]:
    """Each actuator at the other's positive motor work.

    With ``energy_budgets``, also over those budgets and the paper VSA's energy.
    """
    progress("sim1: like with like, each actuator with its positive motor work bounded ...")
    works = {"bsa": float(sum(bsa[1].work.positive)), "vsa": float(sum(vsa[1].work.positive))}
    grid = () if cfg.energy_budgets is None else (*cfg.energy_budgets, PAPER["vsa_energy"])
    return {me: budget_curve(exp, run.result, (*works.values(), *grid), progress)
            for me, (exp, run) in (("bsa", bsa), ("vsa", vsa))}


def parameters(res: Sim1Result) -> dict:
    cfg, (bsa_exp, vsa_exp) = res.config, res.experiments
    return {
        "config": {"t_f": bsa_exp.t_f, "stiffness": bsa_exp.bsa_system().params.stiffness[0],
                   "gravity": bsa_exp.chain.gravity, "modes": [m.name for m in bsa_exp.modes or ()],
                   "bsa_intervals": list(bsa_exp.intervals()),
                   "vsa_intervals": vsa_exp.intervals()[0], "refinement": cfg.refinement,
                   "sensitivity": cfg.sensitivity, "sensitivity_stiffness": list(cfg.sensitivity_stiffness)},
        "ipopt": bsa_exp.ipopt.as_dict(),
        "chain": as_dict(bsa_exp.chain),
        "bsa": as_dict(bsa_exp.actuator),
        "vsa": as_dict(vsa_exp.actuator),
        "collocation": {"degree": bsa_exp.method.degree, "scheme": bsa_exp.method.scheme},
        "experiments": {"bsa": bsa_exp.source, "vsa": vsa_exp.source},
        "assumptions": ASSUMPTIONS,
    }


def summary(res: Sim1Result) -> dict:
    vsa = res.vsa.summary()
    vsa["k0"] = [float(res.vsa.result.x0[res.vsa.system.index(f"k{i + 1}")]) for i in range(res.vsa.system.n)]
    eq = equal_energy(res.energy, res.works(), EQUAL_ENERGY_CONTROLS)
    eq["conclusion"] = conclusion(eq, res.bsa.replay.final("v_tcp"), res.vsa.replay.final("v_tcp"))
    eq["vsa_starts"] = list(res.vsa.starts)  # the unbounded VSA's local optima, each with its positive work
    return {"bsa": res.bsa.summary(), "vsa": vsa, "paper": PAPER, "equal_energy": eq, "refinement": res.refinement,
            "sensitivity": res.sensitivity, "parameters": parameters(res),
            "provenance": provenance(res.wall_seconds)}


def write(res: Sim1Result, out: Path) -> Path:
    """Write DIR/sim1/: summary.json, controls and states CSVs, figures 7-11 (PNG and PDF), the animations."""
    from bistiff.engine.motion import write_animations
    from bistiff.plotting.energy import fig_energy_speed
    from bistiff.plotting.figures import fig_bsa, fig_power, fig_sketch, fig_vsa, fig_work

    final = Path(out) / "sim1"
    with staged_dir(final) as d:
        figures = summary(res)
        write_json(d / "summary.json", figures)
        for kind, run, e in (("bsa", res.bsa, res.experiments[0]), ("vsa", res.vsa, res.experiments[1])):
            run.result.write_controls_csv(d / f"{kind}_controls.csv", t_f=None if e.t_f_bounds else e.t_f)
        res.bsa.replay.to_csv(d / "bsa_states.csv")
        res.vsa.replay.to_csv(d / "vsa_states.csv")
        runs = [(key, exp, run.result, run.replay.final("v_tcp"), f"{key}_controls.csv")
                for key, exp, run in (("bsa", res.experiments[0], res.bsa), ("vsa", res.experiments[1], res.vsa))]
        works = res.works()
        for key, (me, other) in (("vsa_at_bsa_work", ("vsa", "bsa")), ("bsa_at_vsa_work", ("bsa", "vsa"))):
            row = next(r for r in res.energy.get(me, ()) if r.budget == works[other])
            exp = res.experiments[0 if me == "bsa" else 1]
            row.result.write_controls_csv(d / EQUAL_ENERGY_CONTROLS[key], t_f=exp.t_f)
            runs.append((key, exp, row.result, row.replay_v_tcp, EQUAL_ENERGY_CONTROLS[key]))
        write_plans(d, [PlanEntry.of(key, experiment=exp.source, controls_csv=csv, x0=r.x0, schedule=r.schedule(),
                                     v_tcp_bistiff=v) for key, exp, r, v, csv in runs])
        n = res.bsa.system.n
        save_figure(fig_bsa(res.bsa.result, res.bsa.replay, res.bsa.system), d / "fig7_bsa")
        save_figure(fig_vsa(res.vsa.result, res.vsa.replay, res.vsa.system), d / "fig8_vsa")
        save_figure(fig_power({"BSA": res.bsa.replay, "VSA": res.vsa.replay}, n), d / "fig9_power")
        save_figure(fig_work({"BSA": res.bsa.work.to_dict(), "VSA": res.vsa.work.to_dict()}, n), d / "fig10_work")
        save_figure(fig_energy_speed(figures["equal_energy"], PAPER), d / "fig_energy_speed")
        save_figure(fig_sketch({"BSA": (res.bsa.replay, res.bsa.system), "VSA": (res.vsa.replay, res.vsa.system)}),
                    d / "fig11_sketch")
        write_animations(d, [("bsa_animation", "bsa_states.csv", res.bsa.system.chain_params, "Sim. 1, BSA"),
                             ("vsa_animation", "vsa_states.csv", res.vsa.system.chain_params, "Sim. 1, VSA")])
    return final
