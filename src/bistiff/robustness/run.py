"""`bistiff robustness`: the plan's open loop and its LQR controllers over seeded perturbations.

The experiment's plan (its problem, solved once per process) is run under three controllers on the
same samples (``bistiff.robustness.spec.draw``): ``open_loop`` (the plan's motor velocities and clutch
times), ``lqr_time`` (the hybrid LQR, clutches at the plan's times) and ``lqr_state`` (the hybrid LQR,
clutches when the released spring reaches its planned deflection; ``bistiff.control``), each on the
perturbed plant in the ideal simulator. The samples are solved in chunks as cases (local processes or a
Dask cluster, ``bistiff.experiments.cases``), each kept in DIR/robustness/cases: a rerun resumes.

Writes DIR/robustness/summary.json (per controller ``v_tcp_nominal``, ``v_tcp_mean``, ``v_tcp_std``,
``v_tcp_p5``, ``v_tcp_p50``, ``v_tcp_p95``, ``success_rate`` (v >= 95 % of the nominal plan's) and
``samples``), samples.csv (one row per sample and controller: the perturbation and the outcome) and
fig_speed_histograms.png/pdf; and per perturbation alone, at -2, -1, -0.5, 0.5, 1 and 2 times its size
(``one_factor`` in the summary, fig_one_factor.png/pdf: speed against error size).
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from bistiff.control.closed_loop import Disturbance, run
from bistiff.control.lqr import hybrid_lqr, plan_reference
from bistiff.experiments.cases import check_scheduler, claim, progress_line, run_cases, store, stored
from bistiff.experiments.config import ConfigError, parse
from bistiff.experiments.io import save_figure, write_json
from bistiff.experiments.provenance import provenance
from bistiff.robustness.spec import RELATIVE, RobustnessSpec, Sample, draw, plant_of

__all__ = ["robustness", "CONTROLLERS", "SUCCESS", "ChunkCase", "solve_chunk"]

CONTROLLERS = ("open_loop", "lqr_time", "lqr_state")
SUCCESS = 0.95  # a sample succeeds when its speed is at least this fraction of the nominal plan's
CHUNK = 10  # samples per case


@dataclass(frozen=True)
class ChunkCase:
    """Samples ``first`` .. ``first + count - 1`` of the experiment's [robustness] draw."""

    experiment: dict
    first: int
    count: int

    def key(self) -> str:
        """A hash of the inputs: the case file's name."""
        blob = json.dumps({"experiment": self.experiment, "first": self.first, "count": self.count},
                          sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:20]

    def failed(self, message: str) -> dict:
        """The row of a case whose worker failed."""
        return {"key": self.key(), "first": self.first, "status": message, "success": False, "rows": []}


_PLANS: dict[str, Any] = {}  # per worker process: experiment hash -> (exp, system, plan, ref, lqr)


def _planned(data: dict):
    h = hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()
    if h not in _PLANS:
        from bistiff.ocp import solve

        exp = parse(data)
        system = exp.bsa_system()
        plan = solve(exp.problem(system), exp.method, exp.ipopt)
        ref = plan_reference(system, plan)
        _PLANS[h] = (exp, system, plan, ref, hybrid_lqr(system, ref))
    return _PLANS[h]


def _disturbance(spec: RobustnessSpec, s: Sample) -> Disturbance:
    return Disturbance(x0_offset=s.x0_offset, motor_lag=spec.motor_lag, noise=spec.noise, delay=spec.delay,
                       clutch_latency=spec.clutch_latency, clutch_jitter=s.clutch_jitter, seed=s.index)


def _guarded(row: dict[str, Any], body: Callable[[dict[str, Any]], None]) -> dict:
    """``body(row)`` fills the row; any failure becomes its status (a worker never raises); timed."""
    t0 = time.perf_counter()
    try:
        body(row)
        row.update({"status": "done", "success": True})
    except Exception as exc:  # noqa: BLE001 - a worker reports any failure as the case's status
        row.update({"status": f"error: {type(exc).__name__}: {exc}", "success": False})
    row["wall_seconds"] = time.perf_counter() - t0
    return row


def _each_controller(row: dict, system, plan, ref, lqr, disturbance: Disturbance, plant, **fields: Any) -> None:
    for name, gains, trigger in _controllers(lqr):
        tr = run(system, plan, ref, gains, trigger=trigger, disturbance=disturbance, plant=plant)
        row["rows"].append({**fields, "controller": name, "v_tcp": tr.final("v_tcp"),
                            "switched_at": tr.meta["switched_at"][0] if tr.meta["switched_at"] else None})


def _on_friction(exp, plan, plant, s: Sample | None) -> float | None:
    """The plan open loop on the friction model of the plant ([simulate.friction]: ramps, capacity, advance).

    Its clutch commands late by the sample's jitter and its capacity off by its error; None if the friction
    simulator fails (a Zeno chatter, an integrator failure).
    """
    from bistiff.errors import IntegrationError
    from bistiff.hybrid.friction import FrictionModel
    from bistiff.simulate.clutch_commands import ClutchCommands
    from bistiff.simulate.friction import simulate_friction
    from bistiff.simulate.inputs import Schedule

    fr = exp.simulate.friction
    schedule = plan.schedule()
    clutch = fr.clutch
    if s is not None:
        late = [*s.clutch_jitter, *([0.0] * len(schedule.entries))]
        schedule = Schedule((schedule.entries[0],
                             *[(t + late[i], m) for i, (t, m) in enumerate(schedule.entries[1:])]))
        clutch = replace(clutch, torque_max=clutch.torque_max * (1 + s.relative["torque_max"][0]))
    try:
        x0 = plan.x0 + (np.asarray(s.x0_offset) if s else 0.0)
        tr = simulate_friction(FrictionModel(plant), x0, plan.controls(),
                               ClutchCommands.from_schedule(schedule, clutch, advance=fr.advance))
    except IntegrationError:
        return None
    return tr.final("v_tcp")


def solve_chunk(case: ChunkCase) -> dict:
    """Every controller on the case's samples; a plain-data row (a failure is a status, never an exception)."""

    def body(row: dict) -> None:
        exp, system, plan, ref, lqr = _planned(case.experiment)
        spec = exp.robustness
        for s in draw(spec, system, len(ref.switches))[case.first:case.first + case.count]:
            plant = plant_of(exp.chain, exp.actuator, s)
            _each_controller(row, system, plan, ref, lqr, _disturbance(spec, s), plant, **s.row())
            if exp.simulate.friction is not None:
                row["rows"].append({**s.row(), "controller": "open_loop_friction",
                                    "v_tcp": _on_friction(exp, plan, plant, s)})
        row["v_tcp_nominal"] = plan.v_tcp
        row["plan"] = {"ipopt_status": plan.status, "reported_step": plan.reported_step, "v_tcp": plan.v_tcp}
        if exp.simulate.friction is not None:
            row["v_tcp_nominal_friction"] = _on_friction(exp, plan, system, None)

    return _guarded({"key": case.key(), "first": case.first, "rows": []}, body)


OFAT_SIZES = (-2.0, -1.0, -0.5, 0.5, 1.0, 2.0)  # multiples of the table's error size


@dataclass(frozen=True)
class FactorCase:
    """One perturbation alone, at OFAT_SIZES times its size in the table.

    Relative errors at every link or joint alike, a jitter on every switch, an offset on every motor angle;
    the lags, delays and noise only at the non-negative sizes. A negative jitter after a state-triggered
    switch is clipped to zero (a clutch cannot act before its command).
    """

    experiment: dict
    factor: str

    def key(self) -> str:
        """A hash of the inputs: the case file's name."""
        blob = json.dumps({"experiment": self.experiment, "factor": self.factor}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:20]

    def failed(self, message: str) -> dict:
        """The row of a case whose worker failed."""
        return {"key": self.key(), "factor": self.factor, "status": message, "success": False, "rows": []}


def factors(spec: RobustnessSpec) -> list[str]:
    """The perturbations the table sets (non-zero), in the table's order."""
    return [k for k in ("mass", "inertia", "com", "stiffness", "spring_inertia", "x0_offset", "motor_lag",
                        "noise", "delay", "clutch_latency", "clutch_jitter") if getattr(spec, k) > 0]


def solve_factor(case: FactorCase) -> dict:
    """Every controller with one perturbation at each size (the others off); a plain-data row."""

    def body(row: dict) -> None:
        exp, system, plan, ref, lqr = _planned(case.experiment)
        size, n_sw = getattr(exp.robustness, case.factor), len(ref.switches)
        for m in OFAT_SIZES:
            e = m * size
            if case.factor in ("motor_lag", "noise", "delay", "clutch_latency") and e < 0:
                continue
            rel = {k: (e if k == case.factor else 0.0,) * system.n for k in RELATIVE}
            x0 = np.zeros(system.nx)
            if case.factor == "x0_offset":
                x0[[i for i, n in enumerate(system.state_names) if n.startswith("theta")]] = e
            sample = Sample(0, rel, tuple(x0), (e,) * n_sw if case.factor == "clutch_jitter" else (0.0,) * n_sw)
            d = Disturbance(x0_offset=sample.x0_offset, clutch_jitter=sample.clutch_jitter,
                            **{k: e for k in ("motor_lag", "noise", "delay", "clutch_latency") if k == case.factor})
            _each_controller(row, system, plan, ref, lqr, d, plant_of(exp.chain, exp.actuator, sample),
                             factor=case.factor, error=e)

    return _guarded({"key": case.key(), "factor": case.factor, "rows": []}, body)


def _controllers(lqr):
    return (("open_loop", None, "time"), ("lqr_time", lqr, "time"), ("lqr_state", lqr, "state"))


def robustness(experiment: dict, out: Path, *, samples: int | None = None, seed: int | None = None,
               workers: int | None = None, scheduler: str | None = None,
               progress: Callable[[str], None] | None = None) -> dict:
    """Run the Monte Carlo study of an experiment with a [robustness] table into ``out/robustness``."""
    exp = parse(experiment)
    exp.bsa_system()
    if exp.robustness is None:
        raise ConfigError("robustness: missing; add a [robustness] table (mass = 0.1, clutch_jitter = 0.005, ...)")
    changes = {k: v for k, v in (("samples", samples), ("seed", seed)) if v is not None}
    if changes:
        try:
            exp.robustness.with_(**changes)
        except ValueError as exc:
            raise ConfigError(str(exc).replace("robustness.", "--")) from None
        experiment = {**experiment, "robustness": {**experiment.get("robustness", {}), **changes}}
        exp = parse(experiment)
    if workers is not None and not 1 <= workers <= 256:
        raise ConfigError(f"--workers = {workers}: must be an integer in 1..256")
    if scheduler:
        check_scheduler(scheduler)
    spec = exp.robustness
    assert spec is not None
    final = Path(out) / "robustness"
    claim(final, exp.fingerprint(), "robustness", "written by bistiff robustness\n", name=exp.name)
    cases_dir = final / "cases"
    cases_dir.mkdir(parents=True, exist_ok=True)
    chunks = [ChunkCase(experiment, k, min(CHUNK, spec.samples - k)) for k in range(0, spec.samples, CHUNK)]
    specs: list = [*chunks, *(FactorCase(experiment, f) for f in (factors(spec) if spec.one_factor else []))]
    rows: dict[str, dict] = {}
    todo = []
    for s in specs:
        r = stored(cases_dir / f"{s.key()}.json", s)
        if r is None or not r.get("success"):
            todo.append(s)
        else:
            rows[s.key()] = r
    n_workers = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    if progress:
        progress(f"robustness: {spec.samples} samples in {len(specs)} cases, {len(rows)} on disk, {len(todo)} to "
                 "solve" + (f" on {scheduler}" if scheduler else f" with {n_workers} processes"))
    solved = 0

    def on_result(row: dict) -> None:
        nonlocal solved
        store(cases_dir, row)
        rows[row["key"]] = row
        solved += 1
        if progress:
            progress(progress_line(len(rows), len(specs), solved, time.perf_counter() - t0,
                                   f"{_label(row)}: {row['status']}", command="robustness"))

    if todo:
        run_cases(todo, solve_case, on_result, workers=n_workers, scheduler=scheduler)
    ordered = [rows[s.key()] for s in specs]
    failed = [r for r in ordered if not r.get("success")]
    if failed:
        raise ConfigError(f"robustness: {len(failed)} case(s) failed ({failed[0]['status']}); rerun to retry them")
    return _write(final, exp, spec, ordered[:len(chunks)], ordered[len(chunks):], time.perf_counter() - t0)


def solve_case(case: ChunkCase | FactorCase) -> dict:
    """A chunk of Monte Carlo samples or a one-factor sweep (the workers' entry point)."""
    return solve_chunk(case) if isinstance(case, ChunkCase) else solve_factor(case)


def _label(row: dict) -> str:
    return f"samples {row['first']}.." if "first" in row else f"{row['factor']} alone"


def _stats(v: np.ndarray, nominal: float) -> dict:
    return {"v_tcp_nominal": nominal, "v_tcp_mean": float(v.mean()), "v_tcp_std": float(v.std(ddof=1)) if v.size > 1
            else 0.0, "v_tcp_p5": float(np.percentile(v, 5)), "v_tcp_p50": float(np.percentile(v, 50)),
            "v_tcp_p95": float(np.percentile(v, 95)), "success_rate": float(np.mean(v >= SUCCESS * nominal)),
            "samples": int(v.size)}


def _write(final: Path, exp, spec: RobustnessSpec, chunks: list[dict], sweeps: list[dict], wall: float) -> dict:
    from bistiff.plotting.robustness import fig_histograms, fig_one_factor

    nominal = chunks[0]["v_tcp_nominal"]
    rows = [r for c in chunks for r in c["rows"]]
    speeds = {c: np.array([r["v_tcp"] for r in rows if r["controller"] == c]) for c in CONTROLLERS}
    summary = {"name": exp.name, "spec": {k: getattr(spec, k) for k in spec.__dataclass_fields__},
               **{c: _stats(v, nominal) for c, v in speeds.items()},
               "one_factor": [r for c in sweeps for r in c["rows"]],
               **({"friction": {"open_loop": _stats(np.array([r["v_tcp"] for r in rows if r["controller"] ==
                                                              "open_loop_friction" and r["v_tcp"] is not None]),
                                                    chunks[0]["v_tcp_nominal_friction"]),
                                "failed_samples": sum(r["v_tcp"] is None for r in rows
                                                      if r["controller"] == "open_loop_friction")}}
                  if "v_tcp_nominal_friction" in chunks[0] else {}),
               "plan": chunks[0]["plan"],  # the nominal plan: Ipopt's status and the solve step it reports
               "success_threshold": SUCCESS,
               "case_seconds": sum(c.get("wall_seconds", 0.0) for c in [*chunks, *sweeps]),
               "provenance": provenance(wall)}
    names: list[str] = []
    for r in rows:
        names += [k for k in r if k not in names]
    tmp = final / "samples.csv.tmp"
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=names)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(final / "samples.csv")
    save_figure(fig_histograms(speeds, nominal), final / "fig_speed_histograms")
    if summary["one_factor"]:
        save_figure(fig_one_factor(summary["one_factor"], nominal), final / "fig_one_factor")
    write_json(final / "summary.json.tmp", summary)
    (final / "summary.json.tmp").replace(final / "summary.json")
    return summary
