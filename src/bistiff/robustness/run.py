"""`bistiff robustness`: the plan's open loop, its LQR controllers and an MPC over seeded perturbations.

The experiment's plan (its problem, solved once per process) is run under the table's controllers on the
same samples (``bistiff.robustness.spec.draw``): ``open_loop`` (the plan's motor velocities and clutch
times), ``lqr_time`` (the hybrid LQR, clutches at the plan's times), ``lqr_state`` (the hybrid LQR,
clutches when the released spring reaches its planned deflection; ``bistiff.control``) and ``mpc``
(re-planning every 5 ms from the measured state, ``bistiff.control.mpc``), each on the perturbed plant in the
ideal simulator. The samples are solved in chunks as cases (local processes or a Dask cluster,
``bistiff.engine.cases``), each kept in DIR/robustness/cases: a rerun resumes.

Writes DIR/robustness/summary.json (per controller ``v_tcp_nominal``, ``v_tcp_mean``, ``v_tcp_std``,
``v_tcp_p5``, ``v_tcp_p50``, ``v_tcp_p95``, ``success_rate`` (v >= 95 % of the nominal plan's) and
``samples``), samples.csv (one row per sample and controller: the perturbation and the outcome) and
fig_speed_histograms.png/pdf; and per perturbation alone, at -2, -1, -0.5, 0.5, 1 and 2 times its size
(``one_factor`` in the summary, fig_one_factor.png/pdf: speed against error size).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bistiff.control.closed_loop import Loop, Trigger, run, run_friction
from bistiff.control.lqr import HybridLqr
from bistiff.control.plant_loop import Disturbance
from bistiff.engine.cases import Case, guarded
from bistiff.engine.io import save_figure, write_csv, write_json
from bistiff.engine.provenance import provenance
from bistiff.engine.study import Study
from bistiff.errors import ConfigError
from bistiff.experiments.config import Experiment, parse
from bistiff.nlp.compiled import has_compiler
from bistiff.ocp.warm import SQP_SOLVERS
from bistiff.robustness import bound
from bistiff.robustness.mpc import mpc_rows, mpc_summary
from bistiff.robustness.planned import Planned, disturbance_of, planned, sample_clutch
from bistiff.robustness.spec import CONTROLLERS, RELATIVE, RobustnessSpec, Sample, draw, robustness_spec

__all__ = ["robustness", "CONTROLLERS", "SUCCESS", "ChunkCase", "solve_chunk", "friction_speeds"]

SUCCESS = 0.95  # a sample succeeds when its speed is at least this fraction of the nominal plan's
CHUNK = 10  # samples per case


@dataclass(frozen=True)
class ChunkCase(Case):
    """Samples ``first`` .. ``first + count - 1`` of the experiment's [robustness] draw."""

    experiment: dict  # ``Experiment.source`` (paths resolved)
    first: int
    count: int

    def label(self) -> dict:
        """The first sample."""
        return {"first": self.first}

    def failed(self, message: str) -> dict:
        """The row of a case whose worker failed (no rows)."""
        return {**super().failed(message), "rows": []}


def _each_controller(row: dict, p: Planned, *, disturbance: Disturbance, plant, drawn: Sample | None = None,
                     friction: bool = False, fields: dict[str, Any]) -> None:
    """Every controller of the table on the plant in the ideal simulator, and with ``friction`` on its clutches.

    On friction clutches ([simulate.friction], the capacity off by the sample's error): rows ``<name>_friction``,
    v_tcp None where the friction simulator fails (a Zeno chatter, an integrator failure). ``fields``: the
    columns every row of this sample carries (its errors, or the swept factor and its size).
    """
    from bistiff.actuators.friction import FrictionModel

    spec = robustness_spec(p.experiment)
    model = FrictionModel(plant) if friction else None  # its stick sets built once for every controller
    # the LQRs are designed on the model the plant has: its motor lag (a one-factor row may have none)
    for name, gains, trigger in _controllers(p.lqr_for(disturbance.motor_lag, disturbance.motor_start),
                                             spec.controllers):
        tr = run(p.system, p.plan, p.reference, gains, trigger=trigger,
                 loop=Loop(disturbance=disturbance, plant=plant, lead=spec.lead()))
        row["rows"].append({**fields, "controller": name, "v_tcp": tr.final("v_tcp"),
                            "switched_at": tr.meta["switched_at"][0] if tr.meta["switched_at"] else None})
        if friction:
            v, at = _on_friction(p, gains=gains, trigger=trigger, disturbance=disturbance, plant=plant,
                                 sample=drawn, model=model)
            row["rows"].append({**fields, "controller": f"{name}_friction", "v_tcp": v, "switched_at": at})
    if "mpc" in spec.controllers:
        mpc_rows(row, p, disturbance=disturbance, plant=plant, drawn=drawn, model=model, fields=fields)


def _on_friction(p: Planned, *, gains: HybridLqr | None = None, trigger: Trigger = "time",
                 disturbance: Disturbance | None = None, plant=None, sample: Sample | None = None,
                 model=None) -> tuple[float | None, float | None]:
    """One controller on the friction clutches of the plant: (v_TCP(t_f), first switch) or (None, None).

    ``plant``: the perturbed system (default: the nominal one); ``sample``: whose capacity error applies.
    """
    from bistiff.errors import IntegrationError

    fr = p.friction
    try:
        loop = Loop(disturbance=disturbance or Disturbance(), plant=plant, lead=robustness_spec(p.experiment).lead(),
                    advance=fr.advance, samples=0)
        tr = run_friction(p.system, p.plan, p.reference, gains, sample_clutch(fr.clutch, sample), trigger=trigger,
                          loop=loop, model=model)
    except IntegrationError:
        return None, None
    return tr.final("v_tcp"), (tr.meta["switched_at"][0] if tr.meta["switched_at"] else None)


def solve_chunk(case: ChunkCase) -> dict:
    """Every controller on the case's samples; a plain-data row (a failure is a status, never an exception)."""

    def body(row: dict) -> None:
        p = planned(case.experiment)
        exp, plan = p.experiment, p.plan
        spec = robustness_spec(exp)
        for s in draw(spec, p.system, len(p.reference.switches))[case.first:case.first + case.count]:
            plant = p.plant(s)
            _each_controller(row, p, disturbance=disturbance_of(spec, s), plant=plant, drawn=s,
                             friction=exp.simulate.friction is not None, fields=s.row())
            if spec.oracle:
                row["rows"].append({**s.row(), "controller": "oracle", **bound.oracle(exp, plan, plant, s, spec)})
        row["v_tcp_nominal"] = plan.v_tcp
        row["plan"] = {"ipopt_status": plan.status, "reported_step": plan.reported_step, "v_tcp": plan.v_tcp}
        if exp.simulate.friction is not None:  # the plan open loop on nominal friction clutches
            row["v_tcp_nominal_friction"] = _on_friction(p)[0]

    return guarded(case, body, rows=[])


def friction_speeds(experiment: dict, first: int, count: int) -> list[float | None]:
    """The plan open loop on the friction clutches of samples ``first`` .. ``first + count - 1`` of the study.

    Each sample's plant, commands and capacity as in the study (``open_loop_friction`` rows); the simulator's
    share of a study, which ``make bench`` times for 1000 samples.
    """
    p = planned(experiment)
    exp = p.experiment
    spec = robustness_spec(exp)
    return [_on_friction(p, disturbance=disturbance_of(spec, s), plant=p.plant(s),
                         sample=s)[0]
            for s in draw(spec.with_(samples=first + count), p.system, len(p.reference.switches))[first:]]


OFAT_SIZES = (-2.0, -1.0, -0.5, 0.5, 1.0, 2.0)  # multiples of the table's error size


@dataclass(frozen=True)
class FactorCase(Case):
    """One perturbation alone, at OFAT_SIZES times its size in the table.

    Relative errors at every link or joint alike, a jitter on every switch, an offset on every motor angle;
    the lags, delays and noise only at the non-negative sizes. A negative jitter is clipped to zero (a clutch
    cannot act before its command: ``Disturbance.late``).
    """

    experiment: dict  # ``Experiment.source`` (paths resolved)
    factor: str

    def label(self) -> dict:
        """The perturbation swept."""
        return {"factor": self.factor}

    def failed(self, message: str) -> dict:
        """The row of a case whose worker failed (no rows)."""
        return {**super().failed(message), "rows": []}


def factors(spec: RobustnessSpec) -> list[str]:
    """The perturbations the table sets (non-zero), in the table's order."""
    return [k for k in ("mass", "inertia", "com", "stiffness", "spring_inertia", "x0_offset", "motor_lag",
                        "noise", "delay", "clutch_latency", "clutch_jitter") if getattr(spec, k) > 0]


def solve_factor(case: FactorCase) -> dict:
    """Every controller with one perturbation at each size (the others off); a plain-data row."""

    def body(row: dict) -> None:
        p = planned(case.experiment)
        exp, system = p.experiment, p.system
        size, n_sw = getattr(robustness_spec(exp), case.factor), len(p.reference.switches)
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
                            motor_start=robustness_spec(exp).motor_start,
                            **{k: e for k in ("motor_lag", "noise", "delay", "clutch_latency") if k == case.factor})
            _each_controller(row, p, disturbance=d, plant=p.plant(sample),
                             fields={"factor": case.factor, "error": e})

    return guarded(case, body, rows=[])


def _controllers(lqr: HybridLqr, names: tuple[str, ...] = CONTROLLERS
                 ) -> tuple[tuple[str, HybridLqr | None, Trigger], ...]:
    """(name, gains, trigger) of the named controllers."""
    every: tuple[tuple[str, HybridLqr | None, Trigger], ...] = (
        ("open_loop", None, "time"), ("lqr_time", lqr, "time"), ("lqr_state", lqr, "state"))
    return tuple(c for c in every if c[0] in names)


def robustness(experiment: Experiment | dict, out: Path, *, samples: int | None = None, seed: int | None = None,
               workers: int | None = None, scheduler: str | None = None,
               progress: Callable[[str], None] | None = None, realtime: bool | None = None) -> dict:
    """Run the Monte Carlo study of an experiment with a [robustness] table into ``out/robustness``.

    ``experiment``: a loaded Experiment (or a file's data, parsed here); the cases carry its source.
    ``samples``, ``seed``, ``realtime``: the table's values replaced (the command line's).
    """
    exp = experiment if isinstance(experiment, Experiment) else parse(experiment)
    exp.bsa_system()
    spec = robustness_spec(exp)  # ConfigError without the table
    changes = {k: v for k, v in (("samples", samples), ("seed", seed), ("realtime", realtime)) if v is not None}
    if changes:
        try:
            spec.with_(**changes)
        except ValueError as exc:
            raise ConfigError(str(exc).replace("robustness.", "--")) from None
        exp = parse({**exp.source, "robustness": {**exp.source.get("robustness", {}), **changes}})
        spec = robustness_spec(exp)
    try:
        spec.weights().matrices(exp.bsa_system())
    except ValueError as exc:
        raise ConfigError(str(exc).replace("lqr.q", "robustness.lqr_q")) from None
    mpc = spec.mpc()
    compile_first = "mpc" in spec.controllers and (
        mpc.kkt_compiled and spec.mpc_solver in SQP_SOLVERS or
        mpc.blocks_compiled and spec.mpc_solver == "shooting" and has_compiler())
    if compile_first:
        from bistiff.nlp.compiled import compiler

        compiler()  # CompilerMissing before any case runs
    final = Path(out) / "robustness"
    study = Study("robustness", final, exp.fingerprint(), name=exp.name, workers=workers, scheduler=scheduler,
                  progress=progress)
    data = exp.source
    chunks = [ChunkCase(data, k, min(CHUNK, spec.samples - k)) for k in range(0, spec.samples, CHUNK)]
    cases: list = [*chunks, *(FactorCase(data, f) for f in (factors(spec) if spec.one_factor else []))]
    with study:  # the output folder is ours (a held one refused at once), then the compile, then the cases
        if compile_first:
            from bistiff.robustness.mpc import compile_ahead

            compile_ahead(exp.source, progress)
        ordered = study.solve(cases, solve_case, _label, what=f"{spec.samples} samples in {len(cases)} cases")
        failed = [r for r in ordered if not r.get("success")]
        if failed:
            raise ConfigError(f"robustness: {len(failed)} case(s) failed ({failed[0]['status']}); rerun to retry "
                              "them")
        return _write(final, exp, spec, ordered[:len(chunks)], ordered[len(chunks):], study.seconds)


def solve_case(case: ChunkCase | FactorCase) -> dict:
    """A chunk of Monte Carlo samples or a one-factor sweep (the workers' entry point)."""
    return solve_chunk(case) if isinstance(case, ChunkCase) else solve_factor(case)


def _label(row: dict) -> str:
    return f"samples {row['first']}.." if "first" in row else f"{row['factor']} alone"


def _stats(v: np.ndarray, nominal: float) -> dict:
    if not v.size:  # every sample failed (the friction simulator): nothing to summarise
        return {"v_tcp_nominal": nominal, **dict.fromkeys(("v_tcp_mean", "v_tcp_std", "v_tcp_p5", "v_tcp_p50",
                                                            "v_tcp_p95", "success_rate")), "samples": 0}
    return {"v_tcp_nominal": nominal, "v_tcp_mean": float(v.mean()),
            "v_tcp_std": float(v.std(ddof=1)) if v.size > 1 else 0.0, "v_tcp_p5": float(np.percentile(v, 5)),
            "v_tcp_p50": float(np.percentile(v, 50)), "v_tcp_p95": float(np.percentile(v, 95)),
            "success_rate": float(np.mean(v >= SUCCESS * nominal)), "samples": int(v.size)}


def _on_friction_stats(rows: list[dict], controllers: tuple[str, ...], nominal: float) -> dict:
    """Per controller on friction clutches: the statistics against the plan on nominal friction clutches.

    With ``failed_samples``: where the friction simulator failed (left out of the statistics).
    """
    out = {}
    for c in controllers:
        v = [r["v_tcp"] for r in rows if r["controller"] == f"{c}_friction"]
        out[c] = {**_stats(np.array([x for x in v if x is not None]), nominal),
                  "failed_samples": sum(x is None for x in v)}
    return out


def _versus_oracle(rows: list[dict], nominal: float) -> dict:
    """The re-planned speeds' statistics, and each controller's speed as a fraction of its sample's oracle.

    ``motor_lag_modelled``: whether the re-plans had the motor lag as a state (``bound.oracle``).

    ``versus`` per controller: ``ratio_p5``, ``ratio_p50``, ``ratio_mean`` of v / v_oracle, and
    ``success_rate`` (v >= 95 % of the oracle's speed on the same sample).
    """
    best = {r["sample"]: r["v_tcp"] for r in rows if r["controller"] == "oracle" and r["v_tcp"] is not None}
    out: dict[str, Any] = {**_stats(np.array(list(best.values())), nominal),
                           "failed_samples": sum(r["v_tcp"] is None for r in rows if r["controller"] == "oracle"),
                           "motor_lag_modelled": any(r.get("lag_modelled", False) for r in rows
                                                     if r["controller"] == "oracle"),
                           "versus": {}}
    out["versus"] = _ratios(rows, best, "")
    return out


def _ratios(rows: list[dict], best: dict, suffix: str) -> dict:
    """Per controller (rows ``<name><suffix>``): v / its sample's bound.

    ``ratio_p5``, ``ratio_p50``, ``ratio_mean`` and ``success_rate`` (v >= 95 % of it); a failed simulation
    (v None) counts as 0.
    """
    out = {}
    for c in CONTROLLERS:
        ratio = np.array([(r["v_tcp"] or 0.0) / best[r["sample"]] for r in rows
                          if r["controller"] == c + suffix and r["sample"] in best])
        if ratio.size:
            out[c] = {"ratio_p5": float(np.percentile(ratio, 5)), "ratio_p50": float(np.median(ratio)),
                      "ratio_mean": float(ratio.mean()), "success_rate": float(np.mean(ratio >= SUCCESS))}
    return out


def _write(final: Path, exp, spec: RobustnessSpec, chunks: list[dict], sweeps: list[dict], wall: float) -> dict:
    from bistiff.plotting.robustness import fig_histograms, fig_one_factor

    nominal = chunks[0]["v_tcp_nominal"]
    rows = [r for c in chunks for r in c["rows"]]
    speeds = {c: np.array([r["v_tcp"] for r in rows if r["controller"] == c and r["v_tcp"] is not None])
              for c in spec.controllers}
    steps = mpc_summary(chunks)
    summary = {"name": exp.name, "spec": {k: getattr(spec, k) for k in spec.__dataclass_fields__},
               "switch_lead_s": spec.lead(),  # the time-triggered controllers' (``switch_lead``, resolved)
               # what the plan was made for ([actuator]); ``spec`` has the plant's (by default the same)
               "planned_for": {"motor_lag": exp.motor_lag, "clutch_latency": exp.clutch_latency},
               **{c: {**_stats(v, nominal), **steps.get(c, {})} for c, v in speeds.items()},
               "one_factor": [r for c in sweeps for r in c["rows"]],
               **({"friction": _on_friction_stats(rows, spec.controllers, chunks[0]["v_tcp_nominal_friction"])}
                  if "v_tcp_nominal_friction" in chunks[0] else {}),
               **({"oracle": _versus_oracle(rows, nominal)} if spec.oracle else {}),
               "plan": chunks[0]["plan"],  # the nominal plan: Ipopt's status and the solve step it reports
               "success_threshold": SUCCESS,
               "case_seconds": sum(c.get("wall_seconds", 0.0) for c in [*chunks, *sweeps]),
               "provenance": provenance(wall)}
    if "mpc" in summary and spec.mpc_solver == "shooting":  # the blocks: compiled, or interpreted (no compiler)
        summary["mpc"]["compiled"] = spec.mpc().blocks_compiled and has_compiler()
    if "friction" in summary:
        if "mpc_friction" in steps:
            summary["friction"]["mpc"].update(steps["mpc_friction"])
        if spec.oracle:  # each controller on friction clutches against its sample's bound (ideal clutches)
            best = {r["sample"]: r["v_tcp"] for r in rows if r["controller"] == "oracle" and r["v_tcp"] is not None}
            summary["friction"]["versus"] = _ratios(rows, best, "_friction")
    write_csv(final / "samples.csv", rows)
    oracle = np.array([r["v_tcp"] for r in rows if r["controller"] == "oracle" and r["v_tcp"] is not None])
    save_figure(fig_histograms({**speeds, **({"oracle": oracle} if oracle.size else {})}, nominal),
                final / "fig_speed_histograms")
    if "friction" in summary:
        on_friction = {c: np.array([r["v_tcp"] for r in rows if r["controller"] == f"{c}_friction"
                                    and r["v_tcp"] is not None]) for c in spec.controllers}
        save_figure(fig_histograms({c: v for c, v in on_friction.items() if v.size},
                                   chunks[0]["v_tcp_nominal_friction"], suffix=" (friction clutches)"),
                    final / "fig_speed_histograms_friction")
    if summary["one_factor"]:
        save_figure(fig_one_factor(summary["one_factor"], nominal), final / "fig_one_factor")
    write_json(final / "summary.json", summary)
    return summary
