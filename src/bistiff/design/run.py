"""`bistiff design`: the co-design optimum, its Pareto fronts and the actuator map, in parallel, resumably.

Writes DIR/design/: ``summary.json`` (``optimum``, ``pareto``, ``actuator_map``), ``optimum_controls.csv``
(t_start,t_end,mode,u1,u2), ``optimum_trajectory.csv`` (the replay), ``pareto_<front>.csv``,
``actuator_map.csv`` and the figures ``fig_pareto`` and ``fig_actuator_map``. The cases (``bistiff.design.studies``)
run in local processes (all cores) or on a Dask cluster, each stored in DIR/design/cases as it ends: a
rerun after a crash or Ctrl-C computes only the rest. The summary is written last; without it nothing is
a result.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from bistiff.design.studies import (
    ACTUATOR_SERIES,
    FRONTS,
    DesignCase,
    bound_by_shorter,
    front_bounds,
    run_case,
)
from bistiff.design.table import design_study
from bistiff.engine.io import save_figure, write_csv, write_json
from bistiff.engine.provenance import provenance
from bistiff.engine.study import Study
from bistiff.errors import ConfigError
from bistiff.experiments.config import Experiment, parse
from bistiff.experiments.runner import plan_controls, plant_timing
from bistiff.params import ActuatorKind

__all__ = ["design", "map_cases", "quick", "sea_beats_bsa", "SERIES_BY_COST"]

SERIES_BY_COST = ("vsa", "bsa_paper", "sea_designed", "sea_fixed", "rigid")  # the map's series, costliest first


def map_cases(data: dict, horizons: tuple[float, ...]) -> list[DesignCase]:
    """The actuator map's cases: one per series (both tasks, all horizons), ``bsa_discovered`` per horizon.

    The discovered series solves every short sequence at each horizon (the costliest): one case per horizon
    keeps the workers busy alike. Longest first (the workers take the cases in order, so a long case last
    leaves a core idle): the whole series by their cost on the shipped study (vsa 97 s, bsa_paper 83 s,
    sea_designed 50 s, sea_fixed 31 s of CPU), the discovered horizons longest first, the rigid arm (1 s)
    last. The order changes no row: each case is independent and the rows are sorted when written.
    """
    series = [DesignCase(data, "map", (a,)) for a in SERIES_BY_COST if a in ACTUATOR_SERIES]
    found = [DesignCase(data, "map", ("bsa_discovered", (t,))) for t in sorted(horizons, reverse=True)]
    return [*series[:-1], *found, series[-1]]


def design(experiment: Experiment | dict, out: Path, *, scheduler: str | None = None, workers: int | None = None,
           progress: Callable[[str], None] | None = None) -> dict:
    """Run the design studies of an experiment with a [design] table into ``out/design``; the summary.

    ``experiment``: a loaded Experiment (or a file's data, parsed here); the cases carry its source.
    """
    exp = experiment if isinstance(experiment, Experiment) else parse(experiment)
    study = design_study(exp)  # ConfigError without a [design] table
    if exp.kind is not ActuatorKind.BSA:
        raise ConfigError(f"actuator.kind = {exp.kind!r}: bistiff design compares actuators against a bsa; "
                          "give the bsa to design")
    from bistiff.experiments.start import default_start

    if (exp.start or default_start(exp.system(), exp.q0)) == "equilibrium":
        raise ConfigError("robot.start = \"equilibrium\": bistiff design chooses the springs, and the deflection "
                          "that holds gravity at q0 would move with them (and the VSA's with its stiffness); give "
                          "robot.start = \"rest\", or a q0 that gravity does not load")
    final = Path(out) / "design"
    run = Study("design", final, exp.fingerprint(), workers=workers, scheduler=scheduler, progress=progress)
    with run:
        summary = _solve_all(run, exp, study, final)
    if progress:
        progress(f"design: done in {run.seconds:.0f} s; wrote {final}")
    return summary


def _describe(row: dict) -> str:
    return " ".join([row["kind"], *(a for a in row["args"] if isinstance(a, str))])


def _solve_all(run: Study, exp: Experiment, study, final: Path) -> dict:
    """The optimum and the map, then the fronts from the optimum; the summary."""
    data = exp.source
    first = run.solve([DesignCase(data, "optimum"), *map_cases(data, study.horizons)], run_case, _describe)
    optimum = first[0]
    if not optimum.get("success"):
        raise ConfigError(f"design: the co-design did not converge ({optimum.get('status')}); "
                          "try more intervals or wider bounds")
    start = {k: optimum[k] for k in ("stiffness", "spring_inertia") if optimum.get(k) is not None}
    fronts = run.solve([DesignCase(data, "pareto", (front, tuple(front_bounds(exp, front, optimum,
                                                                              study.pareto_points)), start))
                        for front in FRONTS if front != "stiffness" or study.space.stiffness is not None],
                       run_case, _describe)
    return _write(final, exp, optimum, fronts, first[1:], run.seconds)


def _write(final: Path, exp, optimum: dict, fronts: list[dict], maps: list[dict], wall: float) -> dict:
    rows = [optimum, *fronts, *maps]
    from bistiff.engine.plans import PlanEntry, write_plans
    from bistiff.plotting.design import fig_actuator_map, fig_pareto

    controls = final / "optimum_controls.csv"
    issued = plan_controls(exp, controls, optimum["controls"])  # the clutch commands as issued
    values = {k: optimum[k] for k in ("stiffness", "spring_inertia") if optimum.get(k) is not None}
    n_states = exp.system_with(values).nx  # the designed system's start (the design's own states dropped)
    write_plans(final, [PlanEntry.of("optimum", experiment=exp.source, values=values, controls_csv=controls.name,
                                     x0=optimum["x0"][:n_states], schedule=issued,
                                     v_tcp_bistiff=optimum["replay_v_tcp"])])
    _replay_csv(final / "optimum_trajectory.csv", controls, exp, optimum)
    pareto = [p for f in fronts for p in f.get("points", [])]
    for front in FRONTS:
        pts = [p for p in pareto if p["front"] == front]
        if pts:
            write_csv(final / f"pareto_{front}.csv", [_flat(p) for p in pts])
    points = [p for m in maps for p in m.get("points", [])]
    points = _discovered_at_least_paper(bound_by_shorter(points))
    write_csv(final / "actuator_map.csv", [{k: v for k, v in p.items() if k != "design"} | {
        "mode_sequence": " ".join(p.get("mode_sequence", []))} for p in points])
    best = {k: v for k, v in optimum.items() if k not in ("controls", "x0", "key", "kind", "args")}
    space = design_study(exp).space
    summary = {"name": exp.name, "experiment": exp.source,
               "design_space": {k: list(v) for k in ("stiffness", "spring_inertia")
                                if (v := getattr(space, k)) is not None},
               "limits": None if exp.limits is None else {k: getattr(exp.limits, k) for k in exp.limits.kinds},
               "optimum": {**best, "controls_csv": str(controls.resolve())},
               "pareto": pareto, "actuator_map": points, "sea_beats_bsa": sea_beats_bsa(points),
               "study": {"horizons": list(design_study(exp).horizons), "target_speed": design_study(exp).target_speed,
                         "pareto_points": design_study(exp).pareto_points, "series": list(ACTUATOR_SERIES),
                         # the series without a motor-lag state: their motors are ideal velocity sources
                         "ideal_motor_series": [a for a in ("vsa", "rigid") if exp.motor_lag > 0]},
               # the cases' own wall times (summed over workers; a resumed run's provenance has only its own)
               "case_seconds": {k: sum(r.get("wall_seconds", 0.0) for r in rows if r["kind"] == k)
                                for k in ("optimum", "map", "pareto")},
               "failed_cases": [{"kind": r["kind"], "args": r["args"], "status": r["status"]}
                                for r in [*fronts, *maps] if not r.get("success")],
               **plant_timing(exp, issued), "provenance": provenance(wall)}
    save_figure(fig_pareto(pareto, optimum), final / "fig_pareto")
    save_figure(fig_actuator_map(points, design_study(exp).target_speed), final / "fig_actuator_map")
    write_json(final / "summary.json", summary)
    return summary


def sea_beats_bsa(points: list[dict]) -> list[dict]:
    """The map's cells where the SEA of the BSA's stiffness (``sea_fixed``) beats the best BSA, and by how much.

    The SEA is the J_s -> 0 limit of a BSA locked in SEA-SEA (no spring inertia to carry), not a special case of
    the BSA: where the BSA gains nothing from its clutches the SEA can be the faster (or cheaper) of the two.
    ``by``: the SEA's advantage relative to the BSA's value.
    """
    cells: dict[tuple[str, float], dict[str, float]] = {}
    for p in points:
        if p["actuator"] in ("sea_fixed", "bsa_discovered") and p["value"] is not None:
            cells.setdefault((p["task"], p["t_f"]), {})[p["actuator"]] = p["value"]
    out = []
    for (task, t_f), v in sorted(cells.items()):
        if len(v) < 2:
            continue
        sea, bsa = v["sea_fixed"], v["bsa_discovered"]
        gain = (sea - bsa) / bsa if task == "max_speed" else (bsa - sea) / bsa
        if gain > 0:
            out.append({"task": task, "t_f": t_f, "sea_fixed": sea, "bsa_discovered": bsa, "by": gain})
    return out


def _discovered_at_least_paper(points: list[dict]) -> list[dict]:
    """The discovered BSA series searches over the paper's sequence too: never below it at a horizon."""
    paper = {(p["task"], p["t_f"]): p for p in points if p["actuator"] == "bsa_paper" and p["value"] is not None}
    out = []
    for p in points:
        q = paper.get((p["task"], p["t_f"]))
        if q is not None and p["actuator"] == "bsa_discovered" and (p["value"] is None or (
                q["value"] > p["value"] if p["task"] == "max_speed" else q["value"] < p["value"])):
            p = {**q, "actuator": "bsa_discovered", "start": f"the paper's sequence ({q['start']})"}
        out.append(p)
    return out


def _flat(p: dict) -> dict:
    out = {}
    for k, v in p.items():
        if isinstance(v, list):
            out.update({f"{k}{i + 1}": x for i, x in enumerate(v)})
        else:
            out[k] = v
    return out


def _replay_csv(path: Path, controls_csv: Path, exp, optimum: dict) -> None:
    """The optimum's controls, read back from their file, replayed on the plain system with its design."""
    from bistiff.simulate.ideal import simulate
    from bistiff.simulate.inputs import load_controls_csv

    plain = exp.system_with({k: optimum[k] for k in design_study(exp).space.keys})
    controls, commands = load_controls_csv(controls_csv)  # the clutch commands as issued: they act a latency later
    tr = simulate(plain, np.array(optimum["x0"][:plain.nx]), controls, exp.acting(commands), samples_per_interval=6)
    tr.to_csv(path)


def quick(data: dict) -> dict:
    """A smoke-size version of an experiment's design study: a coarse grid, two horizons, three points a front."""
    return {**data, "method": {**data.get("method", {}), "intervals": [8, 4]},
            "design": {**data.get("design", {}), "horizons": [0.1, 0.2], "pareto_points": 3}}
