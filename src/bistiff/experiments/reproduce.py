"""`bistiff reproduce`: the paper's experiments, one command, with progress on stderr."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from bistiff.experiments.describe import describe_paper_model
from bistiff.experiments.io import write_json

__all__ = ["reproduce"]


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def reproduce(what: str, out: Path, *, quick: bool = False) -> int:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    write_json(out / "model.json", describe_paper_model())
    if what in ("all", "sim1"):
        from bistiff.experiments import sim1

        cfg = sim1.Sim1Config.quick() if quick else sim1.Sim1Config()
        path = sim1.write(sim1.run(cfg, progress=_progress), out)
        _progress(f"sim1: wrote {path}")
    if what in ("all", "sim2"):
        from bistiff.experiments import sim2

        cfg2 = sim2.Sim2Config.quick() if quick else sim2.Sim2Config()
        t2 = time.perf_counter()
        cases = sim2.run(cfg2, progress=_progress)
        path = sim2.write(cases, cfg2, out, time.perf_counter() - t2)
        _progress(f"sim2: wrote {path}")
    if what in ("all", "sim3"):
        from bistiff.experiments import sim3

        cfg3 = sim3.Sim3Config.quick() if quick else sim3.Sim3Config()
        path = sim3.write(sim3.run(cfg3, sim1_dir=out / "sim1", progress=_progress), out)
        _progress(f"sim3: wrote {path}")
    if what == "all":
        from bistiff.experiments.report import write_report

        md, html = write_report(out, time.perf_counter() - t0)
        _progress(f"report: wrote {md} and {html}")
    _progress(f"reproduce {what}: done in {time.perf_counter() - t0:.1f} s")
    return 0
