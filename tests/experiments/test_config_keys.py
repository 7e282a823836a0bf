"""Every key the loader accepts reaches the object that uses it (a key accepted, validated and then
dropped, as problem.min_duration once was, fails here). The table below must cover ``config.KEYS``."""

import math
import tomllib

import pytest

from bistiff.design import table as design_table
from bistiff.design.table import design_study, designed_system
from bistiff.experiments.config import KEYS, parse
from bistiff.hybrid.modes import Mode
from bistiff.robustness import spec as robustness_table
from bistiff.robustness.spec import RobustnessSpec, robustness_spec
from bistiff.simulate.inputs import Schedule
from tests.helpers.files import BASE
from tests.helpers.paths import URDF_EXAMPLES

URDF = URDF_EXAMPLES / "paper_arm.urdf"
SWITCH = Schedule.of((0.0, "SEA-DEC"), (0.1, "DEC-SEA"))  # a planned switch; its command leads it by the latency


def _minimal() -> dict:
    """The CLI tests' experiment file cut to what every case needs (its robot and horizon), so that each
    key's default is the objects' own."""
    full = tomllib.loads(BASE)
    return {"name": "t", "links": full["links"], "actuator": {"kind": "bsa"},
            "problem": {k: full["problem"][k] for k in ("t_f", "modes")}}


KIND_BASE = {
    "bsa": {},
    "sea": {"stiffness": 100.0},
    "vsa": {},
    "rigid": {},
}


def _data(kind="bsa"):
    d = _minimal()
    d["actuator"] = {"kind": kind, **KIND_BASE[kind]}
    if kind != "bsa":
        del d["problem"]["modes"]
    return d


def _set(d, table, key, value):
    if table == "":
        d[key] = value
    elif table == "links":
        d["links"][1][key] = value
    elif table.startswith("actuator."):
        d["actuator"][key] = value
    elif table == "simulate.friction":
        d.setdefault("simulate", {}).setdefault("friction", {})[key] = value
    else:
        d.setdefault(table, {})[key] = value
    return d


# (table, key) -> (value, what reaches the object; compared with ``expected``)
def _problem(exp):
    return exp.problem()


def _robustness_field(key):
    """Reads one field of the experiment's RobustnessSpec (its defaults without the table)."""
    return lambda e: getattr(robustness_spec(e) if "robustness" in e.source else RobustnessSpec(), key)


CASES = {
    ("", "name"): ("renamed", lambda e: e.name, "renamed"),
    ("", "description"): ("any text", lambda e: e.source["description"], "any text"),
    ("", "gravity"): (3.7, lambda e: e.system().chain_params.gravity, 3.7),
    ("", "robot"): None,  # table; its keys below
    ("robot", "preset"): ("paper", lambda e: e.chain.links[1].mass, 4.6),
    ("robot", "urdf"): (str(URDF), lambda e: e.chain.links[0].inertia, 0.0453),
    ("robot", "tcp_frame"): ("tcp", lambda e: e.chain.links[1].length, pytest.approx(0.34)),
    ("robot", "joints"): (["shoulder", "elbow"], lambda e: getattr(e.chain, "names", None), ("shoulder", "elbow")),
    ("robot", "locked"): ({"shoulder": 0.3}, lambda e: e.chain.n, 1),
    ("robot", "q0"): ([0.1, -0.2], lambda e: e.q0, (0.1, -0.2)),
    ("robot", "start"): ("equilibrium", lambda e: e.start, "equilibrium"),
    ("robot", "urdf_limits"): (["effort"], lambda e: _lim(e, "link_speed"), None),
    ("", "links"): None,
    ("links", "mass"): (7.5, lambda e: e.system().chain_params.links[1].mass, 7.5),
    ("links", "length"): (0.5, lambda e: e.system().chain_params.links[1].length, 0.5),
    ("links", "inertia"): (0.07, lambda e: e.system().chain_params.links[1].inertia, 0.07),
    ("links", "com"): (0.1, lambda e: e.system().chain_params.links[1].com_distance, 0.1),
    ("", "actuator"): None,
    ("", "problem"): None,
    ("", "method"): None,
    ("", "solver"): None,
    ("", "simulate"): None,
    ("", "limits"): None,
    ("limits", "clutch_torque"): (30.0, lambda e: (_lim(e, "brake_torque"), _lim(e, "coupling_torque")), (30.0, 30.0)),
    ("limits", "brake_torque"): (25.0, lambda e: _lim(e, "brake_torque"), 25.0),
    ("limits", "coupling_torque"): ([20.0, 40.0], lambda e: _lim(e, "coupling_torque"), (20.0, 40.0)),
    ("limits", "spring_torque"): (33.0, lambda e: _lim(e, "spring_torque"), 33.0),
    ("limits", "spring_energy"): (4.5, lambda e: _lim(e, "spring_energy"), 4.5),
    ("limits", "link_speed"): (12.0, lambda e: _lim(e, "link_speed"), 12.0),
    ("limits", "positive_work"): (8.5, lambda e: _lim(e, "positive_work"), 8.5),
    ("actuator.bsa", "kind"): ("bsa", lambda e: e.system().kind, "bsa"),
    ("actuator.bsa", "stiffness"): ([50.0, 70.0], lambda e: e.system().params.stiffness, (50.0, 70.0)),
    ("actuator.bsa", "spring_inertia"): (0.002, lambda e: e.system().params.spring_inertia, (0.002, 0.002)),
    ("actuator.bsa", "motor_velocity_max"): (3.0, lambda e: e.system().input_bounds()[1][0], 3.0),
    ("actuator.bsa", "motor_lag"): (0.004, lambda e: e.system().motor_lag, 0.004),
    ("actuator.bsa", "clutch_latency"): (0.003, lambda e: e.issued(SWITCH).times[1], 0.1 - 0.003),
    ("actuator.sea", "kind"): ("sea", lambda e: e.system().kind, "sea"),
    ("actuator.sea", "stiffness"): (40.0, lambda e: e.system().params.stiffness, (40.0, 40.0)),
    ("actuator.sea", "motor_velocity_max"): (3.0, lambda e: e.system().input_bounds()[1][0], 3.0),
    ("actuator.sea", "motor_lag"): (0.004, lambda e: e.system().motor_lag, 0.004),
    ("actuator.vsa", "kind"): ("vsa", lambda e: e.system().kind, "vsa"),
    ("actuator.vsa", "stiffness_min"): (5.0, lambda e: e.system().state_bounds()[0][2], 5.0),
    ("actuator.vsa", "stiffness_max"): (80.0, lambda e: e.system().state_bounds()[1][2], 80.0),
    ("actuator.vsa", "stiffness_rate_max"): (300.0, lambda e: e.system().input_bounds()[1][2], 300.0),
    ("actuator.vsa", "motor_velocity_max"): (3.0, lambda e: e.system().input_bounds()[1][0], 3.0),
    ("actuator.rigid", "kind"): ("rigid", lambda e: e.system().kind, "rigid"),
    ("actuator.rigid", "motor_velocity_max"): (3.0, lambda e: e.system().input_bounds()[1][0], 3.0),
    ("problem", "t_f"): (0.3, lambda e: _problem(e).t_f, 0.3),
    ("problem", "modes"): (["DEC-SEA", "SEA-SEA"], lambda e: _problem(e).modes,
                           (Mode.parse("DEC-SEA"), Mode.parse("SEA-SEA"))),
    ("problem", "objective"): ("min_effort", lambda e: _problem(e).objective.name, "min_effort"),
    ("problem", "target_speed"): (2.5, lambda e: _problem(e).objective.target_speed, 2.5),
    ("problem", "direction"): ([0.0, 2.0], lambda e: _problem(e).objective.direction, (0.0, 1.0)),
    ("problem", "multistart"): (True, lambda e: e.multistart, True),
    ("problem", "landing_height"): (-0.5, lambda e: _problem(e).objective.landing_height, -0.5),
    ("problem", "durations"): ([0.05, 0.15], lambda e: _problem(e).durations, (0.05, 0.15)),
    ("problem", "free_durations"): (False, lambda e: _problem(e).free_durations, False),
    ("problem", "min_duration"): (0.02, lambda e: _problem(e).min_duration, 0.02),
    ("problem", "t_f_bounds"): ([0.1, 0.4], lambda e: _problem(e).t_f_bounds, (0.1, 0.4)),
    ("problem", "state_bounds"): ({"q2": [-1.0, 1.0]}, lambda e: _problem(e).state_bounds, {"q2": (-1.0, 1.0)}),
    ("method", "degree"): (4, lambda e: e.method.degree, 4),
    ("method", "scheme"): ("radau", lambda e: e.method.scheme, "radau"),
    ("method", "intervals"): ([10, 6], lambda e: e.method.per_stage(2), (10, 6)),
    ("solver", "max_iter"): (77, lambda e: e.ipopt.as_dict()["ipopt.max_iter"], 77),
    ("solver", "tol"): (1e-6, lambda e: e.ipopt.as_dict()["ipopt.tol"], 1e-6),
    ("solver", "max_seconds"): (12.0, lambda e: e.ipopt.as_dict()["ipopt.max_cpu_time"], 12.0),
    ("simulate", "controls"): ("constant", lambda e: e.simulate.controls, "constant"),
    ("simulate", "constant"): ([1.0, 1.5], lambda e: e.simulate.constant, (1.0, 1.5)),
    ("simulate", "switch_times"): ([0.0, 0.1], lambda e: e.simulate.switch_times, (0.0, 0.1)),
    ("simulate", "x0"): ([0.1] * 8, lambda e: e.simulate.x0, (0.1,) * 8),
    ("simulate", "friction"): None,
    ("simulate.friction", "torque_max"): (25.0, lambda e: e.simulate.friction.clutch.torque_max, 25.0),
    ("simulate.friction", "t_separate"): (0.01, lambda e: e.simulate.friction.clutch.t_separate, 0.01),
    ("simulate.friction", "t_connect"): (0.03, lambda e: e.simulate.friction.clutch.t_connect, 0.03),
    ("simulate.friction", "advance"): (0.005, lambda e: e.simulate.friction.advance, 0.005),
    ("simulate.friction", "engage"): ("after_release", lambda e: e.simulate.friction.clutch.engage, "after_release"),
    ("", "design"): None,
    ("design", "stiffness"): ([30.0, 300.0], lambda e: _design_bound(e, "lnK2"), pytest.approx(math.log(300.0))),
    ("design", "spring_inertia"): ([1e-4, 1e-2], lambda e: designed_system(e).design.spring_inertia, (1e-4, 1e-2)),
    ("design", "horizons"): ([0.1, 0.3], lambda e: design_study(e).horizons, (0.1, 0.3)),
    ("design", "target_speed"): (2.5, lambda e: design_study(e).target_speed, 2.5),
    ("design", "pareto_points"): (5, lambda e: design_study(e).pareto_points, 5),
    ("", "robustness"): None,
    ("", "identify"): None,  # read by its study (bistiff.identify.spec), tested in tests/identify
    **{("robustness", k): (v, _robustness_field(k), v) for k, v in (
        ("mass", 0.1), ("inertia", 0.2), ("com", 0.05), ("stiffness", 0.15), ("spring_inertia", 0.25),
        ("x0_offset", 0.01), ("motor_lag", 0.01), ("noise", 0.001), ("delay", 0.002), ("clutch_latency", 0.003),
        ("clutch_jitter", 0.005), ("torque_max", 0.1), ("samples", 7), ("seed", 3), ("one_factor", False),
        ("oracle", False), ("lqr_r", 0.5), ("lqr_q_final", 3.0), ("mpc_period", 0.01), ("mpc_max_iter", 5),
        ("realtime", True), ("mpc_replan_in_ramps", False), ("mpc_estimate", True), ("mpc_compiled", True),
        ("lqr_hold_bounds", False))},
    ("robustness", "lqr_q"): ([1.0] * 10, _robustness_field("lqr_q"), (1.0,) * 10),
    ("robustness", "motor_start"): ("settled", _robustness_field("motor_start"), "settled"),
    ("robustness", "mpc_switch"): ("state", _robustness_field("mpc_switch"), "state"),
    ("robustness", "mpc_solver"): ("sqp", _robustness_field("mpc_solver"), "sqp"),
    ("robustness", "mpc_torque_noise"): (0.5, _robustness_field("mpc_torque_noise"), 0.5),
    ("robustness", "switch_lead"): (0.001, lambda e: (robustness_spec(e) if "robustness" in e.source
                                                      else RobustnessSpec()).lead(), 0.001),
    ("robustness", "controllers"): (["lqr_state", "open_loop"], _robustness_field("controllers"),
                                    ("open_loop", "lqr_state")),
}

# keys whose value only makes sense together with another one
COMPANIONS = {
    ("problem", "target_speed"): [("problem", "objective", "min_effort")],
    ("robot", "tcp_frame"): [("robot", "urdf", str(URDF))],
    ("robot", "joints"): [("robot", "urdf", str(URDF))],
    ("robot", "locked"): [("robot", "urdf", str(URDF)), ("problem", "modes", ["SEA", "DEC"])],
    ("robot", "urdf_limits"): [("robot", "urdf", str(URDF)), ("robot", "joints", ["shoulder", "elbow"])],
    ("problem", "direction"): [("problem", "objective", "max_tcp_velocity")],
    ("problem", "landing_height"): [("problem", "objective", "max_throw_distance")],
    ("problem", "free_durations"): [("problem", "durations", [0.05, 0.15])],
    ("robustness", "mpc_torque_noise"): [("robustness", "mpc_estimate", True)],
    ("simulate", "constant"): [("simulate", "controls", "constant")],
    ("simulate", "controls"): [("simulate", "constant", [1.0, 1.0])],
    ("problem", "objective"): [("problem", "target_speed", 2.5)],
    # a [design] table designs at least one parameter
    ("design", "stiffness"): [("design", "spring_inertia", [1e-4, 1e-2])],
    ("design", "spring_inertia"): [("design", "stiffness", [20.0, 400.0])],
    ("design", "horizons"): [("design", "stiffness", [20.0, 400.0])],
    ("design", "target_speed"): [("design", "stiffness", [20.0, 400.0])],
    ("design", "pareto_points"): [("design", "stiffness", [20.0, 400.0])],
}


def _design_bound(e, state):
    """The upper bound of a design state of the designed system (None if that parameter is not designed)."""
    s = designed_system(e)
    return dict(zip(s.state_names, s.state_bounds()[1], strict=True)).get(state)


def _lim(e, kind):
    """A limit as the OcpProblem holds it (None without a [limits] table)."""
    return getattr(_problem(e).limits, kind, None)


URDF_KEYS = {("robot", k) for k in ("preset", "urdf", "tcp_frame", "joints", "locked", "urdf_limits")}


def test_every_accepted_key_has_a_case():
    """The loader's keys and the studies' tables' keys (each study reads its own table)."""
    every = {**KEYS, "design": design_table.KEYS, "robustness": robustness_table.KEYS}
    accepted = {(table, key) for table, keys in every.items() for key in keys}
    assert accepted == set(CASES), accepted ^ set(CASES)


@pytest.mark.parametrize("table,key", sorted(k for k, v in CASES.items() if v is not None))
def test_key_reaches_its_object(table, key):
    value, read, expected = CASES[(table, key)]
    kind = table.split(".")[1] if table.startswith("actuator.") else "bsa"
    d = _set(_data(kind), table, key, value)
    if (table, key) in URDF_KEYS:
        del d["links"]
    for t, k, v in COMPANIONS.get((table, key), []):
        _set(d, t, k, v)
    got = read(parse(d))
    assert got == expected or (hasattr(got, "__len__") and tuple(got) == tuple(expected)), (got, expected)
    # and the default differs, so the value is what made the difference
    base_kind_data = _data(kind)
    if (table, key) in URDF_KEYS:
        del base_kind_data["links"]
    for t, k, v in COMPANIONS.get((table, key), []):
        _set(base_kind_data, t, k, v)
    if table == "simulate.friction":
        base_kind_data["simulate"] = {"friction": {}}
    if (table, key) not in {("actuator.bsa", "kind"), ("actuator.sea", "kind"), ("actuator.vsa", "kind"),
                            ("actuator.rigid", "kind"), ("robot", "preset"), ("robot", "urdf"),
                            ("robot", "tcp_frame"), ("", "description"),
                            ("simulate", "controls"), ("simulate", "constant"), ("problem", "objective"),
                            ("problem", "target_speed"), ("problem", "free_durations"), ("problem", "direction"),
                            ("robot", "locked")}:
        assert read(parse(base_kind_data)) != got
