"""`bistiff discover`: enumerate mode sequences, solve them in parallel, resumably; rank and plot.

Local processes by default (all cores, a progress line); a Dask distributed cluster when a scheduler
address is given (``bistiff.engine.cases``). Each case's result is stored as DIR/cases/<key>.json,
the key a hash of its inputs: a rerun computes only what is missing, and a crashed worker loses only its
own case.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from bistiff.discover.enumerate import CaseSpec, distinct_optima, sequences, solve_case
from bistiff.engine.cases import key_of
from bistiff.engine.io import write_json
from bistiff.engine.study import Study
from bistiff.errors import ConfigError
from bistiff.experiments.config import Experiment, parse
from bistiff.files import atomic
from bistiff.params import ActuatorKind

__all__ = ["discover"]

PAPER_SEQUENCE = ("SEA-DEC", "DEC-SEA")


def _check_sizes(exp, max_length: int, intervals: int) -> None:
    """Refuse, before any work, a grid no case can be built on."""
    from bistiff.ocp.problem import MAX_INTERVALS
    from bistiff.ocp.transcription import MAX_NLP_VARIABLES, estimated_variables

    if isinstance(intervals, bool) or not isinstance(intervals, int) or not 1 <= intervals <= MAX_INTERVALS:
        raise ConfigError(f"--intervals = {intervals}: must be an integer in 1..{MAX_INTERVALS}")
    n_vars = estimated_variables(exp.bsa_system(), (intervals,) * max_length, exp.method.degree)
    if n_vars > MAX_NLP_VARIABLES:
        raise ConfigError(f"--intervals = {intervals}: the longest sequences' NLP would have {n_vars:.3g} "
                          f"variables; bistiff builds at most {MAX_NLP_VARIABLES:.0e}: use fewer intervals or a "
                          "shorter --max-length")


def _fingerprint(exp: Experiment) -> str:
    """What makes two discoveries the same: everything but the mode sequence the file proposes."""
    source = {k: v for k, v in exp.source.items() if k != "problem"}
    source["problem"] = {k: v for k, v in exp.source.get("problem", {}).items() if k != "modes"}
    return key_of(source, 16)


def discover(experiment: Experiment | dict, out: Path, *, max_length: int, intervals_per_stage: int = 15,
             scheduler: str | None = None, workers: int | None = None, contact_implicit: bool = False,
             contact_intervals: int = 40, progress: Callable[[str], None] | None = None) -> dict:
    """Enumerate, solve (what is not on disk yet), rank; write the table, trajectories and a figure.

    ``experiment``: a loaded Experiment (or a file's data, parsed here); its cases carry its source, with
    paths resolved, so that workers in any folder read the same files.
    """
    exp = experiment if isinstance(experiment, Experiment) else parse(experiment)
    if exp.kind is not ActuatorKind.BSA:
        raise ConfigError(f"actuator.kind = {exp.kind!r}: mode-sequence discovery needs clutches (bsa)")
    if not 1 <= max_length <= 6:
        raise ConfigError(f"--max-length = {max_length}: must be in 1..6")
    _check_sizes(exp, max_length, intervals_per_stage)
    out = Path(out)
    study = Study("discover", out, _fingerprint(exp), name=exp.name, workers=workers, scheduler=scheduler,
                  progress=progress)
    specs = [CaseSpec(experiment=exp.source, sequence=s, intervals_per_stage=intervals_per_stage)
             for s in sequences(exp.chain.n, max_length)]
    with study:
        rows = study.solve(specs, solve_case, lambda row: " -> ".join(row["sequence"]),
                           what=f"{len(specs)} sequences up to length {max_length}")
        ranked = sorted(rows, key=lambda r: (not r.get("success"), r.get("objective", float("inf"))))
        optima = distinct_optima(ranked)
        enum_seconds = study.seconds
        ci = _contact_implicit(exp, contact_intervals, intervals_per_stage, progress) if contact_implicit else None
        summary = _write_outputs(out, exp, ranked, optima, ci)
        summary["enumeration_wall_seconds"] = enum_seconds
        summary["contact_implicit"] = ci
        write_json(out / "summary.json", summary)
    return summary


def _contact_implicit(exp: Experiment, intervals: int, polish_intervals: int,
                      progress: Callable[[str], None] | None) -> dict:
    """The contact-implicit formulation's sequence, homotopy and polished solve, as plain data."""
    from bistiff.homotopy.contact_implicit import contact_implicit as run_ci

    if progress:
        progress(f"discover: contact-implicit formulation, {intervals} intervals ...")
    from bistiff.ocp.tighten import replay_peaks

    system = exp.bsa_system()
    from bistiff.experiments.start import default_start, start_state

    start = exp.start or default_start(system, exp.q0)  # the experiment's start, task and joint bounds
    x0 = start_state(system, exp.q0, start, None) if exp.q0 is not None or exp.start is not None else None
    r = run_ci(system, exp.t_f, intervals=intervals, options=exp.ipopt, polish_intervals=polish_intervals, x0=x0,
               objective=exp.objective, state_bounds=exp.state_bounds)
    return {"sequence": list(r.sequence), "durations": list(r.durations), "relaxed_v_tcp": r.relaxed_v_tcp,
            "homotopy": list(r.history), "seconds": r.seconds,
            "polished": None if r.polished is None else {
                "status": r.polished.status, "v_tcp": r.polished.v_tcp, "durations": list(r.polished.durations),
                "mode_sequence": [str(m) for m in r.polished.mode_sequence],
                # what the ideal clutches are asked to hold, on the polished plan's replay
                "replay_peaks": replay_peaks(system, r.polished.replay(system))}}


def _write_outputs(out: Path, exp, ranked: list[dict], optima: list[dict], ci: dict | None = None) -> dict:
    import csv

    from bistiff.engine.provenance import provenance
    from bistiff.experiments.runner import plant_timing

    cols = ["rank", "sequence", "effective_sequence", "status", "v_tcp", "objective", "effort", "durations",
            "iterations", "solve_seconds", "max_clutch_torque"]
    with atomic(out / "ranking.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for i, r in enumerate(ranked, 1):
            w.writerow([i, " ".join(r["sequence"]), " ".join(r.get("effective_sequence", [])), r["status"],
                        r.get("v_tcp"), r.get("objective"), r.get("effort"),
                        " ".join(f"{d:.5f}" for d in r.get("durations", [])), r.get("iterations"),
                        r.get("solve_seconds"), r.get("max_clutch_torque")])
    paper = next((r for r in ranked if tuple(r["sequence"]) == PAPER_SEQUENCE), None)
    lines = ranking_markdown(exp.name, ranked, optima, paper, ci, 2 * exp.problem().min_duration)
    with atomic(out / "ranking.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    peaks = _trajectories_and_figure(out, exp, ranked, optima, paper)
    best_row = None if not optima else {**optima[0], **_replayed(optima[0].get("replay_peaks")
                                                                 or peaks.get(tuple(optima[0]["sequence"])))}
    return {"n_sequences": len(ranked), "n_solved": sum(1 for r in ranked if r.get("success")),
            "n_distinct_optima": len(optima), "best": best_row,
            "paper_sequence": None if paper is None else {
                **{k: paper.get(k) for k in ("v_tcp", "status", "durations", "max_clutch_torque")},
                **_replayed(paper.get("replay_peaks") or peaks.get(PAPER_SEQUENCE))},
            "optima": [{k: v for k, v in g.items() if k != "members"} for g in optima],
            "experiment": exp.source,
            "problem": {"t_f": exp.t_f, "objective": exp.source.get("problem", {}).get("objective"),
                        "limits": None if exp.limits is None else
                        {k: getattr(exp.limits, k) for k in exp.limits.kinds}},
            **plant_timing(exp, None), "provenance": provenance()}


def ranking_markdown(name: str, ranked: list[dict], optima: list[dict], paper: dict | None, ci: dict | None,
                     collapse: float) -> list[str]:
    """ranking.md: one row per effective sequence (its best local optimum; every solve is in ranking.csv).

    An effective sequence is the enumerated one without its stages shorter than ``collapse`` (repeats
    merged); its durations are those of the stages kept.
    """
    top = best_per_sequence(optima)
    lines = [f"# Mode-sequence discovery: {name}", "",
             f"{len(ranked)} sequences, {sum(1 for r in ranked if r.get('success'))} solved: {len(top)} effective "
             f"sequences (stages shorter than {1e3 * collapse:g} ms removed), {len(optima)} distinct local optima "
             "(every solve is in ranking.csv).", ""]
    if paper is not None and paper.get("success") and optima:
        best = optima[0]
        verdict = "is" if tuple(best["effective_sequence"]) == PAPER_SEQUENCE else "is not"
        lines += [f"The paper's sequence SEA-DEC, DEC-SEA reaches {paper['v_tcp']:.4f} m/s; the best optimum "
                  f"found is {' -> '.join(best['effective_sequence'])} with {best['v_tcp']:.4f} m/s: the paper's "
                  f"sequence {verdict} the best among those tried.", ""]
    if ci is not None and ci["polished"] is not None:
        lines += [f"Contact-implicit formulation ({ci['seconds']:.0f} s): sequence {' -> '.join(ci['sequence'])}, "
                  f"relaxed {ci['relaxed_v_tcp']:.4f} m/s, polished as a fixed sequence "
                  f"{ci['polished']['v_tcp']:.4f} m/s (Ipopt {ci['polished']['status']}).", ""]
    lines += ["| rank | effective sequence | v_TCP [m/s] | objective | its local optima | reached by | durations of "
              "its stages [s] |", "|---|---|---|---|---|---|---|"]
    for i, g in enumerate(top[:20], 1):
        same = [h for h in optima if h["effective_sequence"] == g["effective_sequence"]]
        kept = _kept_durations(g["sequence"], g["durations"], collapse)
        lines.append(f"| {i} | {' → '.join(g['effective_sequence'])} | {g['v_tcp']:.4f} | {g['objective']:.5g} | "
                     f"{len(same)} | {sum(h['count'] for h in same)} | {', '.join(f'{d:.4f}' for d in kept)} |")
    failed = [r for r in ranked if not r.get("success")]
    if failed:
        lines += ["", f"{len(failed)} sequences did not converge:", ""]
        lines += [f"- {' '.join(r['sequence'])}: {r['status']}" for r in failed[:30]]
    return lines


def _kept_durations(seq, durations, collapse: float) -> list[float]:
    """The durations of the stages ``effective_sequence`` keeps (repeats merged: their durations summed)."""
    out: list[float] = []
    last = None
    for m, d in zip(seq, durations, strict=True):
        if d < collapse:
            continue
        if out and m == last:
            out[-1] += d
        else:
            out.append(d)
            last = m
    return out or [max(durations)]


def _replayed(peaks: dict[str, list[float]] | None) -> dict:
    """The replay's peaks of a sequence (dense: what the robot would see) and its largest clutch torque."""
    if peaks is None:
        return {}
    clutch = [max(peaks[k]) for k in ("brake_torque", "coupling_torque") if k in peaks]
    return {"replay_peaks": peaks, "replay_max_clutch_torque": max(clutch) if clutch else None}


def best_per_sequence(optima: list[dict]) -> list[dict]:
    """The fastest optimum of each effective sequence, in the given (ranked) order: one bar per label.

    Several local optima of one sequence are distinct optima, but plotted alike they repeated its label.
    """
    top: list[dict] = []
    for g in optima:
        if all(tuple(h["effective_sequence"]) != tuple(g["effective_sequence"]) for h in top):
            top.append(g)
    return top


def _trajectories_and_figure(out: Path, exp, ranked, optima, paper) -> dict[tuple, dict[str, list[float]]]:
    """Replay, write and plot the best sequences (and the paper's); per sequence the replay's peaks."""
    import numpy as np

    from bistiff.engine.io import save_figure
    from bistiff.engine.plans import PlanEntry, write_plans
    from bistiff.experiments.runner import plan_controls
    from bistiff.ocp.tighten import replay_peaks
    from bistiff.plotting.discover import fig_sequences
    from bistiff.simulate.ideal import simulate
    from bistiff.simulate.inputs import controls_of_rows

    system = exp.system()
    picks = []
    for g in optima[:3]:
        picks.append(next(r for r in ranked if r["sequence"] == g["sequence"]))
    if paper is not None and paper.get("success") and paper not in picks:
        picks.append(paper)
    traj_dir = out / "trajectories"
    traj_dir.mkdir(exist_ok=True)
    animations: list = []
    peaks = {}
    replays = []
    for r in picks:
        tr = simulate(system, np.array(r["x0"]), *controls_of_rows(r["controls"]), samples_per_interval=6)
        name = "-".join(m.replace("-", "") for m in r["sequence"])
        tr.to_csv(traj_dir / f"{name}.csv")
        issued = plan_controls(exp, traj_dir / f"{name}_controls.csv", r["controls"])  # the commands as issued
        if r is picks[0]:  # the best sequence, as `bistiff mujoco` replays it
            csv_name = f"trajectories/{name}_controls.csv"
            write_plans(out, [PlanEntry.of("best", experiment=exp.source, controls_csv=csv_name, x0=r["x0"],
                                           schedule=issued, v_tcp_bistiff=tr.final("v_tcp"))])
        peaks[tuple(r["sequence"])] = replay_peaks(system, tr)
        animations.append((f"{name}_animation", f"{name}.csv", system.chain_params, " → ".join(r["sequence"])))
        replays.append((" → ".join(r["sequence"]) + (" (paper)" if r is paper else ""), tr))
    from bistiff.engine.motion import write_animations

    write_animations(traj_dir, animations)  # the best sequences' motions (and the paper's)
    save_figure(fig_sequences(replays, best_per_sequence(optima)[:10], PAPER_SEQUENCE, exp.t_f),
                out / "fig_sequences")
    return peaks
