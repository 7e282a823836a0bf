"""`bistiff reproduce`: the paper's experiments, one command, with progress on stderr.

`reproduce all` runs Simulation 2 and the design study (``bistiff design`` on the shipped ``design``
experiment, in its own processes) beside Simulations 1 and 3 (the runs share nothing but the output folder;
Simulation 3 reads Simulation 1's), then writes the report.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import bistiff.budget as budget
from bistiff.engine import workers
from bistiff.engine.io import check_replaceable, output_lock, write_json
from bistiff.paper.describe import describe_paper_model

__all__ = ["reproduce"]


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run_sim1(out: Path, quick: bool) -> Path:
    from bistiff.paper import sim1

    cfg = sim1.Sim1Config.quick() if quick else sim1.Sim1Config()
    return sim1.write(sim1.run(cfg, progress=_progress), out)


def run_sim2(out: Path, quick: bool, workers: int = 2) -> Path:
    from bistiff.paper import sim2

    cfg = sim2.Sim2Config.quick() if quick else sim2.Sim2Config()
    t0 = time.perf_counter()
    cases = sim2.run(cfg, progress=_progress, workers=workers)  # its two sweeps in two processes, when alone
    return sim2.write(cases, cfg, out, time.perf_counter() - t0)


def run_sim3(out: Path, quick: bool) -> Path:
    from bistiff.paper import sim3

    cfg = sim3.Sim3Config.quick() if quick else sim3.Sim3Config()
    return sim3.write(sim3.run(cfg, sim1_dir=out / "sim1", progress=_progress), out)


def run_design(out: Path, quick: bool) -> Path:
    from bistiff.design import run as design_run
    from bistiff.experiments.config import shipped

    data = shipped("design").source
    design_run.design(design_run.quick(data) if quick else data, out, progress=_progress)
    return out / "design"


def second_opinions(folder: Path) -> dict:
    """MuJoCo's replays of a simulation folder's plans (``mujoco_<plan>/``), recorded in its summary.json."""
    import json

    from bistiff.engine.second_opinion import KEPT
    from bistiff.experiments.plans import replay_folder

    found = replay_folder(folder, progress=_progress)
    path = folder / "summary.json"
    summary = json.loads(path.read_text())
    summary["mujoco"] = {s["plan"]: {k: s[k] for k in KEPT} for s in found}
    write_json(path, summary)
    return summary["mujoco"]


def reproduce(what: str, out: Path, *, quick: bool = False, mujoco: bool = True) -> dict[str, list[Path]]:
    """Run the paper's simulations and the design study (``what``: all, sim1, sim2, sim3, design) into ``out``.

    With ``mujoco``, every plan of Simulations 1 and 3 and the design optimum is also replayed in MuJoCo
    (``second_opinions``). Returns the paths written: ``summaries`` (per simulation or study, its
    ``summary.json``), ``report`` (``report.md``, ``report.html``) and ``reproduce`` (``reproduce.json``).
    ``out`` is held against other runs throughout.
    """
    with output_lock(Path(out), replaceable=False):
        return _reproduce(what, Path(out), quick, mujoco)


def _reproduce(what: str, out: Path, quick: bool, mujoco: bool = True) -> dict[str, list[Path]]:
    for name in ("sim1", "sim2", "sim3", "design") if what == "all" else (what,):  # before any work
        check_replaceable(out / name)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if what == "all":
        ex = workers.pool(2)
        try:  # the workers get what is left of the budget, and die with this process
            job2 = ex.submit(workers.run_with_budget, budget.remaining(), run_sim2, out, quick, 1)
            # the design study (its own processes) from the start too: after Simulation 2 a core would idle
            # while Simulations 1 and 3 run here (395 s with the design study after them, docs/benchmarks.md)
            job_design = ex.submit(workers.run_with_budget, budget.remaining(), run_design, out, quick)
            _progress(f"sim1: wrote {run_sim1(out, quick)}")
            _progress(f"sim3: wrote {run_sim3(out, quick)}")
            _progress(f"sim2: wrote {job2.result()}")
            _progress(f"design: wrote {job_design.result()}")
        except BaseException:
            workers.stop(ex)
            raise
        ex.shutdown()
    else:
        path = {"sim1": run_sim1, "sim2": run_sim2, "sim3": run_sim3, "design": run_design}[what](out, quick)
        _progress(f"{what}: wrote {path}")
    t_mj = time.perf_counter()
    if mujoco:
        for name in ("sim1", "sim3", "design") if what == "all" else (what,) if what != "sim2" else ():
            second_opinions(out / name)
    t_mj = time.perf_counter() - t_mj
    write_json(out / "model.json", describe_paper_model())
    from bistiff.engine.provenance import provenance
    from bistiff.paper.report import write_report

    wall = time.perf_counter() - t0
    md, html = write_report(out, wall if what == "all" else None)  # from every summary in ``out``
    _progress(f"report: wrote {md} and {html}")
    # the whole reproduction's wall time, for the README (tools/docs/numbers.py)
    write_json(out / "reproduce.json", {"what": what, "quick": quick, "wall_seconds": wall, "mujoco": mujoco,
                                        "mujoco_seconds": t_mj, "provenance": provenance(wall)})
    _progress(f"reproduce {what}: done in {wall:.1f} s")
    names = ("sim1", "sim2", "sim3", "design") if what == "all" else (what,)
    return {"summaries": [out / n / "summary.json" for n in names], "report": [md, html],
            "reproduce": [out / "reproduce.json"]}
