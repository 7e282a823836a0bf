"""``[actuator] motor_lag`` and ``clutch_latency``: the plan is made for the plant as it is.

The lagged motor velocity is a state from rest; each clutch command is issued a latency before its switch, and
controls.csv, trajectory.csv and plans.json hold the commands as issued, so ``simulate`` and MuJoCo, given them
back, make the same motion.
"""

import csv
import json

import numpy as np
import pytest

from bistiff.cli import main
from bistiff.experiments.config import ConfigError, loads, shipped_files
from bistiff.ocp.solve import solve
from bistiff.simulate.export import load_trajectory
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Schedule, load_controls_csv
from tests.helpers.paths import EXAMPLES

LAG, LATENCY = 0.005, 0.003


def _text(lag=LAG, latency=LATENCY, extra="") -> str:
    text = shipped_files()["sim1"].read_text().replace("intervals = [40, 20]", "intervals = [12, 6]")
    timing = (f"\nmotor_lag = {lag!r}" if lag is not None else "") + \
        (f"\nclutch_latency = {latency!r}" if latency is not None else "")
    return text.replace("motor_velocity_max = 2.0 # rad/s", "motor_velocity_max = 2.0" + timing) + extra


@pytest.fixture(scope="module")
def lagged_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("timing")
    (d / "lag.toml").write_text(_text())
    assert main(["run", str(d / "lag.toml"), "--out", str(d / "run")]) == 0
    return d, json.loads((d / "run" / "summary.json").read_text())


def test_the_commands_lead_the_switch_by_the_latency(lagged_run):
    d, s = lagged_run
    assert s["motor_lag"] == LAG and s["clutch_latency"] == LATENCY
    switch = s["switch_times"][0]
    controls, commands = load_controls_csv(d / "run" / "controls.csv")
    assert commands is not None and len(commands.entries) == 2
    planned = s["clutch_commands"]
    assert planned[1][0] == pytest.approx(switch - LATENCY, abs=1e-12)
    assert commands.times[1] == pytest.approx(planned[1][0], abs=1e-12)
    plans = json.loads((d / "run" / "plans.json").read_text())["plans"][0]
    assert plans["schedule"] == planned
    # the switch the plan made is the latency after the command (the replay's mode column)
    with (d / "run" / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["t"]) for r in rows])
    first_dec = t[[r["mode"] == "DEC-SEA" for r in rows]][0]
    issued = t[[r["clutch1"] == "DEC" for r in rows]][0]
    assert first_dec - issued == pytest.approx(LATENCY, abs=1e-12)
    assert issued == pytest.approx(commands.times[1], abs=1e-12)
    assert first_dec == pytest.approx(switch, abs=1e-12)
    # the lagged motor starts at rest and follows its command
    assert float(rows[0]["dtheta1"]) == 0.0 and float(rows[0]["u1"]) != 0.0


def test_simulate_and_mujoco_make_the_plan_from_its_files(lagged_run):
    d, s = lagged_run
    v = s["replay_v_tcp"]
    assert s["mujoco"]["rel_diff"] == pytest.approx(0.0, abs=1e-4)
    for name in ("controls.csv", "trajectory.csv"):
        (d / f"sim_{name}.toml").write_text(_text(extra=f'\n[simulate]\ncontrols = "run/{name}"\n'))
        assert main(["simulate", str(d / f"sim_{name}.toml"), "--out", str(d / f"sim_{name}"), "--no-mujoco"]) == 0
        again = json.loads((d / f"sim_{name}" / "summary.json").read_text())
        assert again["v_tcp"] == pytest.approx(v, rel=1e-8), name
        assert again["clutch_commands"] == s["clutch_commands"]
    # a trajectory file's clutch columns are the commands: its schedule is the issued one
    _, commands = load_trajectory(d / "run" / "trajectory.csv")
    assert commands is not None and commands.times[1] == pytest.approx(s["clutch_commands"][1][0], abs=1e-12)


def test_the_plan_made_for_the_lag_beats_the_blind_plan_on_the_lagged_plant():
    """Planning for the lag and the latency pays on the plant that has them; the blind plan loses more there."""
    aware = loads(_text())
    blind = loads(_text(lag=None, latency=None))
    res_a = solve(aware.problem(), aware.method, aware.ipopt)
    res_b = solve(blind.problem(), blind.method, blind.ipopt)
    plant = aware.system()
    x0 = plant.rest_state()
    # the blind plan's commands as the lagged plant gets them: its switch a latency late
    v_blind = simulate(plant, x0, res_b.controls(), res_b.schedule().shifted(LATENCY)).final("v_tcp")
    v_aware = simulate(plant, x0, res_a.controls(), res_a.schedule()).final("v_tcp")
    assert v_aware == pytest.approx(res_a.v_tcp, rel=1e-6)
    assert v_aware > v_blind + 0.01
    assert res_b.v_tcp > v_aware  # the ideal plant is faster than the lagged one


def test_bad_timing_is_one_line():
    with pytest.raises(ConfigError, match="actuator.motor_lag"):
        loads(_text(lag=-0.001))
    with pytest.raises(ConfigError, match="actuator.clutch_latency"):
        loads(_text(latency=0.5))  # longer than the horizon
    sea = shipped_files()["sim1"].read_text().replace('kind = "bsa"', 'kind = "sea"')
    with pytest.raises(ConfigError, match="clutch_latency"):
        loads(sea.replace("spring_inertia = 0.001   # kg m^2 (Table III)", "clutch_latency = 0.002")
              .replace('modes = ["SEA-DEC", "DEC-SEA"]', ""))
    exp = loads(_text(latency=0.05))
    with pytest.raises(ConfigError, match="clutch_latency = 0.05 s: the first switch"):
        exp.issued(Schedule.of((0.0, "SEA-DEC"), (0.04, "DEC-SEA")))


def test_friction_clutches_take_the_lag_as_the_ideal_model_does(lagged_run):
    """Until the first clutch command the friction clutches stick: the lagged motion is the ideal model's."""
    d, s = lagged_run
    (d / "fr.toml").write_text(_text(extra='\n[simulate]\ncontrols = "run/controls.csv"\n'
                                           '[simulate.friction]\ntorque_max = 1000.0\n'))
    assert main(["simulate", str(d / "fr.toml"), "--out", str(d / "fr"), "--no-mujoco"]) == 0
    fr = json.loads((d / "fr" / "summary.json").read_text())
    assert fr["v_tcp_ideal"] == pytest.approx(s["replay_v_tcp"], rel=1e-8)
    assert fr["clutch_commands"] == s["clutch_commands"]
    with (d / "fr" / "states.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    with (d / "run" / "states.csv").open() as fh:
        ideal = list(csv.DictReader(fh))
    t_f = np.array([float(r["t"]) for r in rows])
    t_i = np.array([float(r["t"]) for r in ideal])
    common = [t for t in np.intersect1d(t_f, t_i) if 0 < t < s["clutch_commands"][1][0]]
    assert len(common) > 5  # the control grid's times, in both
    for name in ("q1", "q2", "theta1", "psi1", "dq1"):
        a = np.array([float(rows[int(np.flatnonzero(t_f == t)[-1])][name]) for t in common])
        b = np.array([float(ideal[int(np.flatnonzero(t_i == t)[-1])][name]) for t in common])
        assert np.abs(a - b).max() < 1e-8, name


ZERO = ("mass", "inertia", "com", "stiffness", "spring_inertia", "clutch_jitter")


def _robustness(tmp_path, name, text, **table):
    """The robustness study of ``text`` on one sample, every controller, the table's errors ``table`` only."""
    import tomllib

    from bistiff.robustness.run import robustness

    data = tomllib.loads(text)
    data["robustness"] = {**{k: 0.0 for k in ZERO}, "samples": 1, "one_factor": False,
                          "controllers": ["open_loop", "lqr_time", "lqr_state", "mpc"], **table}
    return robustness(data, tmp_path / name, workers=1, progress=lambda _m: None)


def test_the_robustness_study_plans_for_the_declared_lag_and_latency(tmp_path):
    """With [actuator] motor_lag and clutch_latency the study's plan is made for them and its plant has them: on the
    plant as declared (no other error) every controller makes the plan's motion and the bound is the plan; the plan
    blind to them, on the same plant, is slower and its bound the same."""
    s = _robustness(tmp_path, "aware", _text(lag=0.01))
    assert s["planned_for"] == {"motor_lag": 0.01, "clutch_latency": LATENCY}
    assert s["spec"]["motor_lag"] == 0.01 and s["spec"]["clutch_latency"] == LATENCY  # the plant as declared
    assert s["switch_lead_s"] == pytest.approx(LATENCY)  # each command the latency early
    nominal = s["open_loop"]["v_tcp_nominal"]
    for c in ("open_loop", "lqr_time", "mpc"):
        assert s[c]["v_tcp_mean"] == pytest.approx(nominal, rel=1e-6), c
    # the state trigger switches within dt / 20 of the guard's crossing (``closed_loop.FINE``): the identity's goal
    assert s["lqr_state"]["v_tcp_mean"] == pytest.approx(nominal, rel=1e-4)
    assert s["oracle"]["v_tcp_mean"] == pytest.approx(nominal, rel=1e-6)
    blind = _robustness(tmp_path, "blind", _text(lag=None, latency=None), motor_lag=0.01, clutch_latency=LATENCY)
    assert blind["planned_for"] == {"motor_lag": 0.0, "clutch_latency": 0.0}
    # on the same plant the blind plan (its switches led by the latency all the same: "auto") is slower, by little
    # (the lag's share: docs/identify.md's sweep), and the bound is the plan made for the plant
    assert blind["open_loop"]["v_tcp_mean"] < s["open_loop"]["v_tcp_mean"] * (1 - 1e-4)
    assert blind["oracle"]["v_tcp_mean"] == pytest.approx(nominal, rel=1e-4)  # the same plant's bound


@pytest.mark.parametrize("table, message", [
    ('motor_start = "settled"', "robustness.motor_start = 'settled': the plan for actuator.motor_lag starts"),
    ('mpc_estimate = true\ncontrollers = ["mpc"]', "robustness.mpc_estimate: the estimating MPC has no motor-lag"),
])
def test_the_robustness_study_refuses_what_the_declared_lag_cannot_have(table, message):
    from bistiff.robustness.spec import robustness_spec

    with pytest.raises(ConfigError, match=message.replace("(", "\\(")):
        robustness_spec(loads(_text(extra=f"\n[robustness]\nmass = 0.1\n{table}\n")))


ONE_LINK = (EXAMPLES / "one_link_bsa.toml").read_text().split("[simulate]")[0].replace(
    "spring_inertia = 0.001", f"spring_inertia = 0.001\nmotor_lag = {LAG!r}\nclutch_latency = {LATENCY!r}")


def _issued_ahead(folder, controls_csv, switch_times):
    """The controls file's clutch commands: each the latency before its planned switch."""
    _, commands = load_controls_csv(folder / controls_csv)
    assert commands is not None and len(commands.times) == len(switch_times) + 1
    assert np.allclose(np.asarray(commands.times[1:]) + LATENCY, switch_times, atol=1e-12)
    return commands


def test_the_design_study_plans_for_the_lag_and_the_latency(tmp_path):
    """The co-design's optimum is made for the lagged motor and the late clutch: its file replays to its speed."""
    from tests.helpers.round_trip import assert_round_trip

    (tmp_path / "d.toml").write_text(ONE_LINK + "\n[limits]\nclutch_torque = 10.0\n\n[design]\n"
                                     "stiffness = [20.0, 400.0]\nspring_inertia = [1e-4, 1e-2]\nhorizons = [0.2]\n"
                                     "pareto_points = 2\n")
    assert main(["design", str(tmp_path / "d.toml"), "--out", str(tmp_path / "out"), "--workers", "2"]) == 0
    d = tmp_path / "out" / "design"
    s = json.loads((d / "summary.json").read_text())
    o = s["optimum"]
    assert s["motor_lag"] == LAG and s["clutch_latency"] == LATENCY
    assert s["study"]["ideal_motor_series"] == ["vsa", "rigid"]  # no lag state: said, not hidden
    # the replay on the lagged system is the plan's own speed: the plan was made for that plant
    assert o["ipopt_status"] == "Solve_Succeeded" and o["replay_rel_error"] < 1e-6
    plan = json.loads((d / "plans.json").read_text())["plans"][0]
    switch = [t for t, _ in plan["schedule"][1:]]
    commands = _issued_ahead(d, "optimum_controls.csv", [t + LATENCY for t in switch])
    assert [[t, m.name] for t, m in commands.entries] == plan["schedule"] == s["clutch_commands"]
    assert_round_trip(d, tmp_path / "back", rel=1e-6)  # `simulate` of the file, latency and lag declared


def test_discovery_plans_for_the_lag_and_the_latency(tmp_path):
    from bistiff.discover.run import discover
    from tests.helpers.round_trip import assert_round_trip

    exp = loads(ONE_LINK)
    s = discover(exp, tmp_path / "d", max_length=2, intervals_per_stage=6, workers=2)
    assert s["motor_lag"] == LAG and s["clutch_latency"] == LATENCY
    best = s["best"]
    assert s["n_solved"] == s["n_sequences"] and best["sequence"] == ["DEC", "SEA"]  # wind, then release
    assert best["durations"][0] >= LATENCY - 1e-9  # the first switch's command issued at t >= 0
    plan = json.loads((tmp_path / "d" / "plans.json").read_text())["plans"][0]
    _issued_ahead(tmp_path / "d", plan["controls_csv"], np.cumsum(best["durations"])[:-1])
    assert_round_trip(tmp_path / "d", tmp_path / "back", rel=1e-6)


@pytest.mark.parametrize("transcription", ["collocation", "shooting"])
def test_a_latency_longer_than_the_first_stage_holds_the_first_switch_back(transcription):
    """The first stage lasts at least the latency: the first switch's command is issued within the motion."""
    from bistiff.ocp.shooting import Shooting

    exp = loads(ONE_LINK.replace(f"clutch_latency = {LATENCY!r}", ""))
    free = solve(exp.problem(), exp.method, exp.ipopt)
    held = exp.problem(first_stage_min=free.durations[0] + 0.02)
    if transcription == "shooting":
        lo, _ = Shooting(held, exp.intervals()).bounds()
        assert lo[0] == pytest.approx(free.durations[0] + 0.02) and lo[1] == held.min_duration
        return
    res = solve(held, exp.method, exp.ipopt)
    # on its bound to Ipopt's bound relaxation (1e-8 per step length, 12 of them)
    assert res.success and res.durations[0] == pytest.approx(free.durations[0] + 0.02, abs=2e-7)
    assert res.v_tcp < free.v_tcp
    with pytest.raises(ValueError, match="problem.durations\\[0\\] = 0.01 s: the first stage must last"):
        exp.problem(first_stage_min=0.02, durations=(0.01, 0.19), free_durations=False)
    with pytest.raises(ValueError, match="first_stage_min = 0.2 s: 2 stages do not fit"):
        exp.problem(first_stage_min=0.2)
    # an MPC's remaining problem has no such bound: its controller leads its commands itself
    rest = held.from_stage(1, t_f=0.1)
    assert rest.first_stage_min == 0.0 and rest.modes == held.modes[1:] and rest.free_durations
