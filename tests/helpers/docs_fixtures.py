"""Small fixtures of every kind of file the docs' numbers are written from (``tools.docs.numbers.GENERATORS``).

Each is the smallest file of its kind that its tables read: the shapes of the real summaries, a few rows, numbers
chosen so that each one printed can be found in the table (``tests/test_docs_tools.py``).
"""

from __future__ import annotations

import json
from pathlib import Path

HORIZONS = (0.2, 0.4, 0.6)


def _versus(p5: float) -> dict:
    return {c: {"ratio_p5": p5, "ratio_p50": p5 + 0.01, "ratio_mean": p5 + 0.005, "success_rate": 1.0}
            for c in ("open_loop", "lqr_time", "lqr_state", "mpc")}


def _stats(mean: float) -> dict:
    return {"v_tcp_nominal": 3.1255, "v_tcp_mean": mean, "v_tcp_std": 0.0123, "v_tcp_p5": mean - 0.05,
            "v_tcp_p50": mean + 0.01, "v_tcp_p95": mean + 0.04, "success_rate": 0.75, "samples": 4}


STEPS = {"steps": 12, "step_failures": 0, "step_solve_ms": {"median": 8.6, "p99": 11.1, "max": 12.3},
         "step_iterations": {"median": 1.0, "max": 1}, "step_solvers": {"rti": 12}}


def robustness_summary() -> dict:
    ctrl = {c: _stats(3.0 + 0.01 * i) for i, c in enumerate(("open_loop", "lqr_time", "lqr_state"))}
    one = [{"factor": "mass", "error": e, "controller": c, "v_tcp": 3.1 + e} for e in (-0.2, 0.2)
           for c in ("open_loop", "lqr_time", "lqr_state", "mpc")]
    return {"provenance": {"git_revision": "abc1234"}, "spec": {"samples": 4, "seed": 7, "motor_start": "rest"},
            **ctrl, "mpc": {**_stats(3.05), **STEPS}, "oracle": {**_stats(3.1), "versus": _versus(0.975)},
            "friction": {**{c: _stats(2.3) for c in ("open_loop", "lqr_time", "lqr_state")},
                         "mpc": {**_stats(2.35), **STEPS}, "versus": _versus(0.75)},
            "one_factor": one}


def design_summary() -> dict:
    cells = [{"actuator": a, "task": task, "t_f": t, "value": v}
             for a, v in (("bsa_paper", 3.125), ("sea_fixed", 2.875)) for task in ("max_speed", "min_effort")
             for t in (0.2, 0.4)]
    return {"study": {"horizons": [0.2, 0.4]}, "actuator_map": cells,
            "sea_beats_bsa": [{"task": "min_effort", "t_f": 0.4, "by": 0.052}],
            "optimum": {"starts": [{"start": {"stiffness": [60.0, 120.0], "spring_inertia": [0.001, 0.002]},
                                    "status": "Solve_Succeeded", "v_tcp": 3.4567,
                                    "design": {"stiffness": [71.5, 133.2], "spring_inertia": [0.0011, 0.0023]}}]}}


def sim3_summary() -> dict:
    def plan(v: float) -> dict:
        return {"v_tcp_planned": v, "v_tcp_friction": v - 0.003, "max_clutch_torque": 29.9876,
                "replay_max_clutch_torque": 30.0012, "command_times": [0.1432], "solve_seconds": 4.5,
                "homotopy": [{"eps": 0.1, "status": "Solve_Succeeded", "iterations": 65, "v_tcp": 2.7213},
                             {"eps": 0.05, "status": "Maximum_Iterations_Exceeded", "iterations": 300,
                              "v_tcp": 0.5451}],
                "sweep": [{"advance_seconds": a / 1e3, "torque_max": 30.0, "v_tcp": 2.5 + a / 100}
                          for a in (-10.0, -5.0, 0.0, 5.0, 7.5, 10.0, 15.0)]}
    return {"plans": {"30": {"capacity_aware": plan(2.7654), "friction_optimized": plan(2.7518)}}}


def discovery() -> dict:
    def summary(v: float, n: int = 12) -> dict:
        best = {"effective_sequence": ["SEA-DEC", "DEC-SEA"], "v_tcp": v, "max_clutch_torque": 29.5,
                "replay_max_clutch_torque": 29.75}
        optima = [best, {"effective_sequence": ["DEC-DEC", "SEA-DEC", "DEC-SEA"], "v_tcp": v - 0.1}]
        return {"paper_sequence": {"v_tcp": v - 0.05}, "best": best, "n_distinct_optima": 2, "n_sequences": n,
                "enumeration_wall_seconds": 42.0, "optima": optima, "v_tcp": v - 0.2, "ipopt_status": "Solve_Succeeded",
                "contact_implicit": {"sequence": ["SEA-DEC", "DEC-SEA"], "seconds": 17.0,
                                     "polished": {"v_tcp": v + 0.01, "status": "Solve_Succeeded",
                                                  "replay_peaks": {k: [1.5, 2.5] for k in
                                                                   ("spring_energy", "brake_torque",
                                                                    "coupling_torque")}}}}
    studies = {}
    for t in HORIZONS:
        m = f"{round(1000 * t)}"
        for kind, v in (("ideal", 3.1 + t), ("30nm", 2.7 + t), ("four-stages", 3.0 + t)):
            studies[f"{kind}-{m}"] = {"summary": summary(v)}
    studies["grid40-200"] = {"summary": summary(3.2)}
    return {"studies": studies}


def limits() -> dict:
    return {"rows": [{"case": "clutch_torque = 30", "v_tcp": 2.7654, "replay_v_tcp": 2.7651, "measure": "brake_torque",
                      "peak": 30.0, "replay_peak": 30.0004, "rounds": 2}]}


def lqr() -> dict:
    return {"perturbation": {"mass": 0.1, "motor_lag": 0.005, "clutch_jitter": 0.002},
            "rows": [{"controller": "plan", "v_tcp": 3.125523, "v_tcp_perturbed": None},
                     {"controller": "LQR, time-triggered", "v_tcp": 3.125511, "v_tcp_perturbed": 2.9876}],
            "versus": {"samples": 4, "seed": 7, **{v: {c: {"ratio_p5": 0.9718 + 0.001 * i, "ratio_p50": 0.9926,
                                                          "ratio_mean": 0.991} for i, c in enumerate(
                ("open_loop", "lqr_time", "lqr_state"))} for v in ("shipped", "no_jitter", "no_lag", "every_input")}}}


def strategy() -> dict:
    return {"sim1": {"scan": [{"switch": 0.12, "v_tcp": 2.98}, {"switch": 0.16, "v_tcp": 3.12}]}}


def mujoco_convergence() -> dict:
    rows = [{"folder": "sim1", "plan": "bsa", "clutch": "ideal", "timestep": dt, "time_constant_steps": tc,
             "noslip_iterations": 0, "rel_diff": 1e-3 * dt / 1e-4, "wall_seconds": 0.5 / dt * 1e-4}
            for dt in (1e-4, 5e-5) for tc in (2.0, 10.0)]
    rows += [{"folder": "sim3", "plan": "paper", "clutch": "friction", "timestep": dt, "time_constant_steps": 2.0,
              "noslip_iterations": ns, "rel_diff": -3.4e-6 * (1 + ns), "wall_seconds": 1.25} for dt in (1e-4, 5e-5)
             for ns in (0, 20)]
    return {"timesteps": [1e-4, 5e-5], "rows": rows}


def spatial() -> dict:
    t = {"median_s": 0.25, "iterations": 19, "v_tcp": 3.1255234567}
    return {"sim1": {"before": t, "spatial": {**t, "median_s": 0.3}, "before_commit": "abc1234", "ratio": 1.2},
            "accuracy": [{"chain": "random, 3 joints", "M": 1.2e-15, "h": 3.4e-15, "tcp_velocity": 5.6e-16}],
            "functions": [{"model": "bistiff", "chain": "Panda", "M_instructions": 1234, "h_instructions": 2345,
                           "M_us": 1.25, "h_us": 2.5, "as_shipped": "7 joints"},
                          {"model": "adam", "chain": "Panda", "note": "not installed"}],
            "throw": [{"experiment": "throw.toml", "actuator": "bsa", "status": "Solve_Succeeded",
                       "throw_distance": 4.3210, "v_tcp": 5.4012, "mujoco_rel_diff": 1.2e-4, "solve_seconds": 3.25,
                       "run_seconds": 25.5},
                      {"experiment": "throw-rigid.toml", "actuator": "rigid", "status": "Solve_Succeeded",
                       "throw_distance": 3.2109, "v_tcp": 4.5012, "mujoco_rel_diff": None, "solve_seconds": 1.5,
                       "run_seconds": 12.5}]}


def mpc() -> dict:
    variant = {"oracle": {"versus": _versus(0.9756)}, "friction": {"versus": _versus(0.8123), "mpc": STEPS},
               "mpc": STEPS, "samples": 48, "solver": "rti", "wall_s": 158.2, "case_seconds": 301.0,
               "commit": "abc1234"}
    return {"shipped": variant}


def switch_timing() -> dict:
    return {"offsets_ms": [-2.0, 0.0, 2.0],
            "curves": [{"sample": -1, "jitter_ms": [], "ratio": [0.99, 1.0, 0.98]},
                       {"sample": 3, "jitter_ms": [1.5], "ratio": [0.97, 0.96, 0.95]}],
            "known": [{"sample": 3, "stiffness": [0.052, -0.031], "jitter_ms": [1.5], "nominal_model": 0.962,
                       "known_stiffness": 0.981}],
            "sensitivity": [{"error": "stiffness", "joint": 1, "0.05": {"dT1_ms": 0.42}, "-0.05": {"dT1_ms": -0.39}}]}


def mutate_score() -> dict:
    mod = {"module": "bistiff.simulate.stick_slip", "killed": 200, "survived": 5, "equivalent": 3, "timeout": 1,
           "no tests": 0, "not checked": 0, "score": 0.966, "score_without_equivalent": 0.985, "with_timeouts": 0.99}
    return {"modules": [mod], "total": {k: mod[k] for k in ("killed", "survived", "equivalent", "timeout",
                                                            "no tests", "not checked")},
            "score": 0.966, "score_without_equivalent": 0.985, "with_timeouts": 0.99,
            "equivalent_classes": {"dtype": "the dtype dropped where values are made float at once"},
            "classes": {"dtype": 2, "argued": 1, "open": 2}}


REPORT = """# bistiff report

## Simulation 1

| quantity | paper | bistiff |
|---|---|---|
| BSA v_TCP(t_f) [m/s] | 2.99 | 3.1255 |

## Equal energy (Simulation 1, like with like)

| budget [J] | BSA v_TCP [m/s] | VSA v_TCP [m/s] |
|---|---|---|
| 10.16 | 3.1255 | 3.2079 |

## Simulation 2

| t_f [s] | BSA effort |
|---|---|
| 0.2 | 0.2995 |

## Simulation 3

| M_max [Nm] | v_TCP [m/s] |
|---|---|
| 30 | 2.7518 |

## Design

| K [Nm/rad] | v_TCP [m/s] |
|---|---|
| 71.5 | 3.4567 |

## Assumptions

| assumption | value |
|---|---|
| K | 100 Nm/rad |
"""

IDENTIFY_EXAMPLE = {"truth": {"mass1": 5.25, "mass2": 4.462, "motor_lag": 0.006},
                    "summary": {"estimates": {"mass": [5.2498, 4.4620], "motor_lag": 0.0060},
                                "std": {"mass": [0.0005, 0.0002], "motor_lag": 1e-6},
                                "ci95": {"mass": [[5.2488, 5.2508], [4.4616, 4.4624]],
                                         "motor_lag": [0.005998, 0.006002]}}}

#: generator prefix (or full name) -> (fixture file name, its content)
FIXTURES: dict[str, tuple[str, object]] = {
    "bench.": ("bench.json", None),  # tests/data/docs/bench.json
    "control.tables": ("summary.json", robustness_summary()),
    "control.lqr": ("lqr.json", lqr()),
    "control.mpc_bench": ("mpc_bench.json", {"name": "sim1", "period": 0.005, "rate": 1000.0, "v_tcp": 3.12,
                                             "v_tcp_plan": 3.13, "steps": 2, "qp_paths": {"predicted": 1, "solver": 1},
                                             "compiled": True, "feedback_ms_steps": [0.05, 0.9],
                                             "feedback_ms": {"median": 0.05, "p99": 0.9, "max": 0.9},
                                             "prepare_ms": {"median": 3.0, "p99": 4.0, "max": 4.0},
                                             "provenance": {"git_revision": "abcdef0"}}),
    "control.lqr_versus": ("lqr.json", lqr()),
    "identify.": ("identify.json", {"example": IDENTIFY_EXAMPLE, "mujoco_example": IDENTIFY_EXAMPLE,
                                    "replan": {"plans": {name: {"v_planned": 3.1, "on_truth": 3.0,
                                                                "on_truth_mujoco": 3.0, "keeps": 0.99,
                                                                "on_truth_without_timing": 3.1}
                                                         for name in ("truth", "identified", "blind", "nominal")},
                                               "without_timing_optimum": 3.19, "blind_gap": 0.0096,
                                               "sweep": [{"scale": 1.0, "motor_lag": 0.006,
                                                          "clutch_latency": 0.0034, "optimum": 3.09, "blind": 3.06,
                                                          "gap": 0.0096}]}}),
    "shooting.": ("shooting.json", {"rows": [{"substeps": 2, "v_tcp": 3.1255233744, "rel_diff": -1.1e-8,
                                               "switch_diff": -1e-9, "iterations": 8, "seconds": 0.2}],
                                     "rti": {"compiled": {"prepare_median": 3.0, "prepare_p99": 4.0,
                                                          "feedback_median": 0.08, "feedback_p99": 0.5,
                                                          "step_median": 3.1, "step_p99": 4.2, "predicted": 39,
                                                          "steps": 40, "daqp_median": 1.0}},
                                     "hpipm": {"variables": 850, "stages": 61, "condensed_variables": 122,
                                               "hpipm_ms": 1.2, "hpipm_iterations": 5, "daqp_condensed_ms": 0.9,
                                               "predicted_ms": 0.05, "max_diff": 1e-7, "step_size": 1e-4}}),
    "sysid.": ("sysid.json", {**{k: {"errors": {n: 0.001 for n in ("mass1", "mass2", "stiffness1", "stiffness2")},
                                     "seconds": 2.0, "status": "converged"} for k in ("bistiff", "mujoco_sysid")}}),
    "design.": ("design-summary.json", design_summary()),
    "sim3.": ("sim3-summary.json", sim3_summary()),
    "discovery.": ("discovery.json", discovery()),
    "limits.": ("limits.json", limits()),
    "ocp.scan": ("strategy.json", strategy()),
    "mujoco.": ("convergence.json", mujoco_convergence()),
    "spatial.": ("spatial.json", spatial()),
    "mpc.": ("mpc.json", mpc()),
    "switch.": ("switch.json", switch_timing()),
    "mutate.": ("score.json", mutate_score()),
    "report.": ("report.md", REPORT),
}


def fixture_for(generator: str, folder: Path) -> Path:
    """The fixture file of ``generator``, written into ``folder``."""
    from tests.helpers.paths import ROOT

    key = next(k for k in FIXTURES if generator == k or (k.endswith(".") and generator.startswith(k)))
    name, content = FIXTURES[key]
    if content is None:
        return ROOT / "tests" / "data" / "docs" / name
    path = folder / name
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path
