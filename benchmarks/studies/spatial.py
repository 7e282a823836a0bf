"""docs/spatial.md's measurements: the spatial model against pinocchio (and adam-robotics), and the Panda throw.

    .venv/bin/python -m benchmarks.studies.spatial --out build/spatial   # (PYTHONPATH with adam-robotics: its rows too)

- ``accuracy``: the largest relative error of M(q), h(q, dq) and the TCP velocity against pinocchio's CRBA,
  RNEA and frame velocity, over random states of seeded random spatial chains of 3 to 7 revolute joints (any
  axes and origins) and of the Franka Panda (example-robot-data; its fingers locked);
- ``functions``: per chain, the generated functions' size (CasADi instructions) and evaluation time (median
  per evaluation, of 2000 mapped evaluations); adam-robotics' (CasADi backend) on the Panda when importable: on
  the file as shipped (the error it raises) and with the finger joints and links removed;
- ``sim1``: Simulation 1's BSA ``solve()`` (median of 7 warm calls, each process its own) with this tree's
  model and with the planar formulas of the commit before it (``BEFORE``, from a git worktree), alternating;
- ``throw``: examples/panda/throw.toml (BSA) and throw_rigid.toml (rigid joints) through ``bistiff run``: Ipopt's
  status, the throw distance and TCP speed on the replay, MuJoCo's deviation, the solve's and the run's seconds.

Writes ``spatial.json`` with the provenance, for ``tools/docs/numbers.py`` (``spatial.*``).
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, cast

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
PANDA = "package://panda_description/urdf/panda.urdf"
FINGERS = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
ARM_JOINTS = [f"panda_joint{i}" for i in range(1, 8)]


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def _random_chain(rng, n: int):
    from bistiff.model.spatial import SpatialChainParams, SpatialJoint, SpatialLink

    joints, links = [], []
    for i in range(n):
        joints.append(SpatialJoint(name=f"j{i}", xyz=tuple(rng.uniform(-0.3, 0.3, 3)), rpy=tuple(rng.uniform(-3, 3, 3)),
                                   axis=tuple(rng.normal(size=3))))
        A = rng.normal(size=(3, 3)) * 0.05
        links.append(SpatialLink(name=f"l{i}", mass=float(rng.uniform(0.5, 4)), com=tuple(rng.uniform(-0.1, 0.1, 3)),
                                 inertia=cast(Any, tuple(map(tuple, A @ A.T + 1e-3 * np.eye(3))))))
    return SpatialChainParams(joints=tuple(joints), links=tuple(links), tcp_xyz=tuple(rng.uniform(-0.2, 0.2, 3)))


def _v(xs) -> str:
    return " ".join(f"{float(x):.17g}" for x in xs)


def _urdf(p) -> str:
    """A SpatialChainParams as URDF text (pinocchio's input)."""
    out = ['<robot name="r"><link name="base"/>']
    parent = "base"
    for jt, lk in zip(p.joints, p.links, strict=True):
        inertia = np.asarray(lk.inertia)
        out.append(f'<joint name="{jt.name}" type="revolute"><parent link="{parent}"/><child link="{lk.name}"/>'
                   f'<origin xyz="{_v(jt.xyz)}" rpy="{_v(jt.rpy)}"/>'
                   f'<axis xyz="{_v(jt.axis)}"/>'
                   '<limit lower="-10" upper="10" effort="100" velocity="100"/></joint>'
                   f'<link name="{lk.name}"><inertial><origin xyz="{_v(lk.com)}"/>'
                   f'<mass value="{lk.mass:.17g}"/><inertia ixx="{inertia[0, 0]:.17g}" ixy="{inertia[0, 1]:.17g}" '
                   f'ixz="{inertia[0, 2]:.17g}" iyy="{inertia[1, 1]:.17g}" iyz="{inertia[1, 2]:.17g}" '
                   f'izz="{inertia[2, 2]:.17g}"/>'
                   '</inertial></link>')
        parent = lk.name
    out.append(f'<joint name="tool" type="fixed"><parent link="{parent}"/><child link="tcp"/>'
               f'<origin xyz="{_v(p.tcp_xyz)}"/></joint><link name="tcp"/></robot>')
    return "".join(out)


def _errors(ours, model, frame: str, q_of, rng, states: int = 20) -> dict:
    import pinocchio as pin

    data, fid = model.createData(), model.getFrameId(frame)
    worst = {"M": 0.0, "h": 0.0, "tcp_velocity": 0.0}
    for _ in range(states):
        q, dq = rng.uniform(-np.pi, np.pi, ours.n), rng.uniform(-4, 4, ours.n)
        M = pin.crba(model, data, q_of(q))
        worst["M"] = max(worst["M"], _rel(ours.M(q), np.triu(M) + np.triu(M, 1).T))
        worst["h"] = max(worst["h"], _rel(np.asarray(ours.h(q, dq)).ravel(), pin.rnea(model, data, q_of(q), dq,
                                                                                     np.zeros(ours.n))))
        pin.forwardKinematics(model, data, q_of(q), dq)
        pin.updateFramePlacements(model, data)
        v = pin.getFrameVelocity(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
        worst["tcp_velocity"] = max(worst["tcp_velocity"], _rel(np.asarray(ours.tcp_velocity(q, dq)[0]).ravel(), v))
    return worst


def _timing(fn, args: list) -> float:
    """Median seconds per evaluation of ``fn`` over 2000 mapped evaluations (5 repeats)."""
    import casadi as ca

    batch = 2000
    mapped = fn.map(batch)
    cols = [ca.DM(np.asarray(a, float)) if np.ndim(a) == 2 else  # a matrix (a base pose) is repeated as it is
            ca.DM(np.tile(np.asarray(a, float).reshape(-1, 1), (1, batch))) for a in args]
    times = []
    for _ in range(5):
        t = time.perf_counter()
        mapped(*cols)
        times.append((time.perf_counter() - t) / batch)
    return statistics.median(times)


def _panda_ours():
    from bistiff.model.spatial import SpatialChain
    from bistiff.model.urdf import resolve_package
    from bistiff.model.urdf_spatial import spatial_from_urdf

    return SpatialChain(spatial_from_urdf(resolve_package(PANDA), "panda_hand_tcp", locked=FINGERS))


def accuracy() -> list[dict]:
    import pinocchio as pin

    from bistiff.model.spatial import SpatialChain
    from bistiff.model.urdf import pinocchio_model, resolve_package

    rng = np.random.default_rng(31)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in range(3, 8):
            for k in range(3):
                p = _random_chain(rng, n)
                path = Path(tmp) / f"c{n}_{k}.urdf"
                path.write_text(_urdf(p))
                model = pin.buildModelFromUrdf(str(path))
                from bistiff.model.urdf import pinocchio_q

                err = _errors(SpatialChain(p), model, "tcp", lambda q, m=model: pinocchio_q(m, q), rng)
                rows.append({"chain": f"random, {n} joints ({k + 1})", **err})
    full = pinocchio_model(resolve_package(PANDA))
    reduced = pin.buildReducedModel(full, [full.getJointId(j) for j in FINGERS], pin.neutral(full))
    rows.append({"chain": "Franka Panda, 7 joints (fingers locked)",
                 **_errors(_panda_ours(), reduced, "panda_hand_tcp", lambda q: q, rng)})
    return rows


def _adam(rows: list[dict]) -> None:
    """adam-robotics on the Panda (when importable), as shipped and without the fingers."""
    try:
        import adam
        from adam.casadi import KinDynComputations
    except ImportError:
        rows.append({"model": "adam-robotics", "chain": "Franka Panda", "note": "not installed"})
        return
    import pinocchio as pin

    from bistiff.model.urdf import resolve_package

    path = resolve_package(PANDA)
    try:
        KinDynComputations(str(path), ARM_JOINTS).mass_matrix_fun()(np.eye(4), np.zeros(7))
        shipped = "works"
    except Exception as exc:  # noqa: BLE001 (the library's own error, recorded as it is)
        shipped = f"{type(exc).__name__}: {str(exc).strip().splitlines()[0][:120]}"
    root = ET.parse(path).getroot()
    for tag in ("joint", "link"):
        for el in list(root.findall(tag)):
            if "finger" in el.get("name", ""):
                root.remove(el)
    with tempfile.TemporaryDirectory() as tmp:
        stripped = Path(tmp) / "panda_no_fingers.urdf"
        ET.ElementTree(root).write(stripped)
        kd = KinDynComputations(str(stripped), ARM_JOINTS)
        kd.set_frame_velocity_representation(adam.Representations.MIXED_REPRESENTATION)
        M, h = kd.mass_matrix_fun(), kd.bias_force_fun()
        model = pin.buildModelFromUrdf(str(stripped))
        data = model.createData()
        rng = np.random.default_rng(7)
        err = {"M": 0.0, "h": 0.0}
        for _ in range(20):
            q, dq = rng.uniform(-np.pi, np.pi, 7), rng.uniform(-4, 4, 7)
            Mp = pin.crba(model, data, q)
            err["M"] = max(err["M"], _rel(np.asarray(M(np.eye(4), q))[6:, 6:], np.triu(Mp) + np.triu(Mp, 1).T))
            err["h"] = max(err["h"], _rel(np.asarray(h(np.eye(4), q, np.zeros(6), dq)).ravel()[6:],
                                          pin.rnea(model, data, q, dq, np.zeros(7))))
        q, dq = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
        rows.append({"model": "adam-robotics", "chain": "Franka Panda, fingers removed from the file",
                     "M_instructions": M.n_instructions(), "h_instructions": h.n_instructions(),
                     "M_us": 1e6 * _timing(M, [np.eye(4), q]),
                     "h_us": 1e6 * _timing(h, [np.eye(4), q, np.zeros(6), dq]),
                     "M_rel_error": err["M"], "h_rel_error": err["h"], "as_shipped": shipped})


def functions() -> list[dict]:
    from bistiff.model.spatial import SpatialChain

    rng = np.random.default_rng(5)
    rows = []
    import bistiff as b
    from bistiff.model.chain import Chain

    chains: list[tuple[str, Chain | SpatialChain]] = [("the paper's chain (Table III), planar",
                                                       Chain(b.paper_chain()))]
    chains += [(f"random, {n} joints", SpatialChain(_random_chain(rng, n))) for n in range(2, 8)]
    chains.append(("Franka Panda, 7 joints (fingers locked)", _panda_ours()))
    for name, c in chains:
        q, dq = rng.uniform(-1, 1, c.n), rng.uniform(-1, 1, c.n)
        rows.append({"model": "bistiff", "chain": name, "M_instructions": c.M.n_instructions(),
                     "h_instructions": c.h.n_instructions(), "M_us": 1e6 * _timing(c.M, [q]),
                     "h_us": 1e6 * _timing(c.h, [q, dq])})
    _adam(rows)
    return rows


def throw(out: Path) -> list[dict]:
    from bistiff.experiments.config import load
    from bistiff.experiments.runner import run_experiment

    rows = []
    for name in ("throw.toml", "throw_rigid.toml"):
        exp = load(ROOT / "examples" / "panda" / name)
        t = time.perf_counter()
        run_experiment(exp, out / exp.name, force=True, progress=lambda m: print(m, file=sys.stderr, flush=True))
        wall = time.perf_counter() - t
        s = json.loads((out / exp.name / "summary.json").read_text())
        rows.append({"experiment": exp.name, "actuator": s["actuator"], "status": s["ipopt_status"],
                     "throw_distance": s["throw_distance"]["replay"], "v_tcp": s["replay_v_tcp"],
                     "durations": s.get("durations"), "solve_seconds": s["solve_seconds"], "run_seconds": wall,
                     "mujoco_rel_diff": s.get("mujoco", {}).get("rel_diff"),
                     "limits_held": all(p["held"] for p in s["position_limits"].values())})
    return rows


BEFORE = "90270b4"  # the last commit with the planar chain's own formulas
_SOLVE = """
import json, statistics, time
from bistiff.experiments.config import shipped
from bistiff.ocp import solve
exp = shipped("sim1")
system = exp.system()
solve(exp.problem(system), exp.method, exp.ipopt)
times, v = [], 0.0
for _ in range(7):
    t = time.perf_counter()
    r = solve(exp.problem(system), exp.method, exp.ipopt)
    times.append(time.perf_counter() - t)
    v = r.v_tcp
print(json.dumps({"median_s": statistics.median(times), "v_tcp": v, "iterations": r.iterations}))
"""


def sim1(rounds: int = 3) -> dict:
    """Simulation 1's solve with the planar formulas (``BEFORE``) and with the spatial model, alternating."""
    import subprocess

    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", tmp + "/before", BEFORE], check=True,
                       capture_output=True)
        try:
            runs: dict[str, list[dict]] = {"before": [], "spatial": []}
            for _ in range(rounds):
                for name, src in (("before", Path(tmp) / "before" / "src"), ("spatial", ROOT / "src")):
                    env = {"PYTHONPATH": str(src), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg", "HOME": tmp}
                    p = subprocess.run([sys.executable, "-c", _SOLVE], check=True, capture_output=True, text=True,
                                       env=env)
                    runs[name].append(json.loads(p.stdout.strip().splitlines()[-1]))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", tmp + "/before"],
                           capture_output=True)
    out: dict[str, Any] = {k: {"median_s": statistics.median(r["median_s"] for r in v), "v_tcp": v[-1]["v_tcp"],
               "iterations": v[-1]["iterations"]} for k, v in runs.items()}
    out["ratio"] = out["spatial"]["median_s"] / out["before"]["median_s"]
    out["before_commit"] = BEFORE
    return out


def study(out: Path) -> dict:
    return {"accuracy": accuracy(), "functions": functions(), "sim1": sim1(), "throw": throw(out / "runs")}


def sim1_table(d: dict) -> list[str]:
    s = d["sim1"]
    lines = ["| model | solve() median [s] | Ipopt iterations | v_TCP(t_f) [m/s] |", "|---|---|---|---|"]
    lines += [f"| {name} | {s[k]['median_s']:.3f} | {s[k]['iterations']} | {s[k]['v_tcp']:.10f} |"
              for k, name in (("before", f"planar formulas ({s['before_commit']})"), ("spatial", "spatial model"))]
    return lines + [f"| ratio | {s['ratio']:.3f} | | |"]


def accuracy_table(d: dict) -> list[str]:
    lines = ["| chain | M(q) | h(q, dq) | TCP velocity |", "|---|---|---|---|"]
    return lines + [f"| {r['chain']} | {r['M']:.1e} | {r['h']:.1e} | {r['tcp_velocity']:.1e} |" for r in d["accuracy"]]


def functions_table(d: dict) -> list[str]:
    lines = ["| model | chain | M instructions | h instructions | M [us] | h [us] |", "|---|---|---|---|---|---|"]
    for r in d["functions"]:
        if "M_us" not in r:
            lines.append(f"| {r['model']} | {r['chain']}: {r['note']} | | | | |")
            continue
        lines.append(f"| {r['model']} | {r['chain']} | {r['M_instructions']} | {r['h_instructions']} | "
                     f"{r['M_us']:.2f} | {r['h_us']:.2f} |")
        if "as_shipped" in r:
            lines.append(f"| {r['model']} | Franka Panda as shipped: {r['as_shipped']} | | | | |")
    return lines


def throw_table(d: dict) -> list[str]:
    lines = ["| experiment | actuator | Ipopt | throw distance [m] | v_TCP(t_f) [m/s] | MuJoCo rel. diff | solve [s] |"
             " run [s] |", "|---|---|---|---|---|---|---|---|"]
    for r in d["throw"]:
        mj = "skipped (rigid)" if r["mujoco_rel_diff"] is None else f"{r['mujoco_rel_diff']:.1e}"
        lines.append(f"| {r['experiment']} | {r['actuator']} | {r['status']} | {r['throw_distance']:.4f} | "
                     f"{r['v_tcp']:.4f} | {mj} | {r['solve_seconds']:.2f} | {r['run_seconds']:.1f} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    """The study from the command line (``--out DIR``, default build/spatial)."""
    from benchmarks.studies import measured

    args = sys.argv[1:] if argv is None else argv
    out = Path(args[args.index("--out") + 1]) if "--out" in args else Path("build/spatial")
    return measured.main(__doc__, "build/spatial", "spatial.json", lambda: study(out), argv=args)


if __name__ == "__main__":
    sys.exit(main())
