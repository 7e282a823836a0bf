"""docs/identify.md's measurements: the shipped example identified, the goal's timing, the intervals' coverage.

    .venv/bin/python -m benchmarks.studies.identify --out build/identify [--seeds 20] [--write-example 0]

- ``example``: ``bistiff identify examples/identify/identify.toml`` (three recordings of a robot that is not the
  paper's: masses +5 / -3 %, stiffnesses -8 / +6 %, a 6 ms motor lag and a 3.4 ms clutch latency, 1 kHz,
  0.1 mrad of noise; two fitted, one held out): the estimates against the truth (``examples/identify/truth.json``);
- ``timing``: ten free parameters (masses, inertias, centres of mass, stiffnesses, the lag) from three 4 s
  recordings at 1 kHz with a torque sensor per spring (without one the scale is not identified);
- ``mujoco_example``: the same robot's recordings made by MuJoCo (the export) from ``bistiff excite``'s commands
  (``identify_mujoco.toml``; ``--write-example 1`` writes them too);
- ``replan``: the plan on the identified plant, the truth's own optimum, the plan blind to the lag and the
  latency and the paper's plan, each judged on the truth (bistiff's simulator and MuJoCo), and the blind plan's
  loss as the lag and the latency are scaled;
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
from dataclasses import replace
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


def write_mujoco_example(duration: float = 2.0) -> None:
    """Recordings of another engine: ``bistiff excite``'s commands for the example's free parameters (one seed per
    recording) played on the MuJoCo export of the example robot, with its lag, latency and noise."""
    from bistiff.experiments.config import load
    from bistiff.identify.excite import ExciteOptions, excite
    from bistiff.identify.recording import read_recording
    from bistiff.identify.synthetic import Noise, play, write_csv

    exp = load(EXAMPLE / "identify.toml")
    for s in range(3):
        with tempfile.TemporaryDirectory() as tmp:
            excite(exp, Path(tmp) / "exc", ExciteOptions(duration=duration, seed=s),
                   progress=lambda m: print(m, file=sys.stderr))
            commands = read_recording(Path(tmp) / "exc" / "excitation.csv", 2, commands_only=True)
        rec = play(_truth_robot(), replace(commands, name=f"mujoco{s}.csv"), Noise(NOISE, np.random.default_rng(s)),
                   latency=LATENCY, lag=LAG, engine="mujoco")
        write_csv(rec, EXAMPLE / f"mujoco{s}.csv")


def example(name: str = "identify.toml") -> dict:
    """``bistiff identify`` on an example of examples/identify (``identify_mujoco.toml``: MuJoCo's recordings)."""
    from bistiff.experiments.config import load
    from bistiff.identify.run import identify

    with tempfile.TemporaryDirectory() as tmp:
        s = identify(load(EXAMPLE / name), Path(tmp) / "out", progress=lambda m: print(m, file=sys.stderr))
        identified = (Path(tmp) / "out" / "identified.toml").read_text()
    truth = json.loads((EXAMPLE / "truth.json").read_text())
    return {"summary": {k: s[k] for k in ("status", "iterations", "estimates", "std", "ci95", "validation",
                                          "seconds", "noise", "replan")}, "truth": truth,
            "identified_toml": identified}


PLANS = {"truth": "the truth's own optimum (its parameters, lag and latency declared)",
         "identified": "planned on the identified plant (identified.toml)",
         "blind": "the true masses and springs, blind to the lag and the latency",
         "nominal": "the paper's plan (the nominal experiment)"}


def replan(ex: dict, scales: tuple[float, ...] = (0.5, 1.0, 2.0, 4.0)) -> dict:
    """Each plan of ``PLANS`` judged on the truth (bistiff's simulator and MuJoCo); the blind plan's loss against
    the truth's optimum as the lag and the latency are scaled together."""
    from dataclasses import replace

    from bistiff.experiments.config import load, loads
    from bistiff.identify.replan import judge, plan_for
    from bistiff.identify.synthetic import truth_experiment
    from bistiff.mujoco.replay import replay

    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "identified.toml").write_text(ex["identified_toml"])
        truth = truth_experiment(Path(tmp) / "identified.toml", ex["truth"])
        identified = loads(ex["identified_toml"])
    blind = replace(truth, motor_lag=0.0, clutch_latency=0.0)
    exps = {"truth": truth, "identified": identified, "blind": blind, "nominal": load(EXAMPLE / "identify.toml")}
    system = truth.system()
    out: dict = {"plans": {}}
    for name, exp in exps.items():
        p = plan_for(exp)
        mj = replay(system, truth.start_state(system), p.controls, truth.acting(p.commands)).v_tcp
        out["plans"][name] = {"v_planned": p.v_planned, "on_truth": judge(p, truth), "on_truth_mujoco": mj,
                              "on_truth_without_timing": judge(p, blind)}
    best = out["plans"]["truth"]["on_truth"]
    for row in out["plans"].values():
        row["keeps"] = row["on_truth"] / best
    out["without_timing_optimum"] = out["plans"]["blind"]["v_planned"]
    out["blind_gap"] = best / out["plans"]["blind"]["on_truth"] - 1
    out["sweep"] = []
    for k in scales:
        plant = replace(truth, motor_lag=k * truth.motor_lag, clutch_latency=k * truth.clutch_latency)
        v_best, v_blind = judge(plan_for(plant), plant), judge(plan_for(blind), plant)
        out["sweep"].append({"scale": k, "motor_lag": plant.motor_lag, "clutch_latency": plant.clutch_latency,
                             "optimum": v_best, "blind": v_blind, "gap": v_best / v_blind - 1})
    return out


def replan_table(d: dict) -> str:
    """Each plan judged on the synthetic truth, in bistiff and in MuJoCo."""
    r = d["replan"]
    lines = ["| plan | planned for (m/s) | on the truth (m/s) | in MuJoCo (m/s) | keeps of the truth's optimum | "
             "on the truth without lag and latency (m/s) |", "|---|---|---|---|---|---|"]
    for name, what in PLANS.items():
        p = r["plans"][name]
        lines.append(f"| {what} | {p['v_planned']:.4f} | {p['on_truth']:.4f} | {p['on_truth_mujoco']:.4f} | "
                     f"{p['keeps']:.2%} | {p['on_truth_without_timing']:.4f} |")
    return "\n".join(lines)


def replan_sentence(d: dict) -> str:
    """What the blind plan loses on the truth: against the same plant without the timing, and against the paper's."""
    p = d["replan"]["plans"]
    blind, nominal = p["blind"]["on_truth"], p["nominal"]["on_truth"]
    return (f"On the truth the blind plan reaches {1 - blind / d['replan']['without_timing_optimum']:.1%} less than "
            f"the same plant's optimum without the lag and the latency, and {1 - blind / nominal:.2%} less than the "
            "paper's nominal plan does there, which is blind to the timing too and wrong in the masses and springs "
            f"besides (it keeps {p['nominal']['keeps']:.2%} of the optimum): the two differ only in the masses "
            "and springs they were planned for, so on this robot the nominal values happen to offset part of the "
            "timing's cost.")


def sweep_table(d: dict) -> str:
    """The optimum's gain over the blind plan as the lag and the latency grow together."""
    lines = ["| motor lag | clutch latency | optimum (m/s) | blind plan (m/s) | the optimum's gain |",
             "|---|---|---|---|---|"]
    for row in d["replan"]["sweep"]:
        lines.append(f"| {row['motor_lag'] * 1e3:.1f} ms | {row['clutch_latency'] * 1e3:.1f} ms | "
                     f"{row['optimum']:.4f} | {row['blind']:.4f} | {row['gap']:.2%} |")
    return "\n".join(lines)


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


def mujoco_table(d: dict) -> str:
    """The MuJoCo example's estimates against the truth."""
    return table(d, "mujoco_example")


def table(d: dict, key: str = "example") -> str:
    """The example's estimates against the truth."""
    s, truth = d[key]["summary"], d[key]["truth"]
    lines = ["| parameter | truth | identified | std | 95 % interval | holds the truth | error / std |",
             "|---|---|---|---|---|---|---|"]
    for name, v in s["estimates"].items():
        values = v if isinstance(v, list) else [v]
        stds = s["std"][name] if isinstance(v, list) else [s["std"][name]]
        cis = s["ci95"][name] if isinstance(v, list) else [s["ci95"][name]]
        for i, (x, e, ci) in enumerate(zip(values, stds, cis, strict=True)):
            name_i = f"{name}{i + 1}" if isinstance(v, list) else name
            unit = " ms" if name in ("motor_lag", "clutch_latency") else ""
            k = 1e3 if unit else 1.0
            holds = "yes" if ci[0] <= truth[name_i] <= ci[1] else "no"
            lines.append(f"| {name_i} | {truth[name_i] * k:.4g}{unit} | {x * k:.5g}{unit} | {e * k:.2g}{unit} | "
                         f"[{ci[0] * k:.5g}, {ci[1] * k:.5g}]{unit} | {holds} | {(x - truth[name_i]) / e:+.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """The study from the command line."""
    from benchmarks.studies import measured

    def compute(seeds: int, write_example: int) -> dict:
        if write_example:
            write_example_files()
            write_mujoco_example()
        # the timings first, in a fresh process: after the other parts' many CasADi functions the interpreted
        # fit ran slower in the same process
        out = {"timing": timing(), "timing_compiled": timing(compiled=True)}
        ex = example()
        out |= {"example": ex, "mujoco_example": example("identify_mujoco.toml"), "replan": replan(ex)}
        if seeds:
            out["coverage"] = coverage(seeds)
        return out

    return measured.main(__doc__, "build/identify", "identify.json", compute,
                         options={"seeds": 20, "write_example": 0}, argv=argv)



if __name__ == "__main__":
    sys.exit(main())
