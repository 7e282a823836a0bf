"""docs/identify.md's measurements: the shipped example identified, the goal's timing, the intervals' coverage.

    .venv/bin/python -m benchmarks.studies.identify --out build/identify [--seeds 20] [--write-example 0]

- ``example``: ``bistiff identify examples/identify/identify.toml`` (three recordings of a robot that is not the
  paper's: masses +5 / -3 %, stiffnesses -8 / +6 %, a 6 ms motor lag and a 3.4 ms clutch latency, 1 kHz,
  0.1 mrad of noise; two fitted, one held out): the estimates against the truth (``examples/identify/truth.json``);
- ``timing``: ten free parameters (masses, inertias, centres of mass, stiffnesses, the lag) from three 4 s
  recordings at 1 kHz with a torque sensor per spring (without one the scale is not identified);
- ``coverage`` (``--seeds N``, 0: none): N noise seeds of one recording, how often the 95 % intervals of the
  masses and stiffnesses hold the truth.

``--write-example 1`` writes the example's recordings and truth again (they are committed).
writes ``identify.json`` with the provenance, for ``tools/docs/numbers.py`` (``identify.*``).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "identify"
MASS, STIFFNESS = (1.05, 0.97), (0.92, 1.06)  # the example robot's factors on the paper's values
LAG, LATENCY = 0.006, 0.0034  # s
NOISE = 1e-4


def _truth_robot():
    from bistiff.identify.synthetic import robot

    return robot(mass=MASS, stiffness=STIFFNESS)


def truth_values() -> dict[str, float]:
    """The example robot's parameters, by the identification's names."""
    r = _truth_robot()
    out = {f"mass{i + 1}": lk.mass for i, lk in enumerate(r.chain_params.links)}
    out.update({f"stiffness{i + 1}": k for i, k in enumerate(r.params.stiffness)})
    return {**out, "motor_lag": LAG, "clutch_latency": LATENCY}


def write_example_files() -> None:
    """The example's three recordings (2 s each) and its truth."""
    from bistiff.identify.synthetic import record, write_csv

    for s in range(3):
        rec = record(_truth_robot(), seed=s, duration=2.0, noise=NOISE, lag=LAG, latency=LATENCY)
        write_csv(rec, EXAMPLE / f"rec{s}.csv")
    (EXAMPLE / "truth.json").write_text(json.dumps(truth_values(), indent=2) + "\n")


def example() -> dict:
    from bistiff.experiments.config import load
    from bistiff.identify.run import identify

    with tempfile.TemporaryDirectory() as tmp:
        s = identify(load(EXAMPLE / "identify.toml"), Path(tmp) / "out", progress=lambda m: print(m, file=sys.stderr))
    truth = json.loads((EXAMPLE / "truth.json").read_text())
    return {"summary": {k: s[k] for k in ("status", "iterations", "estimates", "std", "ci95", "validation",
                                          "seconds", "noise")}, "truth": truth}


def timing(compiled: bool = False) -> dict:
    """Ten free parameters from three 4 s recordings at 1 kHz (the goal: under 30 s); ``compiled``: the interval
    maps as machine code (their compile, once per machine, before the clock starts)."""
    from bistiff.identify.fit import fit
    from bistiff.identify.model import ParameterSet
    from bistiff.identify.synthetic import record, robot

    truth = _truth_robot()
    channels = ("q1", "q2", "theta1", "theta2", "tau_spring1", "tau_spring2")
    recs = [record(truth, seed=10 + s, duration=4.0, noise=NOISE, lag=LAG, latency=LATENCY, channels=channels)
            for s in range(3)]
    free = [f"{f}{i}" for f in ("mass", "inertia", "com", "stiffness") for i in (1, 2)] + ["motor_lag",
                                                                                          "clutch_latency"]
    ps = ParameterSet(robot(), free, {}, compiled=compiled)
    for mode in {m for r in recs for m in r.modes}:  # built (and compiled) before the clock starts
        ps.maps.step(mode)
    for before, after in {(a, b) for r in recs for _, a, b in r.switches()}:
        ps.maps.switch(before, after)
    bounds = {q.name: ((0.2 * q.nominal, 5 * q.nominal) if q.relative else (5e-4 if q.family == "motor_lag" else 0.0,
                                                                             0.05)) for q in ps.free}
    t0 = time.perf_counter()
    f = fit(ps, recs, sigma={"q": NOISE, "theta": NOISE, "tau_spring": NOISE * 100}, bounds=bounds)
    out = {"free": len(free), "samples": sum(r.samples for r in recs), "status": f.status,
           "iterations": f.iterations, "seconds": time.perf_counter() - t0, "compiled": ps.maps.compiled}
    print(f"timing: {out}", file=sys.stderr)
    return out


def coverage(seeds: int) -> dict:
    from bistiff.identify.fit import fit
    from bistiff.identify.model import ParameterSet
    from bistiff.identify.synthetic import record, robot

    truth, want = _truth_robot(), truth_values()
    names = ["mass1", "mass2", "stiffness1", "stiffness2"]
    hits, total, worst = 0, 0, 0.0
    for s in range(seeds):
        ps = ParameterSet(robot(), names, {})
        f = fit(ps, [record(truth, seed=1000 + s, duration=1.0, noise=NOISE)], sigma={"q": NOISE, "theta": NOISE},
                bounds={q.name: (0.2 * q.nominal, 5 * q.nominal) for q in ps.free})
        values = ps.values(f.p)
        for i, nm in enumerate(names):
            sd = float(np.sqrt(f.covariance[i, i])) * ps.by_name[nm].nominal
            hits += int(abs(values[nm] - want[nm]) <= 1.96 * sd)
            total += 1
            worst = max(worst, abs(values[nm] / want[nm] - 1))
    out = {"seeds": seeds, "intervals": total, "covered": hits, "rate": hits / total if total else None,
           "worst_relative_error": float(worst)}
    print(f"coverage: {out}", file=sys.stderr)
    return out


def table(d: dict) -> str:
    """The example's estimates against the truth."""
    s, truth = d["example"]["summary"], d["example"]["truth"]
    lines = ["| parameter | truth | identified | std | 95 % interval | holds the truth |", "|---|---|---|---|---|---|"]
    for name, v in s["estimates"].items():
        values = v if isinstance(v, list) else [v]
        stds = s["std"][name] if isinstance(v, list) else [s["std"][name]]
        cis = s["ci95"][name] if isinstance(v, list) else [s["ci95"][name]]
        for i, (x, e, ci) in enumerate(zip(values, stds, cis, strict=True)):
            key = f"{name}{i + 1}" if isinstance(v, list) else name
            unit = " ms" if name in ("motor_lag", "clutch_latency") else ""
            k = 1e3 if unit else 1.0
            holds = "yes" if ci[0] <= truth[key] <= ci[1] else "no"
            lines.append(f"| {key} | {truth[key] * k:.4g}{unit} | {x * k:.5g}{unit} | {e * k:.2g}{unit} | "
                         f"[{ci[0] * k:.5g}, {ci[1] * k:.5g}]{unit} | {holds} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """The study from the command line."""
    from benchmarks.studies import measured

    def compute(seeds: int, write_example: int) -> dict:
        if write_example:
            write_example_files()
        out = {"example": example(), "timing": timing(), "timing_compiled": timing(compiled=True)}
        if seeds:
            out["coverage"] = coverage(seeds)
        return out

    return measured.main(__doc__, "build/identify", "identify.json", compute,
                         options={"seeds": 20, "write_example": 0}, argv=argv)



if __name__ == "__main__":
    sys.exit(main())
