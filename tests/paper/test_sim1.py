"""Simulation 1 end to end at smoke size: files, contract keys, replay agreement, energy bookkeeping."""

import csv
import json

import pytest

from bistiff.cli import main


@pytest.fixture(scope="module")
def sim1_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    assert main(["reproduce", "sim1", "--quick", "--out", str(out)]) == 0
    return out / "sim1"


def test_summary_contract(sim1_dir):
    s = json.loads((sim1_dir / "summary.json").read_text())
    for key in ("v_tcp", "mode_sequence", "switch_times", "energy_injected", "positive_work", "negative_work",
                "replay_v_tcp", "ipopt_status", "iterations", "solve_seconds"):
        assert key in s["bsa"], key
    for key in ("v_tcp", "energy_injected", "positive_work", "negative_work", "replay_v_tcp", "ipopt_status",
                "iterations", "solve_seconds", "k0"):
        assert key in s["vsa"], key
    assert s["bsa"]["mode_sequence"] == ["SEA-DEC", "DEC-SEA"]
    assert s["bsa"]["ipopt_status"] == "Solve_Succeeded"
    # the summary says which strategy step it reports, and that the durations were optimised
    assert s["bsa"]["reported_step"] == "free durations" and s["bsa"]["durations_optimised"] is True
    # achieved on the quick grids: BSA 9.4e-9, VSA 4.4e-7 (about 100x below these)
    assert abs(s["bsa"]["replay_v_tcp"] - s["bsa"]["v_tcp"]) <= 1e-6 * s["bsa"]["v_tcp"]
    assert abs(s["vsa"]["replay_v_tcp"] - s["vsa"]["v_tcp"]) <= 5e-5 * s["vsa"]["v_tcp"]
    # regression pins of the quick grids (BSA 12 + 6 intervals; the VSA on its file's 60 since issue 28, the
    # full run's optimum: it was 3.107553 on 16), not the paper's numbers
    assert s["bsa"]["v_tcp"] == pytest.approx(3.125523, abs=1e-5)
    assert s["vsa"]["v_tcp"] == pytest.approx(3.714911, abs=1e-5)
    # the VSA's better optimum is the start from the longer horizon's, warm-started down; the rollout start
    # ends in the local optimum it found before (3.119457): the reported one is the better of both
    starts = {r["start"]: r for r in s["vsa"]["starts"]}
    assert starts["rollout"]["v_tcp"] == pytest.approx(3.119457, abs=1e-5) and not starts["rollout"]["chosen"]
    assert starts["down from t_f = 0.3 s"]["chosen"]
    assert s["vsa"]["v_tcp"] == max(r["v_tcp"] for r in s["vsa"]["starts"] if r["ipopt_status"] == "Solve_Succeeded")
    assert len(s["bsa"]["positive_work"]) == 2 and len(s["vsa"]["k0"]) == 2
    # positive + negative work adds up to the injected energy (the motor work integrated with the state)
    for a in ("bsa", "vsa"):
        total = sum(s[a]["positive_work"]) + sum(s[a]["negative_work"])
        assert total == pytest.approx(s[a]["energy_injected"], abs=1e-9)  # achieved 5e-15
    # the two definitions of "energy": net motor work and positive motor work (the paper's, Fig. 10)
    for a in ("bsa", "vsa"):
        assert s[a]["net_motor_work"] == s[a]["energy_injected"]
        assert s[a]["positive_work_total"] == pytest.approx(sum(s[a]["positive_work"]), rel=1e-12)
        assert s[a]["positive_work_total"] >= s[a]["net_motor_work"] - 1e-9  # negative work only lowers the net
    assert s["parameters"]["bsa"]["stiffness"] == [100.0, 100.0]
    for key in ("git_revision", "casadi", "ipopt", "numpy", "date", "wall_seconds"):
        assert key in s["provenance"]


def test_control_and_state_files(sim1_dir):
    with (sim1_dir / "bsa_controls.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["t_start", "t_end", "mode", "u1", "u2"]
    assert rows[0]["mode"] == "SEA-DEC" and rows[-1]["mode"] == "DEC-SEA"
    assert float(rows[-1]["t_end"]) == pytest.approx(0.2)
    with (sim1_dir / "vsa_controls.csv").open() as fh:
        assert next(csv.reader(fh)) == ["t_start", "t_end", "u1", "u2", "u3", "u4"]
    with (sim1_dir / "bsa_states.csv").open() as fh:
        header = next(csv.reader(fh))
    for col in ("t", "mode", "theta1", "psi2", "q1", "dq2", "v_tcp", "E_total", "E_spring_potential_2"):
        assert col in header


def test_figures_written(sim1_dir):
    for stem in ("fig7_bsa", "fig8_vsa", "fig9_power", "fig10_work", "fig11_sketch"):
        for ext in ("png", "pdf"):
            p = sim1_dir / f"{stem}.{ext}"
            assert p.stat().st_size > 5000, p
    assert not list(sim1_dir.parent.glob(".sim1.partial-*"))


def test_reproduce_replays_both_plans_in_mujoco(sim1_dir):
    """Issue 30: Simulation 1's BSA and VSA plans replayed in MuJoCo (mujoco_bsa/, mujoco_vsa/), within the
    goal of 5e-4 of bistiff's replay at the default settings, recorded in the summary and the report."""
    s = json.loads((sim1_dir / "summary.json").read_text())
    for plan in ("bsa", "vsa"):
        m = json.loads((sim1_dir / f"mujoco_{plan}" / "summary.json").read_text())
        assert m["clutch_model"] == ("ideal" if plan == "bsa" else None) and abs(m["rel_diff"]) <= 5e-4, m
        assert m["v_tcp_bistiff"] == pytest.approx(s[plan]["replay_v_tcp"], rel=1e-12)
        assert s["mujoco"][plan]["rel_diff"] == m["rel_diff"]
    report = (sim1_dir.parent / "report.md").read_text()
    assert f"| BSA v_TCP(t_f) replayed in MuJoCo [m/s] | – | {s['mujoco']['bsa']['v_tcp_mujoco']:.4f} |" in report


def test_every_plan_goes_back_into_simulate(sim1_dir, tmp_path):
    """The BSA's and the VSA's controls files, from their starts (the VSA's optimised stiffness), give
    `bistiff simulate` the speeds the command reported."""
    from tests.helpers.round_trip import assert_round_trip

    assert_round_trip(sim1_dir, tmp_path)


def test_each_actuator_at_the_others_positive_work(sim1_dir):
    """Like with like: the VSA with its positive motor work bounded by the BSA's, and the BSA by the VSA's; the
    replayed work holds the budget, the bounded VSA is slower than its unbounded optimum and faster than the
    BSA at the same work, and the BSA (whose optimum needs less than the VSA's) is its unbounded optimum."""
    s = json.loads((sim1_dir / "summary.json").read_text())
    eq, works = s["equal_energy"], {k: s[k]["positive_work_total"] for k in ("bsa", "vsa")}
    v_at_b, b_at_v = eq["vsa_at_bsa_work"], eq["bsa_at_vsa_work"]
    for row in (v_at_b, b_at_v):
        assert {"v_tcp", "positive_work", "controls_csv"} <= set(row)
        assert (sim1_dir / row["controls_csv"]).is_file()
        assert row["positive_work"] <= row["budget"] * (1 + 1e-3)
    assert v_at_b["budget"] == pytest.approx(works["bsa"]) and b_at_v["budget"] == pytest.approx(works["vsa"])
    assert v_at_b["binding"] and v_at_b["positive_work"] == pytest.approx(works["bsa"], rel=1e-3)
    assert s["bsa"]["v_tcp"] < v_at_b["v_tcp"] < s["vsa"]["v_tcp"] - 0.1
    assert not b_at_v["binding"] and b_at_v["v_tcp"] == pytest.approx(s["bsa"]["v_tcp"], rel=1e-6)
    assert v_at_b["v_tcp"] == pytest.approx(v_at_b["replay_v_tcp"], rel=1e-5)
    assert "VSA is faster than the BSA" in eq["conclusion"]
    # each of the unbounded VSA's starts carries its positive work: the rollout's local optimum spends less
    starts = {r["start"]: r for r in eq["vsa_starts"]}
    assert starts["rollout"]["positive_work"] < works["bsa"] < works["vsa"]
