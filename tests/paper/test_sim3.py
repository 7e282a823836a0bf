"""Simulation 3 end to end (quick sweep): contract keys, physics of the result, figures."""

import pytest

from tests.helpers.runs import reproduce_quick


@pytest.fixture(scope="module")
def sim3_summary(tmp_path_factory):
    return reproduce_quick("sim3", tmp_path_factory)


def test_contract_keys(sim3_summary):
    _, s = sim3_summary
    for key in ("v_tcp", "v_tcp_ideal", "ratio", "advance_seconds", "friction_loss", "modes_visited"):
        assert key in s, key
    assert s["advance_seconds"] == 0.01
    assert s["ratio"] == pytest.approx(s["v_tcp"] / s["v_tcp_ideal"])


def test_friction_physics(sim3_summary):
    _, s = sim3_summary
    assert 0.5 < s["ratio"] < 1.0  # friction costs speed, but the launch still works
    assert s["friction_loss"] > 0
    assert s["energy_balance_error"] < 1e-6
    # a 30 Nm brake cannot hold more than M^2 / (2K) = 4.5 J of static spring energy: E_p2 stays below 5 J
    assert s["E_p2_max"] < 5.0 < s["E_p2_max_ideal"]
    seq = [m["mode"] for m in s["modes_visited"]]
    assert seq[0] == "{B,C}" and seq[-1] == "{A,D}"
    assert s["modes_visited"][0]["table_ii"] == 8 and s["modes_visited"][-1]["table_ii"] == 7
    times = [m["t_start"] for m in s["modes_visited"]]
    assert times == sorted(times)


def test_figures(sim3_summary):
    d, s = sim3_summary
    for stem in ("fig13_friction", "fig14_transitions", "sweep_heatmap"):
        assert (d / f"{stem}.png").stat().st_size > 5000
        assert (d / f"{stem}.pdf").exists()
    assert len(s["sweep"]) == 4


def test_both_ramp_readings(sim3_summary):
    """When an engaging clutch's ramp starts is ambiguous in the paper: both readings run, the default is the
    one the paper's 2.7 m/s supports; the other loses most of the launch (measured 0.717 m/s; a pin)."""
    _, s = sim3_summary
    r = s["engage_readings"]
    assert s["engage"] == "with_release" and r["with_release"] == s["v_tcp"]
    assert r["with_release"] == pytest.approx(2.7, abs=0.05)  # the paper's number
    assert r["after_release"] == pytest.approx(0.7167, abs=1e-3)  # regression pin of the other reading


def test_capacity_aware_and_friction_optimised_plans(sim3_summary):
    """Issue 12's rows at M_max = 30 Nm (the quick run has only 30): the capacity-aware ideal plan holds its
    limit; the plan optimised through the frictional model is confirmed by the event-driven simulator and
    beats both the paper's plan and the capacity-aware plan replayed on the same clutches."""
    from dataclasses import replace

    from bistiff.actuators.friction import FrictionModel
    from bistiff.experiments.config import shipped
    from bistiff.nlp.attempt import ACCEPTABLE
    from bistiff.simulate.clutch_commands import ClutchCommands
    from bistiff.simulate.friction import simulate_friction
    from bistiff.simulate.inputs import load_controls_csv

    d, s = sim3_summary
    cap, fo = s["plans"]["30"]["capacity_aware"], s["plans"]["30"]["friction_optimized"]
    for row in (cap, fo):
        for key in ("v_tcp_planned", "v_tcp_friction", "max_clutch_torque", "ipopt_status", "solve_seconds",
                    "t_separate", "t_connect", "torque_max"):
            assert key in row, key
        assert row["ipopt_status"] in ACCEPTABLE
        assert row["torque_max"] == 30.0
    assert cap["max_clutch_torque"] <= 30.0 + 1e-6  # achieved 30.0000003
    # issue 28, item 2: the peak on the replayed motion beside the collocation peak, and the limit held there
    # (the capacity-aware ideal replay reached 30.0046 Nm between points: within RTOL, no re-solve needed)
    assert 30.0 * (1 - 1e-3) < cap["replay_max_clutch_torque"] <= 30.0 * (1 + 1e-3)
    assert cap["replay_max_clutch_torque"] >= cap["max_clutch_torque"] - 1e-9  # the points are on the replay
    assert "limit_rounds" in cap
    # the friction-optimised plan's judged peak: the event-driven simulator's transmitted torques, <= M (item 1)
    assert 29.0 < fo["replay_max_clutch_torque"] <= 30.0 * (1 + 1e-6)
    assert fo["max_clutch_torque"] <= 30.0 * (1 + 1e-12)  # |M tanh(g / eps)| <= M
    # the judge: within 1 % of the optimiser's prediction (achieved 0.4 %)
    assert abs(fo["v_tcp_friction"] - fo["v_tcp_planned"]) <= 0.01 * fo["v_tcp_planned"]
    # measured: 2.73 m/s against 2.58 (capacity-aware replayed) and 2.689 (the paper's plan)
    assert fo["v_tcp_friction"] > cap["v_tcp_friction"] + 0.1
    assert fo["v_tcp_friction"] > s["v_tcp"] + 0.02
    assert fo["v_tcp_friction"] < cap["v_tcp_planned"]  # the ramps cost capacity an ideal clutch has
    # the controls files mean what the contract says: replayed with their commanded modes they give the row
    exp = shipped("sim3")
    clutch = replace(exp.friction().clutch, torque_max=30.0)
    model = FrictionModel(exp.bsa_system())
    for plan, row in (("capacity_aware", cap), ("friction_optimized", fo)):
        header = (d / f"{plan}_30_controls.csv").read_text().splitlines()[0]
        assert header == "t_start,t_end,mode,u1,u2"
        controls, schedule = load_controls_csv(d / f"{plan}_30_controls.csv")
        assert schedule.times[1:] == pytest.approx(row["command_times"], abs=1e-12)
        tr = simulate_friction(model, model.bsa.rest_state(), controls, ClutchCommands.from_schedule(schedule, clutch))
        assert tr.final("v_tcp") == pytest.approx(row["v_tcp_friction"], rel=1e-6)
    assert (d / "launches.png").stat().st_size > 5000


def test_plan_sweeps_contain_the_plans(sim3_summary):
    """Each 30 Nm plan's advance x M_max sweep: its cell at the plan's own commands (capacity-aware: 10 ms
    before the ideal switch; friction-optimised: shift 0) at 30 Nm is the plan's judged speed, and
    every cell is a launch (measured: 2.44-2.75 m/s)."""
    d, s = sim3_summary
    for plan, at in (("capacity_aware", 0.01), ("friction_optimized", 0.0)):
        row = s["plans"]["30"][plan]
        cells = {(round(r["advance_seconds"], 6), r["torque_max"]): r["v_tcp"] for r in row["sweep"]}
        assert len(cells) == 4
        assert cells[(at, 30.0)] == pytest.approx(row["v_tcp_friction"], rel=1e-9)
        assert (d / f"sweep_heatmap_{plan}_30.png").stat().st_size > 5000
        assert all(2.0 < v < row["v_tcp_planned"] * 1.01 for v in cells.values())


def test_the_report_shows_the_replayed_clutch_peaks(sim3_summary):
    """Issue 28, item 2: the plans table has the replay's peak beside the collocation peak, per plan."""
    from bistiff.paper.report import write_report

    d, s = sim3_summary
    md, _ = write_report(d.parent)
    table = md.read_text().split("### Plans for the clutch one has")[1]
    assert "| max. clutch torque, collocation [Nm] | replayed [Nm] |" in table
    for plan, name in (("capacity_aware", "capacity-aware ideal"), ("friction_optimized", "friction-optimised")):
        row = s["plans"]["30"][plan]
        line = next(x for x in table.splitlines() if x.startswith(f"| 30 | {name} |"))
        assert f"| {row['max_clutch_torque']:.3f} | {row['replay_max_clutch_torque']:.3f} |" in line


def test_the_docs_numbers_of_simulation_3_are_this_runs(sim3_summary):
    """Issue 28, item 5: what docs/results.md and docs/ocp.md print of Simulation 3 (the friction run, the
    30 Nm plans, the homotopy, the sweeps around the plans at the quick run's points) is what this run gives.
    The 30 Nm friction-optimised row and the homotopy table of docs/ocp.md had been typed and were stale."""
    from tests.helpers.paths import ROOT, docs_numbers

    dn = docs_numbers()
    d, _ = sim3_summary
    total = 0
    for name in ("docs/results.md", "docs/ocp.md", "README.md"):
        n, drift = dn.check((ROOT / name).read_text(), d.parent, name)
        assert not drift, drift
        total += n
    assert total >= 60  # the homotopy alone has 3 numbers per step


def test_every_plan_is_replayed_on_mujocos_friction_clutches(sim3_summary):
    """Issue 30: the paper's plan and the 30 Nm capacity-aware and friction-optimised plans on MuJoCo's friction
    clutches (frictionloss with noslip, the same ramps and advance) within the goal of 2e-3 of bistiff's
    event-driven friction simulator."""
    d, s = sim3_summary
    assert set(s["mujoco"]) == {"paper", "capacity_aware_30", "friction_optimized_30"}
    for plan, m in s["mujoco"].items():
        assert m["clutch_model"] == "friction" and abs(m["rel_diff"]) <= 2e-3, (plan, m)
        assert (d / f"mujoco_{plan}" / "model.xml").is_file()
    assert s["mujoco"]["friction_optimized_30"]["v_tcp_bistiff"] == s["plans"]["30"]["friction_optimized"][
        "v_tcp_friction"]


def test_every_plan_goes_back_into_simulate(sim3_summary, tmp_path):
    """The paper's, the capacity-aware and the friction-optimised plans: their controls files (ending at t_f
    exactly), on their friction clutches, give `bistiff simulate` the friction replay's speeds."""
    from tests.helpers.round_trip import assert_round_trip

    folder, _ = sim3_summary
    assert_round_trip(folder, tmp_path)


def test_the_60_nm_plans_and_only_they_hold_a_slip_reversal(sim3_summary):
    """Why MuJoCo's replays of the 60 Nm plans converge at first order in its step (docs/mujoco.md): in the
    event-driven replay, a clutch that sticks and at once reverses its slip is in both 60 Nm plans (made here
    as ``reproduce sim3`` makes them) and in neither of the quick run's 30 Nm ones."""
    from bistiff.actuators.friction import FrictionModel
    from bistiff.experiments.config import shipped
    from bistiff.experiments.plans import plans_of
    from bistiff.paper.sim3 import capacity_plans
    from bistiff.simulate.friction import simulate_friction

    def reverses(p) -> bool:
        tr = simulate_friction(FrictionModel(p.system), p.x0, p.controls, p.commands, samples_per_interval=2)
        return any(e.kind == "reverse" for e in tr.events)

    folder, _ = sim3_summary
    assert {p.name: reverses(p) for p in plans_of(folder) if p.name != "paper"} == {
        "capacity_aware_30": False, "friction_optimized_30": False}
    exp = shipped("sim3")
    model = FrictionModel(exp.bsa_system())
    plans, _, launches = capacity_plans(exp, (60.0,), model, exp.bsa_system().rest_state(), lambda _m: None)
    assert {name: any(e.kind == "reverse" for e in tr.events) for name, tr in launches.items()} == {
        "capacity-aware plan": True, "friction-optimised plan": True}
