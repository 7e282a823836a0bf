"""docs/ocp.md's evidence for the strategy of ``solve()``, measured again (no number of that section typed).

    .venv/bin/python -m benchmarks.studies.strategy --out build/strategy     # a few minutes

On Simulation 1 (the shipped ``sim1``): the scan's pinned-duration optima over the switching time (from a
solve's history), one Ipopt call with free durations from an equal split (``strategy="direct"``), the zero
guess, the free step from the pinned optimum with Ipopt's default barrier start and with bistiff's, the
free step with K = 120 Nm/rad without and with the trust region; and the four-stage sequence DEC-DEC ->
SEA-DEC -> SEA-SEA -> DEC-SEA solved by ``solve()`` alone on 12 and 40 intervals per stage. Writes
``strategy.json`` with the provenance, for ``tools/docs/numbers.py`` (``ocp.*`` tables and keys).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace

FOUR_STAGES = ("DEC-DEC", "SEA-DEC", "SEA-SEA", "DEC-SEA")


def _v(f: float) -> float:
    """The speed of Simulation 1's objective -v^2."""
    return math.sqrt(max(-f, 0.0))


def _call(r, tr) -> dict:
    return {"status": r.status, "iterations": r.iterations, "v_tcp": _v(r.f),
            "durations": [float(s.T) for s in tr.unpack(r.w)]}


def two_stage(stiffness: float | None = None) -> dict:
    import numpy as np

    from bistiff.experiments.config import shipped
    from bistiff.ocp import solve
    from bistiff.ocp.attempt import run, transcription
    from bistiff.ocp.guesses import rollout_guess

    exp = shipped("sim1")
    if stiffness is not None:
        bsa = exp.bsa_system().params
        exp = replace(exp, actuator=replace(bsa, stiffness=(stiffness,) * exp.chain.n))
    problem = exp.problem(exp.system())
    res = solve(problem, exp.method, exp.ipopt)
    out: dict = {"v_tcp": res.v_tcp, "durations": list(res.durations),
                 "scan": [{"switch": h["durations"][0], "v_tcp": _v(h["objective"]), "status": h["status"]}
                          for h in res.history if h["step"] == "scan"],
                 "free_steps": [{"iterations": h["iterations"], "status": h["status"]}
                                for h in res.history if h["step"] == "free durations"]}
    tr = transcription(problem, exp.method)
    pinned = next(h for h in res.history if h["step"] == "fixed durations")
    d0 = tuple(pinned["durations"])
    r_pinned = run(tr, exp.ipopt, problem, rollout_guess(tr, problem, d0), durations=d0)
    out["pinned"] = _call(r_pinned, tr)
    out["free_unbounded"] = _call(run(tr, exp.ipopt, problem, r_pinned.w), tr)  # no trust region
    out["free_default_mu"] = _call(run(tr, replace(exp.ipopt, mu_init=0.1), problem, r_pinned.w, durations=d0,
                                       window=0.25), tr)
    out["free_bistiff_mu"] = _call(run(tr, exp.ipopt, problem, r_pinned.w, durations=d0, window=0.25), tr)
    if stiffness is None:
        direct = solve(problem, exp.method, exp.ipopt, strategy="direct", throw=False)
        out["direct"] = {"status": direct.status, "iterations": direct.iterations, "v_tcp": direct.v_tcp,
                         "durations": list(direct.durations)}
        zero = run(tr, exp.ipopt, problem, np.zeros(tr.nw), durations=(0.1, 0.1))
        out["zero_guess"] = _call(zero, tr)
    return out


def four_stages() -> dict:
    from bistiff.experiments.config import shipped
    from bistiff.hybrid.modes import Mode
    from bistiff.ocp import Collocation, solve

    exp = shipped("sim1")
    system = exp.system()
    modes = tuple(Mode.parse(m, system.n) for m in FOUR_STAGES)
    out = {}
    for n in (12, 40):
        problem = replace(exp.problem(system), modes=modes)
        t0 = time.perf_counter()
        res = solve(problem, Collocation(intervals=n), exp.ipopt, throw=False)
        steps = [h["step"] for h in res.history]
        out[str(n)] = {"v_tcp": res.v_tcp, "status": res.status, "durations": list(res.durations),
                       "durations_optimised": res.durations_optimised, "seconds": time.perf_counter() - t0,
                       "scan_solves": steps.count("scan"), "free_solves": steps.count("free durations"),
                       "retries": sum(1 for h in res.history if h.get("retry"))}
        print(f"four stages, {n} intervals: {res.v_tcp:.4f} m/s", file=sys.stderr, flush=True)
    return out


def evidence() -> dict:
    """Every measurement of the module docstring (``strategy.json`` without its provenance)."""
    return {"sim1": two_stage(), "sim1_k120": two_stage(120.0), "four_stages": four_stages()}


def scan_table(d: dict) -> str:
    """The scan's pinned optima over the switching time, indented into docs/ocp.md's numbered list."""
    scan = d["sim1"]["scan"]
    return "\n".join("   " + line for line in ["| T_p [s] | " + " | ".join(f"{s['switch']:.2f}" for s in scan) + " |",
                      "|---|" + "---|" * len(scan),
                      "| v_TCP [m/s] | " + " | ".join(f"{s['v_tcp']:.2f}" for s in scan) + " |"]) + "\n   "


def main(argv: list[str] | None = None) -> int:
    """The study from the command line (``--out DIR``)."""
    from benchmarks.studies import measured

    return measured.main(__doc__, "build/strategy", "strategy.json", evidence, argv=argv)


if __name__ == "__main__":
    sys.exit(main())
