"""docs/identify.md's side by side: ``bistiff identify`` and MuJoCo's ``mujoco.sysid`` on the same recordings.

    .venv/bin/python -m benchmarks.studies.sysid --out build/sysid

A recording ``mujoco.sysid`` can handle: one mode (both clutches coupling their springs to the links, SEA-SEA,
no switch), no motor lag, no clutch latency, made by MuJoCo itself (the export of the identification example's
robot, ``bistiff.mujoco``, played by ``bistiff.identify.synthetic.play``: MuJoCo's own physics, the best case for
its identifier), 2 s at 1 kHz, link and motor angles with 1e-4 rad of noise, three seeds. Free: the two link
masses and the two spring stiffnesses, both fits starting from the paper's values (the truth is 3 to 8 % off
them).

- ``bistiff identify`` on the recordings (output error on bistiff's model, Gauss-Newton, exact derivatives);
- ``mujoco.sysid`` on the same recordings through the exported model in that mode: its spec with the couplings'
  equalities active, a ``jointpos`` sensor per link, the springs' ``position`` actuators driven by the motor
  angles the commands give (the integral of the velocity commands), the masses and the actuators' gains
  (``gainprm[0] = kp``, ``biasprm[1] = -kp``) its parameters, its default optimiser (``mujoco.minimize``'s
  least squares with finite differences of MuJoCo rollouts).

Per method: each estimate's error against the truth, the wall time, and what it reports. Writes ``sysid.json``
with the provenance (``sysid.*`` generators). Needs ``mujoco``'s ``sysid`` extra (``requirements-bench.lock``).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
SEEDS = (0, 1, 2)
DURATION = 2.0
NOISE = 1e-4
NAMES = ("mass1", "mass2", "stiffness1", "stiffness2")


def _truth():
    from benchmarks.studies.identify import MASS, STIFFNESS
    from bistiff.identify.synthetic import robot

    return robot(mass=MASS, stiffness=STIFFNESS)


def recordings() -> list:
    """The three one-mode recordings MuJoCo makes of the truth (module docstring)."""
    from bistiff.identify.synthetic import record

    return [record(_truth(), seed=s, duration=DURATION, noise=NOISE, schedule=((0.0, "SEA-SEA"),), engine="mujoco")
            for s in SEEDS]


def truth_values() -> dict[str, float]:
    r = _truth()
    return {"mass1": r.chain_params.links[0].mass, "mass2": r.chain_params.links[1].mass,
            "stiffness1": r.params.stiffness[0], "stiffness2": r.params.stiffness[1]}


def ours(recs: list, truth: dict[str, float]) -> dict:
    """``bistiff identify`` on the recordings: the estimates, the wall time, the status."""
    from bistiff.experiments.config import load
    from bistiff.identify.recording import write_recording
    from bistiff.identify.run import identify

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for r in recs:
            write_recording(r, d / r.name)
        names = ", ".join(f'"{r.name}"' for r in recs)
        (d / "sysid.toml").write_text(
            'name = "sysid"\n\n[robot]\npreset = "paper"\n\n[actuator]\nkind = "bsa"\n\n[problem]\nt_f = 0.2\n'
            'modes = ["SEA-DEC", "DEC-SEA"]\nobjective = "max_tcp_speed"\n\n[method]\nintervals = [40, 20]\n\n'
            f'[identify]\nrecordings = [{names}]\nfree = ["mass", "stiffness"]\n'
            f'noise = {{q = {NOISE}, theta = {NOISE}}}\n')
        exp = load(d / "sysid.toml")
        t = time.perf_counter()
        s = identify(exp, d / "out", progress=lambda m: print(m, file=sys.stderr))
        wall = time.perf_counter() - t
    est = {"mass1": s["estimates"]["mass"][0], "mass2": s["estimates"]["mass"][1],
           "stiffness1": s["estimates"]["stiffness"][0], "stiffness2": s["estimates"]["stiffness"][1]}
    return {"estimates": est, "seconds": _fit_seconds(recs), "identify_seconds": wall, "status": s["status"],
            "iterations": s["iterations"]}


def _fit_seconds(recs: list) -> float:
    """The fit alone (``bistiff.identify.fit``, as ``bistiff identify`` runs it, its maps built before the clock):
    what compares with ``mujoco.sysid``'s ``optimize`` (the command also validates, reports and re-plans)."""
    from bistiff.identify.fit import fit
    from bistiff.identify.model import ParameterSet
    from bistiff.identify.spec import DEFAULT_BOUNDS
    from bistiff.identify.synthetic import robot

    ps = ParameterSet(robot(), list(NAMES), {})
    for mode in {m for r in recs for m in r.modes}:
        ps.maps.step(mode)
    lo, hi = DEFAULT_BOUNDS["relative"]
    bounds = {q.name: (lo * q.nominal, hi * q.nominal) for q in ps.free}
    t = time.perf_counter()
    fit(ps, recs, sigma={"q": NOISE, "theta": NOISE}, bounds=bounds)
    return time.perf_counter() - t


def nominal_values() -> dict[str, float]:
    """The paper's values: where both fits start."""
    from bistiff.identify.synthetic import robot

    r = robot()
    return {"mass1": r.chain_params.links[0].mass, "mass2": r.chain_params.links[1].mass,
            "stiffness1": r.params.stiffness[0], "stiffness2": r.params.stiffness[1]}


def theirs(recs: list, truth: dict[str, float]) -> dict:
    """``mujoco.sysid`` on the recordings through the exported model (module docstring)."""
    import mujoco
    from bistiff.mujoco.model import mjcf
    from mujoco import sysid

    spec = mujoco.MjSpec.from_string(mjcf(_truth()))
    for i in (1, 2):
        spec.equality(f"coupling{i}").active = True  # SEA-SEA: each spring drives its link
        spec.add_sensor(name=f"q{i}", type=mujoco.mjtSensor.mjSENS_JOINTPOS, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                        objname=f"q{i}")
    model = spec.compile()
    params = sysid.ParameterDict()
    for i in (1, 2):
        params.add(sysid.Parameter(f"mass{i}", nominal=truth[f"mass{i}"], min_value=0.1, max_value=50.0,
                                   modifier=lambda s, p, i=i: setattr(s.body(f"link{i}"), "mass", p.value[0])))
        params.add(sysid.Parameter(f"stiffness{i}", nominal=truth[f"stiffness{i}"], min_value=1.0, max_value=1000.0,
                                   modifier=lambda s, p, i=i: _kp(s, i, p.value[0])))
    start = nominal_values()
    for k in NAMES:
        params[k].value[:] = start[k]
    seqs = []
    for r in recs:
        theta = np.concatenate([np.zeros((1, 2)), np.cumsum(r.u[:-1] * np.diff(r.t)[:, None], axis=0)])
        data = mujoco.MjData(model)
        initial = sysid.create_initial_state(model, data.qpos, data.qvel, data.act)
        control = sysid.TimeSeries(r.t, theta)
        sensors = sysid.TimeSeries.from_names(r.t, np.column_stack([r.measured["q1"], r.measured["q2"]]), model)
        seqs.append((r.name, initial, control, sensors))
    ms = sysid.ModelSequences("bsa", spec, [s[0] for s in seqs], [s[1] for s in seqs], [s[2] for s in seqs],
                              [s[3] for s in seqs])
    residual_fn = sysid.build_residual_fn(models_sequences=[ms])
    t = time.perf_counter()
    opt, result = sysid.optimize(initial_params=params, residual_fn=residual_fn, optimizer="mujoco", verbose=False)
    wall = time.perf_counter() - t
    objective = result.get("extras", {}).get("objective", [])
    return {"estimates": {k: float(opt[k].value[0]) for k in NAMES}, "seconds": wall,
            "status": "terminated (mujoco.minimize)", "iterations": len(objective) or None}


def _kp(spec, i: int, k: float) -> None:
    act = spec.actuator(f"spring{i}")
    act.gainprm[0] = k
    act.biasprm[1] = -k


def study() -> dict:
    recs = recordings()
    truth = truth_values()
    out = {"truth": truth, "start": nominal_values(), "seeds": list(SEEDS), "duration": DURATION, "noise": NOISE}
    for name, fn in (("bistiff", ours), ("mujoco_sysid", theirs)):
        r = fn(recs, truth)
        r["errors"] = {k: r["estimates"][k] / truth[k] - 1 for k in NAMES}
        out[name] = r
    return out


def table(d: dict) -> str:
    """Both identifiers on the same one-mode MuJoCo recordings: each estimate's error and the wall time."""
    lines = ["| identifier | " + " | ".join(NAMES) + " | fit's wall time | status |", "|---" * (len(NAMES) + 3) + "|"]
    for key, label in (("bistiff", "`bistiff identify`"), ("mujoco_sysid", "`mujoco.sysid`")):
        r = d[key]
        lines.append(f"| {label} | " + " | ".join(f"{100 * r['errors'][k]:+.3f} %" for k in NAMES)
                     + f" | {r['seconds']:.1f} s | {r['status']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """The study from the command line."""
    from benchmarks.studies import measured

    return measured.main(__doc__, "build/sysid", "sysid.json", study, argv=argv)


if __name__ == "__main__":
    sys.exit(main())
