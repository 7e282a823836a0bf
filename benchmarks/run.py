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
from bistiff.actuators.friction import FrictionModel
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
    cmd_schedule = Schedule.of((0.0, "SEA-DEC"), (0.147, "DEC-SEA"))  # the commanded modes (10 ms early)
    out = {}
    for label, U in (("sim1_controls", bang), ("random_controls", rand)):
        c = Controls(grid, U)
        out[f"sim_ideal_0.2s_{label}"] = timed(lambda c=c: simulate(bsa, np.zeros(10), c, sched), repeats)
        out[f"sim_friction_0.2s_{label}"] = timed(lambda c=c: simulate_friction(fm, np.zeros(10), c, cmd), repeats)
    # the same motions in MuJoCo at its default settings (the second opinion, docs/mujoco.md)
    from bistiff.mujoco import MjcfOptions, replay

    for label, U in (("sim1_controls", bang), ("random_controls", rand)):
        c = Controls(grid, U)
        out[f"mujoco_ideal_0.2s_{label}"] = timed(lambda c=c: replay(bsa, np.zeros(10), c, sched), repeats)
        out[f"mujoco_friction_0.2s_{label}"] = timed(
            lambda c=c: replay(bsa, np.zeros(10), c, cmd_schedule, MjcfOptions(clutch="friction"), commands=cmd),
            repeats)
    return out


def job_benchmarks(work: Path) -> dict:
    """Whole jobs, once each (wall seconds): Simulation 2's sweep (18 solves), discover L = 4 (160 sequences,
    12 intervals per stage, local processes), ``bistiff reproduce`` and ``bistiff design design`` as a user runs
    them (subprocesses), the Panda throw and 1000 friction samples of the robustness study."""
    import subprocess
    import sys
    import tomllib

    from bistiff.discover import discover
    from bistiff.experiments.config import shipped_files
    from bistiff.paper import sim2

    out = {}
    t = time.perf_counter()
    sim2.run(sim2.Sim2Config(), progress=lambda _m: None)
    out["sim2_sweep_s"] = time.perf_counter() - t
    print(f"  jobs: Simulation 2 sweep {out['sim2_sweep_s']:.1f} s", flush=True)
    t = time.perf_counter()
    data = tomllib.loads(shipped_files()["sim1"].read_text())
    s = discover(data, work / "discover-L4", max_length=4, intervals_per_stage=12, progress=lambda _m: None)
    out["discover_L4_s"] = time.perf_counter() - t
    out["discover_L4_sequences"] = s["n_sequences"]
    print(f"  jobs: discover L = 4 {out['discover_L4_s']:.1f} s", flush=True)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "bistiff.cli", "reproduce", "--out", str(work / "reproduce")], check=True,
                   capture_output=True)
    out["reproduce_s"] = time.perf_counter() - t
    print(f"  jobs: reproduce {out['reproduce_s']:.1f} s", flush=True)
    t = time.perf_counter()  # issue 32: the shipped design study as a user runs it (two local processes)
    subprocess.run([sys.executable, "-m", "bistiff.cli", "design", "design", "--out", str(work / "design")],
                   check=True, capture_output=True)
    out["design_s"] = time.perf_counter() - t
    print(f"  jobs: design {out['design_s']:.1f} s", flush=True)
    t = time.perf_counter()  # issue 31: the Panda throw, cold, as a user runs it (four starts, MuJoCo's replay)
    throw = Path(__file__).resolve().parents[1] / "examples" / "panda" / "throw.toml"
    subprocess.run([sys.executable, "-m", "bistiff.cli", "run", str(throw), "--out", str(work / "panda")], check=True,
                   capture_output=True)
    out["panda_throw_s"] = time.perf_counter() - t
    print(f"  jobs: Panda throw {out['panda_throw_s']:.1f} s", flush=True)
    out.update(friction_samples())
    return out


def friction_samples(n: int = 1000, workers: int = 2, chunk: int = 50) -> dict:
    """Issue 13: ``n`` samples of the shipped robustness study, the plan open loop on each sample's friction
    clutches (plant, 10 ms motor lag, jittered commands, capacity error), on ``workers`` processes; wall s."""
    import tomllib
    from concurrent.futures import ProcessPoolExecutor

    from bistiff.experiments.config import shipped_files
    from bistiff.robustness.run import friction_speeds

    data = tomllib.loads(shipped_files()["robustness"].read_text())
    t = time.perf_counter()
    with ProcessPoolExecutor(workers) as pool:
        speeds = [v for part in pool.map(friction_speeds, [data] * (n // chunk), range(0, n, chunk),
                                         [chunk] * (n // chunk)) for v in part]
    wall = time.perf_counter() - t
    ok = [v for v in speeds if v is not None]
    print(f"  jobs: {n} friction samples {wall:.1f} s ({len(ok)} simulated)", flush=True)
    return {"robustness_friction_1000_s": wall, "robustness_friction_samples": len(speeds),
            "robustness_friction_failed": len(speeds) - len(ok),
            "robustness_friction_p5": float(np.percentile(ok, 5)) if ok else None}


GROUPS = ("simulator", "ocp", "structured", "sqp", "scaling", "jobs")
# the docs' studies (``benchmarks.studies``): each writes its own JSON under build/ (the docs' sources), run by name
# (``--only limits,lqr``); minutes to an hour each, so not in the default run
STUDIES = ("limits", "lqr", "strategy", "spatial", "mujoco_convergence", "mpc", "switch_timing", "design_grid",
           "discovery", "identify", "shooting", "sysid", "planned_timing")


def main() -> None:
    import shutil
    import tempfile

    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="runs/bench")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--only", default=",".join(GROUPS),
                    help=f"comma-separated groups of {', '.join(GROUPS)}, or studies of {', '.join(STUDIES)}")
    args = ap.parse_args()
    groups = [g for g in args.only.split(",") if g]
    unknown = sorted(set(groups) - set(GROUPS) - set(STUDIES))
    if unknown:
        raise SystemExit(f"--only: unknown group {', '.join(unknown)}; groups are {', '.join(GROUPS)}, studies "
                         f"{', '.join(STUDIES)}")
    for name in (g for g in groups if g in STUDIES):  # each writes its own file, with its provenance
        import importlib  # noqa: PLC0415

        print(f"study {name} ...", flush=True)
        importlib.import_module(f"benchmarks.studies.{name}").main([])
    groups = [g for g in groups if g in GROUPS]
    if not groups:
        return
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    previous = json.loads((out / "bench.json").read_text()) if (out / "bench.json").exists() else {}
    results = {k: v for k, v in previous.items() if k in GROUPS and k not in groups}  # a partial run keeps the rest
    work = Path(tempfile.mkdtemp(prefix="bistiff-bench-"))
    try:
        if "simulator" in groups:
            results["simulator"] = simulator_benchmarks(args.repeats)
        if "ocp" in groups:
            from benchmarks.ocp_bench import ocp_benchmarks  # noqa: PLC0415

            results["ocp"] = ocp_benchmarks(args.repeats)
        if "structured" in groups:
            from benchmarks.ocp_bench import structured_benchmarks  # noqa: PLC0415

            results["structured"] = structured_benchmarks(args.repeats)
        if "sqp" in groups:
            from benchmarks.ocp_bench import sqp_benchmarks  # noqa: PLC0415

            results["sqp"] = sqp_benchmarks(args.repeats)
        if "scaling" in groups:
            from benchmarks.scaling import discover_scaling, figure, scaling  # noqa: PLC0415

            results["scaling"] = {**scaling(), "discover": discover_scaling(work)}
            figure(results["scaling"], out / "scaling.png")
        if "jobs" in groups:
            results["jobs"] = job_benchmarks(work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    from bistiff.engine.provenance import provenance  # noqa: PLC0415

    # a partial run keeps the other groups: their own provenance stays with them
    kept = {g: previous.get("provenance_of", {}).get(g, previous.get("provenance")) for g in results
            if g in GROUPS and g not in groups}
    results["provenance"] = {**provenance(), "groups": groups}
    results["provenance_of"] = {**kept, **{g: results["provenance"] for g in groups}}
    (out / "bench.json").write_text(json.dumps(results, indent=2))
    head = f"{'benchmark':40s} {'median':>12s} {'repeats':>8s}"
    print(head + f" {'status':>28s} {'iter':>6s} {'v_tcp':>8s} {'x ours':>7s}")
    for group in (results[g] for g in ("simulator", "ocp", "structured") if g in results):
        for name, r in group.items():
            if isinstance(r, dict) and "median_s" in r:
                extra = ""
                if "status" in r:
                    ratio = f"{r['ratio_to_ours']:.1f}" if "ratio_to_ours" in r else ""
                    extra = f" {r['status']:>28s} {r['iterations']:6d} {r['v_tcp']:8.4f} {ratio:>7s}"
                print(f"{name:40s} {r['median_s'] * 1e3:10.1f} ms {r['repeats']:8d}{extra}")
    for kind, table in results.get("scaling", {}).items():
        print(f"scaling in {kind}: exponent {table['exponent_seconds']:.2f} (seconds)")
    for name, v in results.get("jobs", {}).items():
        print(f"{name:40s} {v:10.1f}")
    print(f"wrote {out / 'bench.json'}")


if __name__ == "__main__":
    main()
