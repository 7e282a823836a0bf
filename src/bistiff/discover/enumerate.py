"""Mode sequences and one solve per sequence, as a pure function of plain data (picklable, for workers).

Every sequence of up to L modes with no mode repeated back to back: for two joints (4 modes) that is
4 + 12 + 36 + 108 = 160 sequences for L = 4. Each is solved as a multi-stage problem with free stage
durations (``bistiff.ocp.solve``, strategy "auto"). A stage whose duration collapses to (near) the lower
bound contributes nothing: such a solution is the solution of the shorter sequence without that stage,
so ``effective_sequence`` drops collapsed stages and merges the neighbours that then repeat.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from bistiff.engine.cases import Case, guarded, worker_cache
from bistiff.errors import ConfigError
from bistiff.hybrid.modes import all_modes

__all__ = ["sequences", "CaseSpec", "solve_case", "effective_sequence", "distinct_optima"]


def sequences(n_joints: int, max_length: int) -> list[tuple[str, ...]]:
    """All mode sequences of length 1..max_length without a mode repeated back to back."""
    modes = [m.name for m in all_modes(n_joints)]
    out: list[tuple[str, ...]] = []
    for length in range(1, max_length + 1):
        for seq in itertools.product(modes, repeat=length):
            if all(a != b for a, b in zip(seq, seq[1:], strict=False)):
                out.append(seq)
    return out


@dataclass(frozen=True)
class CaseSpec(Case):
    """Everything a worker needs: the experiment's data (its parsed source), a sequence, a grid per stage."""

    experiment: dict  # the experiment's data (``Experiment.source``: paths resolved)
    sequence: tuple[str, ...]
    intervals_per_stage: int

    def inputs(self) -> dict:
        """The experiment, the sequence and the grid: the key of this case's file.

        ``held``: the plans of cases solved since the limits hold on their replays (a case solved before that is
        solved again).
        """
        return {"experiment": self.experiment, "sequence": list(self.sequence),
                "intervals": self.intervals_per_stage, "held": "replay"}

    def label(self) -> dict:
        """The sequence and its length."""
        return {"sequence": list(self.sequence), "length": len(self.sequence)}


def _experiment(data: dict):
    from bistiff.experiments.config import parse

    def build():
        exp = parse(data)
        return exp, exp.system()

    return worker_cache("discover.experiment", data, build)


def solve_case(spec: CaseSpec) -> dict:
    """Solve one sequence; returns a plain-data row (a solver failure is a status, never an exception)."""

    def body(row: dict) -> None:
        from dataclasses import replace

        from bistiff.ocp.problem import Collocation
        from bistiff.ocp.solve import solve
        from bistiff.ocp.tighten import hold_on_replay, replay_peaks

        exp, system = _experiment(spec.experiment)
        exp = replace(exp, modes=tuple(_parse_modes(spec.sequence, system.n)), durations=None, free_durations=True)
        method = Collocation(degree=exp.method.degree, scheme=exp.method.scheme, intervals=spec.intervals_per_stage)
        try:
            problem = exp.problem(system)
        except ConfigError as exc:  # a first stage that cannot hold the start (bistiff.experiments.start)
            if not str(exc).startswith('robot.start = "equilibrium"'):
                raise
            row.update({"status": f"refused: {exc}", "success": False})
            return
        if exp.multistart:  # from every pattern of motor directions, as ``run``
            from bistiff.ocp.directions import solve_directions

            res = solve_directions(problem, method, exp.ipopt).best
        else:
            res = solve(problem, method, exp.ipopt, throw=False)
        rounds = 0
        if res.success and problem.limits is not None:  # the limits hold on the replay, not only at the points
            held = hold_on_replay(problem, method, exp.ipopt, res)
            res, rounds = held.result, len(held.rounds)
            row["replay_peaks"] = replay_peaks(system, held.replay)
        row.update({"status": res.status, "success": res.success, "objective": res.objective, "limit_rounds": rounds,
                    "v_tcp": res.v_tcp, "effort": res.effort, "iterations": res.iterations,
                    "solve_seconds": res.solve_seconds, "durations": list(res.durations),
                    "switch_times": list(res.switch_times),
                    "effective_sequence": list(effective_sequence(spec.sequence, res.durations,
                                                                  2 * exp.problem(system).min_duration)),
                    "max_clutch_torque": res.max_clutch_torque,
                    "controls": res.control_rows(), "x0": res.x0.tolist()})

    return guarded(spec, body, intervals_per_stage=spec.intervals_per_stage)


def _parse_modes(seq, n):
    from bistiff.hybrid.modes import Mode

    return [Mode.parse(m, n) for m in seq]


def effective_sequence(seq, durations, collapse: float) -> tuple[str, ...]:
    """The sequence without stages shorter than ``collapse`` seconds, repeats merged."""
    out: list[str] = []
    for m, d in zip(seq, durations, strict=True):
        if d >= collapse and (not out or out[-1] != m):
            out.append(m)
    return tuple(out) or (seq[int(max(range(len(seq)), key=lambda i: durations[i]))],)


def distinct_optima(rows: list[dict], rel_tol: float = 1e-4) -> list[dict]:
    """Successful rows grouped by effective sequence and objective (to ``rel_tol``).

    One per optimum, the best first, with how many enumerated sequences reached it.
    """
    groups: list[dict] = []
    for r in sorted((r for r in rows if r.get("success")), key=lambda r: r["objective"]):
        for g in groups:
            if g["effective_sequence"] == r["effective_sequence"] and \
                    abs(g["objective"] - r["objective"]) <= rel_tol * max(1.0, abs(g["objective"])):
                g["count"] += 1
                g["members"].append(r["sequence"])
                break
        else:
            keep = ("effective_sequence", "objective", "v_tcp", "effort", "durations", "sequence")
            groups.append({**{k: r[k] for k in keep}, "max_clutch_torque": r.get("max_clutch_torque"),
                           **({"replay_peaks": r["replay_peaks"]} if "replay_peaks" in r else {}),
                           "count": 1, "members": [r["sequence"]]})
    return groups



