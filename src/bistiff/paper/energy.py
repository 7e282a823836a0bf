"""Simulation 1 like with like: each actuator's best speed for a budget of positive motor work.

The paper compares the BSA (2.99 m/s, 10.16 J) and the VSA (2.97 m/s, 9.92 J) at about the same energy.
bistiff's optima use different energies (the VSA's best spends more), so comparing their speeds alone
compares unlike things. Here each actuator is solved again with its motors' positive work bounded
(``Limits.positive_work``, an epigraph in the transcription): at the other actuator's work
(``equal_energy``), and over a grid of budgets (the speed-energy curve).

Each budget is solved from two warm starts: down from the next larger budget's optimum (the first from the
unbounded optimum) and up from the next smaller one's; the better is kept and both are recorded. A larger
budget cannot lower the best speed (its optimum is feasible for it), so the curve is non-decreasing; a test
holds it. Every plan is replayed and its replayed positive work holds the budget (``hold_on_replay``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from bistiff.experiments.config import Experiment
from bistiff.ocp.problem import Limits
from bistiff.ocp.result import OcpResult
from bistiff.ocp.solve import best_start, solve
from bistiff.ocp.tighten import hold_on_replay

__all__ = ["BUDGETS", "Budgeted", "budget_curve", "equal_energy", "conclusion"]

BUDGETS = (2.0, 4.0, 6.0, 8.0, 12.0, 14.0)  # J, the curve's grid (with the two optima's own works and the paper's)
BINDING = 1e-3  # a budget binds when the replayed work is within this (relative) of it


@dataclass(frozen=True)
class Budgeted:
    """One actuator's optimum with its positive motor work at most ``budget``, replayed."""

    actuator: str
    budget: float  # J
    result: OcpResult
    replay_v_tcp: float  # m/s
    positive_work: float  # J, on the replay
    starts: tuple[dict, ...]  # per warm start: its name, Ipopt's status, v_TCP, chosen

    def row(self) -> dict:
        """The figures of summary.json."""
        return {"actuator": self.actuator, "budget": self.budget, "v_tcp": self.result.v_tcp,
                "replay_v_tcp": self.replay_v_tcp, "positive_work": self.positive_work,
                "binding": self.positive_work >= self.budget * (1 - BINDING), "ipopt_status": self.result.status,
                "starts": list(self.starts)}


def _budgeted(exp: Experiment, budget: float, tried: list[tuple[str, OcpResult]]) -> Budgeted:
    from bistiff.analysis.power import work_summary

    best, starts = best_start(tried)
    problem = exp.problem().with_(limits=_with_budget(exp.limits, budget))
    held = hold_on_replay(problem, exp.method, exp.ipopt, best)
    return Budgeted(actuator=exp.kind, budget=budget, result=held.result, replay_v_tcp=held.replay.final("v_tcp"),
                    positive_work=float(sum(work_summary(held.replay, exp.chain.n).positive)), starts=starts)


def _with_budget(limits: Limits | None, budget: float) -> Limits:
    from dataclasses import replace

    return Limits(positive_work=budget) if limits is None else replace(limits, positive_work=budget)


def _solve_at(exp: Experiment, budget: float, start: OcpResult) -> OcpResult:
    problem = exp.problem().with_(limits=_with_budget(exp.limits, budget))
    return solve(problem, exp.method, exp.ipopt, initial_guess=start, throw=False)


def budget_curve(exp: Experiment, unbounded: OcpResult, budgets: Sequence[float],
                 progress: Callable[[str], None] = print) -> list[Budgeted]:
    """The experiment's optimum at each budget (J), ascending; two warm starts each (module docstring)."""
    order = sorted(set(budgets))
    down: dict[float, OcpResult] = {}
    start = unbounded
    for b in reversed(order):
        down[b] = _solve_at(exp, b, start)
        start = down[b] if down[b].success else start
    out: list[Budgeted] = []
    start = down[order[0]]
    for b in order:
        tried = [("down from the larger budget", down[b])]
        if b != order[0]:
            tried.append(("up from the smaller budget", _solve_at(exp, b, start)))
        row = _budgeted(exp, b, tried)
        start = row.result if row.result.success else start
        out.append(row)
        progress(f"  {exp.kind} at most {b:.2f} J of positive motor work: v_tcp = {row.replay_v_tcp:.4f} m/s "
                 f"({row.positive_work:.2f} J, {row.result.status})")
    return out


def equal_energy(curves: dict[str, list[Budgeted]], works: dict[str, float], controls: dict[str, str]) -> dict:
    """summary.json's ``equal_energy``: each actuator at the other's positive work, and both curves.

    ``curves``: per actuator ("bsa", "vsa"), its budgeted optima (holding the other's work among the
    budgets); ``works``: each actuator's unbounded positive work; ``controls``: the controls file of each
    equal-energy plan.
    """
    out: dict = {}
    for key, (me, other) in (("vsa_at_bsa_work", ("vsa", "bsa")), ("bsa_at_vsa_work", ("bsa", "vsa"))):
        row = next(r for r in curves[me] if r.budget == works[other])
        out[key] = {**row.row(), "controls_csv": controls[key]}
    out["curve"] = [r.row() for me in ("bsa", "vsa") for r in curves[me]]
    return out


def conclusion(eq: dict, bsa_v: float, vsa_v: float) -> str:
    """The comparison in one sentence, from the numbers."""
    v_b = eq["vsa_at_bsa_work"]
    gain = v_b["replay_v_tcp"] / bsa_v - 1
    faster = "faster" if gain > 0 else "slower"
    b_v = eq["bsa_at_vsa_work"]
    more = "uses" if not b_v["binding"] else "is held to"
    return (f"For the same positive motor work the VSA is {faster} than the BSA: at the BSA's "
            f"{v_b['budget']:.2f} J it reaches {v_b['replay_v_tcp']:.4f} m/s, {abs(gain) * 100:.1f} % "
            f"{'above' if gain > 0 else 'below'} the BSA's {bsa_v:.4f} m/s, while the BSA given the VSA's "
            f"{b_v['budget']:.2f} J {more} {b_v['positive_work']:.2f} J and reaches {b_v['replay_v_tcp']:.4f} m/s "
            f"(the VSA's own optimum: {vsa_v:.4f} m/s).")


def energy_section(s1: dict) -> list[str]:
    """The report's section: the speed per budget of both actuators, the conclusion, the paper's VSA placed."""
    from bistiff.paper.tables import cell, table

    eq, paper = s1["equal_energy"], s1["paper"]
    by = {(r["actuator"], round(r["budget"], 9)): r for r in eq["curve"]}
    budgets = sorted({b for _, b in by})
    rows = [[cell(b, 2), *(x for kind in ("bsa", "vsa") for x in (
        (cell(by[kind, b]["replay_v_tcp"], 4), cell(by[kind, b]["positive_work"], 2)) if (kind, b) in by
        else ("–", "–")))] for b in budgets]
    lines = ["## Equal energy (Simulation 1, like with like)", "",
             "Each actuator's best v_TCP(t_f) with its motors' positive work bounded by a budget (the paper's "
             "\"energy injected\"; `[limits] positive_work`), replayed; the work is the replay's.", ""]
    lines += table(["budget [J]", "BSA v_TCP [m/s]", "BSA work [J]", "VSA v_TCP [m/s]", "VSA work [J]"], rows)
    lines += [f"- {eq['conclusion']}"]
    at_paper = by.get(("vsa", round(paper["vsa_energy"], 9)))
    local = [s for s in eq.get("vsa_starts", ()) if not s["chosen"] and "positive_work" in s]
    if at_paper is not None:
        lines += [f"- The paper's VSA, {paper['vsa_v_tcp']} m/s with {paper['vsa_energy']} J, is "
                  f"{(1 - paper['vsa_v_tcp'] / at_paper['replay_v_tcp']) * 100:.1f} % below bistiff's VSA with "
                  f"that budget ({cell(at_paper['replay_v_tcp'], 4)} m/s): not the optimum at its own energy."
                  + "".join(f" bistiff's {s['start']} start ends in a local optimum of the unbounded problem at "
                            f"{cell(s['v_tcp'], 4)} m/s with {cell(s['positive_work'], 2)} J, about the paper's "
                            "energy: the paper's 2.97 m/s is very likely such a local optimum (its k0 is not "
                            "printed)." for s in local)]
    return lines + [""]
