"""`make bench`: timings of the simulator (and, where available, the optimiser). Writes bench.json, prints a table.

Medians over repeats after a warm-up run (the first call builds the functions). Never used as a test.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

import bistiff as b
from bistiff.hybrid.friction import FrictionModel
from bistiff.simulate import Controls, Schedule, simulate
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.friction import simulate_friction


def timed(fn, repeats: int) -> dict:
    fn()  # warm-up: builds and caches the numeric functions
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return {"median_s": statistics.median(ts), "min_s": min(ts), "repeats": repeats}


def simulator_benchmarks(repeats: int) -> dict:
    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    fm = FrictionModel(bsa)
    n = 60
    grid = np.linspace(0, 0.2, n + 1)
    # Simulation 1's optimal controls are bang-bang (motors at +2 rad/s, motor 1 at 0 after the switch):
    # the simulators integrate across the intervals where the input does not change
    bang = np.tile([2.0, 2.0], (n, 1))
    bang[int(0.157 / 0.2 * n):, 0] = 0.0
    # a harder case: a different random input on each of the 60 intervals (60 restarts)
    rand = np.random.default_rng(0).uniform(-2, 2, size=(n, 2))
    sched = Schedule.of((0.0, "SEA-DEC"), (0.157, "DEC-SEA"))
    cmd = ClutchCommands.from_schedule(sched, b.ClutchParams(), advance=0.01)
    out = {}
    for label, U in (("sim1_controls", bang), ("random_controls", rand)):
        c = Controls(grid, U)
        out[f"sim_ideal_0.2s_{label}"] = timed(lambda c=c: simulate(bsa, np.zeros(10), c, sched), repeats)
        out[f"sim_friction_0.2s_{label}"] = timed(lambda c=c: simulate_friction(fm, np.zeros(10), c, cmd), repeats)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="runs/bench")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    results = {"simulator": simulator_benchmarks(args.repeats)}
    try:
        from benchmarks.ocp_bench import ocp_benchmarks  # noqa: PLC0415
    except ImportError:
        ocp_benchmarks = None
    if ocp_benchmarks is not None:
        results["ocp"] = ocp_benchmarks(args.repeats)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(results, indent=2))
    head = f"{'benchmark':40s} {'median':>12s} {'repeats':>8s}"
    print(head + f" {'status':>28s} {'iter':>6s} {'v_tcp':>8s} {'x ours':>7s}")
    for group in results.values():
        for name, r in group.items():
            if "median_s" in r:
                extra = ""
                if "status" in r:
                    ratio = f"{r['ratio_to_ours']:.1f}" if "ratio_to_ours" in r else ""
                    extra = f" {r['status']:>28s} {r['iterations']:6d} {r['v_tcp']:8.4f} {ratio:>7s}"
                print(f"{name:40s} {r['median_s'] * 1e3:10.1f} ms {r['repeats']:8d}{extra}")
    print(f"wrote {out / 'bench.json'}")


if __name__ == "__main__":
    main()
