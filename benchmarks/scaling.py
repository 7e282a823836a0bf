"""Growth on record (issue 15): solve() time and iterations against intervals per stage, links and stages,
and discover's time against the number of sequences; fitted exponents (log-log least squares).

Each point is one warm call (the transcription built and cached by a first call, which is not timed), so a
point is what a sweep of many solves pays per solve. Written into bench.json under ``scaling``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

import bistiff as b
from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem, solve

INTERVALS = (10, 20, 40, 80, 160)  # first stage; the second has half
LINKS = (1, 2, 3, 4)
STAGES: dict[int, tuple[Any, ...]] = {1: ("SEA-SEA",), 2: ("SEA-DEC", "DEC-SEA"), 3: ("DEC-DEC", "SEA-DEC", "DEC-SEA"),
          4: ("DEC-DEC", "SEA-DEC", "SEA-SEA", "DEC-SEA")}
STAGE_INTERVALS = 12  # per stage in the stage study (discover's default grid)
DISCOVER_LENGTHS = (1, 2, 3)


def _timed_solve(problem: OcpProblem, method: Collocation) -> dict:
    solve(problem, method, throw=False)  # build and cache
    t = time.perf_counter()
    r = solve(problem, method, throw=False)
    wall = time.perf_counter() - t
    return {"seconds": wall, "iterations": r.iterations, "status": r.status, "v_tcp": r.v_tcp,
            "seconds_per_iteration": wall / max(r.iterations, 1)}


def exponent(xs, ys) -> float:
    """Slope of log y against log x (least squares)."""
    return float(np.polyfit(np.log(np.asarray(xs, float)), np.log(np.asarray(ys, float)), 1)[0])


def _chain(n: int) -> b.ChainParams:
    """n links sharing the paper robot's 0.68 m reach and 9.6 kg (each 1/n of both), inertias about mid-link."""
    length, mass = 0.68 / n, 9.6 / n
    return b.ChainParams(links=tuple(b.LinkParams(mass=mass, length=length, inertia=mass * length ** 2 / 12)
                                     for _ in range(n)))


def _two_stage_modes(n: int) -> tuple[Any, ...]:
    """The paper's pattern on n joints: every spring but the last coupled, the last braked; then the first
    braked and the others coupled (one joint: braked, then coupled)."""
    if n == 1:
        return ("DEC", "SEA")
    return ("-".join(["SEA"] * (n - 1) + ["DEC"]), "-".join(["DEC"] + ["SEA"] * (n - 1)))


PANDA_JOINTS = ("panda_joint2", "panda_joint4", "panda_joint1", "panda_joint6", "panda_joint3", "panda_joint5",
                "panda_joint7")  # the order in which the joints growth study actuates them
PANDA_READY = {"panda_joint1": 0.0, "panda_joint2": -0.7854, "panda_joint3": 0.0, "panda_joint4": -2.3562,
               "panda_joint5": 0.0, "panda_joint6": 1.5708, "panda_joint7": 0.7854}


def joints_scaling(progress=print) -> dict:
    """Issue 31: the Panda (spatial, from its URDF) with 2..7 BSA joints, the others locked in the ready pose:
    one all-coupled stage from the equilibrium start, max TCP speed at 0.3 s, 30 intervals."""
    from bistiff.experiments.config import parse

    rows = []
    for k in range(2, 8):
        actuated = list(PANDA_JOINTS[:k])
        order = [j for j in PANDA_READY if j in actuated]  # the URDF's order
        locked = {j: v for j, v in PANDA_READY.items() if j not in actuated}
        exp = parse({"name": f"panda-{k}", "robot": {
            "urdf": "package://panda_description/urdf/panda.urdf", "tcp_frame": "panda_hand_tcp", "joints": order,
            "locked": {**locked, "panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
            "q0": [PANDA_READY[j] for j in order], "urdf_limits": ["position", "motor_velocity"]},
            "actuator": {"kind": "bsa"}, "problem": {"t_f": 0.3, "modes": ["-".join(["SEA"] * k)]},
            "method": {"intervals": 30}})
        rows.append({"joints": k, **_timed_solve(exp.problem(), exp.method)})
        progress(f"  scaling: Panda, {k} joints: {rows[-1]['seconds']:.2f} s")
    xs = [r["joints"] for r in rows]
    return {"rows": rows, "exponent_seconds": exponent(xs, [r["seconds"] for r in rows]),
            "exponent_seconds_per_iteration": exponent(xs, [r["seconds_per_iteration"] for r in rows])}


def scaling(progress=print) -> dict:
    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    out: dict = {}
    rows = []
    for N in INTERVALS:
        pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=STAGES[2])
        rows.append({"intervals": [N, N // 2], **_timed_solve(pr, Collocation(intervals=(N, N // 2)))})
        progress(f"  scaling: intervals {N}+{N // 2}: {rows[-1]['seconds']:.2f} s")
    out["intervals"] = {"rows": rows,
                        "exponent_seconds": exponent([r["intervals"][0] for r in rows], [r["seconds"] for r in rows]),
                        "exponent_seconds_per_iteration": exponent([r["intervals"][0] for r in rows],
                                                                   [r["seconds_per_iteration"] for r in rows])}
    rows = []
    for n in LINKS:
        system = b.BsaSystem(_chain(n), b.BsaParams(stiffness=(100.0,) * n, spring_inertia=(1e-3,) * n))
        pr = OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=_two_stage_modes(n))
        point = _timed_solve(pr, Collocation(intervals=(40, 20)))
        rows.append({"links": n, "modes": list(_two_stage_modes(n)), **point})
        progress(f"  scaling: {n} links: {rows[-1]['seconds']:.2f} s")
    out["links"] = {"rows": rows, "exponent_seconds": exponent(LINKS, [r["seconds"] for r in rows]),
                    "exponent_seconds_per_iteration": exponent(LINKS, [r["seconds_per_iteration"] for r in rows])}
    rows = []
    for k, modes in STAGES.items():
        pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=modes)
        rows.append({"stages": k, "modes": list(modes), **_timed_solve(pr, Collocation(intervals=STAGE_INTERVALS))})
        progress(f"  scaling: {k} stages: {rows[-1]['seconds']:.2f} s")
    out["stages"] = {"rows": rows, "exponent_seconds": exponent(list(STAGES), [r["seconds"] for r in rows])}
    out["joints"] = joints_scaling(progress)
    return out


def discover_scaling(tmp, progress=print) -> dict:
    """discover's wall time for L = 1, 2, 3 (4, 16, 52 sequences), 12 intervals per stage, local processes."""
    import tomllib

    from bistiff.discover import discover
    from bistiff.experiments.config import shipped_files

    data = tomllib.loads(shipped_files()["sim1"].read_text())
    rows = []
    for L in DISCOVER_LENGTHS:
        t = time.perf_counter()
        s = discover(data, tmp / f"discover-L{L}", max_length=L, intervals_per_stage=12, progress=lambda _m: None)
        rows.append({"max_length": L, "sequences": s["n_sequences"], "seconds": time.perf_counter() - t})
        progress(f"  scaling: discover L = {L}: {rows[-1]['seconds']:.1f} s")
    return {"rows": rows, "exponent_seconds": exponent([r["sequences"] for r in rows], [r["seconds"] for r in rows])}


def figure(table: dict, path) -> None:
    """Log-log growth figure of a ``scaling`` table (seconds and seconds per iteration)."""
    from matplotlib.figure import Figure

    kinds = [("intervals", "intervals in the first stage", lambda r: r["intervals"][0]),
             ("links", "links", lambda r: r["links"]), ("stages", "stages", lambda r: r["stages"]),
             ("joints", "Panda joints (spatial)", lambda r: r["joints"])]
    kinds = [k for k in kinds if k[0] in table]
    fig = Figure(figsize=(3.2 * len(kinds), 3.0), layout="constrained")
    for ax, (kind, label, x_of) in zip(fig.subplots(1, len(kinds), squeeze=False)[0], kinds, strict=True):
        rows = table[kind]["rows"]
        xs = [x_of(r) for r in rows]
        slope = table[kind]["exponent_seconds"]
        ax.loglog(xs, [r["seconds"] for r in rows], "o-", label=f"solve() [s], slope {slope:.2f}")
        ax.loglog(xs, [r["seconds_per_iteration"] for r in rows], "s--", label="per Ipopt iteration [s]")
        ax.set_xticks(xs, [str(x) for x in xs])
        ax.xaxis.set_minor_locator(__import__("matplotlib.ticker", fromlist=["NullLocator"]).NullLocator())
        ax.set_xlabel(label)
        ax.legend(fontsize=7)
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("bistiff solve(): growth (Sim. 1 robot and objective)", fontsize=9)
    fig.savefig(path, dpi=120)
