"""`bistiff design`: the co-design optimum, its Pareto fronts and the actuator map, in parallel, resumably.

Writes DIR/design/: ``summary.json`` (``optimum``, ``pareto``, ``actuator_map``), ``optimum_controls.csv``
(t_start,t_end,mode,u1,u2), ``optimum_trajectory.csv`` (the replay), ``pareto_<front>.csv``,
``actuator_map.csv`` and the figures ``fig_pareto`` and ``fig_actuator_map``. The cases (``bistiff.design.studies``)
run in local processes (all cores) or on a Dask cluster, each stored in DIR/design/cases as it ends: a
rerun after a crash or Ctrl-C computes only the rest. The summary is written last; without it nothing is
a result.
"""

from __future__ import annotations

import csv
import os
import time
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
from bistiff.experiments.cases import check_scheduler, claim, progress_line, run_cases, store, stored
from bistiff.experiments.config import ConfigError, parse
from bistiff.experiments.io import save_figure, write_json
from bistiff.experiments.provenance import provenance

__all__ = ["design", "map_cases", "quick"]

MAX_WORKERS = 256


def map_cases(data: dict, horizons: tuple[float, ...]) -> list[DesignCase]:
    """The actuator map's cases: one per series (both tasks, all horizons), ``bsa_discovered`` per horizon.

    The discovered series solves every short sequence at each horizon (the costliest): one case per horizon
    keeps the workers busy alike.
    """
    out = [DesignCase(data, "map", ("bsa_discovered", (t,))) for t in horizons]
    return out + [DesignCase(data, "map", (a,)) for a in ACTUATOR_SERIES if a != "bsa_discovered"]


def design(experiment: dict, out: Path, *, scheduler: str | None = None, workers: int | None = None,
           progress: Callable[[str], None] | None = None) -> dict:
    """Run the design studies of an experiment with a [design] table into ``out/design``; the summary."""
    exp = parse(experiment)
    study = exp.study  # ConfigError without a [design] table
    if exp.kind != "bsa":
        raise ConfigError(f"actuator.kind = {exp.kind!r}: bistiff design compares actuators against a bsa; "
                          "give the bsa to design")
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise ConfigError(f"--workers = {workers}: must be an integer in 1..{MAX_WORKERS}")
    if scheduler:
        check_scheduler(scheduler)
    final = Path(out) / "design"
    claim(final, exp.fingerprint(), "design", "written by bistiff design\n")
    cases_dir = final / "cases"
    cases_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    n_workers = workers or os.cpu_count() or 1
    rows: dict[str, dict] = {}
    counts = {"done": 0, "solved": 0, "total": 0}

    def solve_all(specs: list[DesignCase]) -> list[dict]:
        todo = []
        for s in specs:
            row = stored(cases_dir / f"{s.key()}.json", s)
            if row is None:
                todo.append(s)
            else:
                rows[s.key()] = row
        counts["total"] += len(specs)
        counts["done"] += len(specs) - len(todo)
        if progress:
            progress(f"design: {len(specs)} cases, {len(specs) - len(todo)} on disk, {len(todo)} to solve"
                     + (f" on {scheduler}" if scheduler else f" with {n_workers} processes"))

        def on_result(row: dict) -> None:
            store(cases_dir, row)
            rows[row["key"]] = row
            counts["done"] += 1
            counts["solved"] += 1
            if progress:
                progress(progress_line(counts["done"], counts["total"], counts["solved"], time.perf_counter() - t0,
                                       f"{' '.join([row['kind'], *(a for a in row['args'] if isinstance(a, str))])}: "
                                       f"{row['status']}",
                                       command="design"))

        if todo:
            run_cases(todo, run_case, on_result, workers=n_workers, scheduler=scheduler)
        return [rows[s.key()] for s in specs]

    data = exp.source
    first = solve_all([DesignCase(data, "optimum"), *map_cases(data, study.horizons)])
    optimum = first[0]
    if not optimum.get("success"):
        raise ConfigError(f"design: the co-design did not converge ({optimum.get('status')}); "
                          "try more intervals or wider bounds")
    start = {k: optimum[k] for k in ("stiffness", "spring_inertia") if optimum.get(k) is not None}
    fronts = solve_all([DesignCase(data, "pareto", (front, tuple(front_bounds(exp, front, optimum,
                                                                              study.pareto_points)), start))
                        for front in FRONTS if front != "stiffness" or study.space.stiffness is not None])
    summary = _write(final, exp, optimum, fronts, first[1:], time.perf_counter() - t0)
    if progress:
        progress(f"design: done in {time.perf_counter() - t0:.0f} s; wrote {final}")
    return summary


def _write(final: Path, exp, optimum: dict, fronts: list[dict], maps: list[dict], wall: float) -> dict:
    rows = [optimum, *fronts, *maps]
    from bistiff.plotting.design import fig_actuator_map, fig_pareto
    from bistiff.simulate.inputs import write_controls_csv

    controls = final / "optimum_controls.csv"
    write_controls_csv(controls, optimum["controls"])
    _replay_csv(final / "optimum_trajectory.csv", controls, exp, optimum)
    pareto = [p for f in fronts for p in f.get("points", [])]
    for front in FRONTS:
        pts = [p for p in pareto if p["front"] == front]
        if pts:
            _csv(final / f"pareto_{front}.csv", [_flat(p) for p in pts])
    points = [p for m in maps for p in m.get("points", [])]
    points = _discovered_at_least_paper(bound_by_shorter(points))
    _csv(final / "actuator_map.csv", [{k: v for k, v in p.items() if k != "design"} | {
        "mode_sequence": " ".join(p.get("mode_sequence", []))} for p in points])
    best = {k: v for k, v in optimum.items() if k not in ("controls", "x0", "key", "kind", "args")}
    summary = {"name": exp.name, "design_space": {k: list(v) for k in ("stiffness", "spring_inertia")
                                                  if (v := getattr(exp.study.space, k)) is not None},
               "limits": None if exp.limits is None else {k: getattr(exp.limits, k) for k in exp.limits.kinds},
               "optimum": {**best, "controls_csv": str(controls.resolve())},
               "pareto": pareto, "actuator_map": points,
               "study": {"horizons": list(exp.study.horizons), "target_speed": exp.study.target_speed,
                         "pareto_points": exp.study.pareto_points, "series": list(ACTUATOR_SERIES)},
               # the cases' own wall times (summed over workers; a resumed run's provenance has only its own)
               "case_seconds": {k: sum(r.get("wall_seconds", 0.0) for r in rows if r["kind"] == k)
                                for k in ("optimum", "map", "pareto")},
               "failed_cases": [{"kind": r["kind"], "args": r["args"], "status": r["status"]}
                                for r in [*fronts, *maps] if not r.get("success")],
               "provenance": provenance(wall)}
    save_figure(fig_pareto(pareto, optimum), final / "fig_pareto")
    save_figure(fig_actuator_map(points, exp.study.target_speed), final / "fig_actuator_map")
    write_json(final / "summary.json.tmp", summary)
    (final / "summary.json.tmp").replace(final / "summary.json")
    return summary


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


def _csv(path: Path, rows: list[dict]) -> None:
    names: list[str] = []
    for r in rows:
        names += [k for k in r if k not in names]
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=names)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def _replay_csv(path: Path, controls_csv: Path, exp, optimum: dict) -> None:
    """The optimum's controls, read back from their file, replayed on the plain system with its design."""
    from bistiff.simulate import simulate
    from bistiff.simulate.inputs import load_controls_csv

    plain = exp.system_with({k: optimum[k] for k in exp.study.space.keys})
    controls, schedule = load_controls_csv(controls_csv)
    tr = simulate(plain, np.array(optimum["x0"][:plain.nx]), controls, schedule, samples_per_interval=6)
    tr.to_csv(path)


def quick(data: dict) -> dict:
    """A smoke-size version of an experiment's design study: a coarse grid, two horizons, three points a front."""
    return {**data, "method": {**data.get("method", {}), "intervals": [8, 4]},
            "design": {**data.get("design", {}), "horizons": [0.1, 0.2], "pareto_points": 3}}
