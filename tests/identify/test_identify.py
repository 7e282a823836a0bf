"""Identification from recordings: known parameters recovered with honest intervals, the scale ambiguity
reported (and resolved by a known value), the motor lag and the clutch latency, the command's contract."""

import json
from dataclasses import replace

import numpy as np
import pytest

from bistiff.identify.fit import fit
from bistiff.identify.model import ParameterSet
from bistiff.identify.run import identifiability
from tests.helpers.recordings import record, robot, truth_experiment, write_csv

TRUTH = {"mass": (1.05, 0.97), "stiffness": (0.92, 1.06)}
NOISE = 1e-4


def _fit(system_truth, free, known=None, **rec):
    nominal = robot()
    recs = [record(system_truth, seed=s, noise=NOISE, **rec) for s in range(2)]
    ps = ParameterSet(nominal, free, known or {})
    bounds = {q.name: ((0.2 * q.nominal, 5 * q.nominal) if q.relative else (1e-4, 0.05)) for q in ps.free}
    sigma = {"q": NOISE, "theta": NOISE, "tau_spring": NOISE}
    return ps, fit(ps, recs, sigma=sigma, bounds=bounds)


@pytest.fixture(scope="module")
def masses_and_springs():
    return _fit(robot(**TRUTH), ["mass1", "mass2", "stiffness1", "stiffness2"])


def test_masses_and_stiffnesses_are_recovered(masses_and_springs):
    ps, f = masses_and_springs
    assert f.status == "converged"
    values, truth = ps.values(f.p), robot(**TRUTH)
    want = {"mass1": truth.chain_params.links[0].mass, "mass2": truth.chain_params.links[1].mass,
            "stiffness1": truth.params.stiffness[0], "stiffness2": truth.params.stiffness[1]}
    for name, v in want.items():
        assert values[name] == pytest.approx(v, rel=1e-2), name  # the goal: within 1 %
        i = ps.names.index(name)
        sd = np.sqrt(f.covariance[i, i]) * ps.by_name[name].nominal
        assert 0 < sd < 0.01 * v and abs(values[name] - v) < 5 * sd, (name, values[name], v, sd)
    assert not identifiability(f)["rank_deficient"]


def test_the_intervals_cover_the_truth():
    """Seeds of the noise: the 95 % intervals of two masses hold the truth in most of them (8 seeds here; the
    bench's study runs 20)."""
    truth = robot(mass=(1.04, 0.98))
    covered = total = 0
    for seed in range(8):
        recs = [record(truth, seed=100 + seed, noise=NOISE, duration=0.6)]
        ps = ParameterSet(robot(), ["mass1", "mass2"], {})
        f = fit(ps, recs, sigma={"q": NOISE, "theta": NOISE}, bounds={n: (1.0, 20.0) for n in ps.names})
        values = ps.values(f.p)
        for i, (name, v) in enumerate((("mass1", 5.0 * 1.04), ("mass2", 4.6 * 0.98))):
            sd = np.sqrt(f.covariance[i, i]) * ps.by_name[name].nominal
            covered += abs(values[name] - v) <= 1.96 * sd
            total += 1
    assert covered >= 0.75 * total, (covered, total)


def test_without_a_torque_channel_the_scale_is_not_identified():
    """Every mass, inertia, stiffness and spring inertia scaled by one factor: the same motion. The fit says so
    (one combination, all of them alike) and gives the ratios, which are the truth's."""
    scale = 1.1
    truth = robot(mass=(scale,) * 2, inertia=(scale,) * 2, stiffness=(scale,) * 2, spring_inertia=(scale,) * 2)
    free = [f"{fam}{i}" for fam in ("mass", "inertia", "stiffness", "spring_inertia") for i in (1, 2)]
    ps, f = _fit(truth, free, duration=0.6)
    ident = identifiability(f)
    assert ident["rank_deficient"] and len(ident["unidentified"]) == 1
    combo = ident["unidentified"][0]["combination"]
    assert set(combo) == set(free) and np.ptp(list(combo.values())) < 0.2  # all alike (relative errors)
    assert "scaling all of them by one factor" in ident["unidentified"][0]["why"]
    ratios = {r["ratio"]: r for r in ident["identified_combinations"]}
    nominal = robot()
    want = nominal.params.stiffness[0] / nominal.chain_params.links[0].mass  # the truth's: the scale cancels
    got = ratios["stiffness1/mass1"]
    assert got["value"] == pytest.approx(want, rel=1e-2) and abs(got["value"] - want) < 5 * got["std"]


def test_a_known_mass_resolves_the_scale():
    scale = 1.1
    truth = robot(mass=(scale,) * 2, inertia=(scale,) * 2, stiffness=(scale,) * 2, spring_inertia=(scale,) * 2)
    free = [f"{fam}{i}" for fam in ("mass", "stiffness") for i in (1, 2)] + ["mass2"]
    free = list(dict.fromkeys(free))
    known = {"mass1": 5.0 * scale, "inertia1": 0.0453 * scale, "inertia2": 0.0492 * scale,
             "spring_inertia1": 0.001 * scale, "spring_inertia2": 0.001 * scale}
    ps, f = _fit(truth, [n for n in free if n not in known], known, duration=0.6)
    assert not identifiability(f)["rank_deficient"]
    values = ps.values(f.p)
    assert values["stiffness1"] == pytest.approx(100.0 * scale, rel=1e-2)
    assert values["mass2"] == pytest.approx(4.6 * scale, rel=1e-2)


def test_the_motor_lag_and_the_clutch_latency():
    """A 8 ms motor lag and a 3 ms clutch latency (not a whole number of samples: 3.4 ms) are found within 1 ms
    each, the latency moving the switches inside their sample intervals."""
    truth = robot()
    recs = [record(truth, seed=s, noise=NOISE, lag=0.008, latency=0.0034, duration=0.8) for s in range(2)]
    ps = ParameterSet(robot(), ["motor_lag", "clutch_latency"], {})
    f = fit(ps, recs, sigma={"q": NOISE, "theta": NOISE},
            bounds={"motor_lag": (1e-4, 0.05), "clutch_latency": (0.0, 0.02)})
    values = ps.values(f.p)
    assert f.status == "converged"
    assert values["motor_lag"] == pytest.approx(0.008, abs=1e-3)
    assert values["clutch_latency"] == pytest.approx(0.0034, abs=1e-3)


def test_identify_command_contract(tmp_path):
    from bistiff.cli import main

    truth = robot(**TRUTH)
    for s in range(3):
        write_csv(record(truth, seed=s, noise=NOISE, duration=0.5), tmp_path / f"rec{s}.csv")
    (tmp_path / "exp.toml").write_text(
        '[robot]\npreset = "paper"\n[actuator]\nkind = "bsa"\nstiffness = 100.0\nspring_inertia = 0.001\n'
        '[problem]\nt_f = 0.2\nmodes = ["SEA-DEC", "DEC-SEA"]\n[method]\nintervals = [8, 4]\n'
        '[identify]\nrecordings = ["rec0.csv", "rec1.csv"]\nvalidate = ["rec2.csv"]\nfree = ["mass", "stiffness"]\n')
    assert main(["identify", str(tmp_path / "exp.toml"), "--out", str(tmp_path / "out")]) == 0
    s = json.loads((tmp_path / "out" / "identification.json").read_text())
    for key in ("status", "estimates", "std", "ci95", "correlation", "identifiability", "residuals", "validation",
                "seconds"):
        assert key in s, key
    assert s["status"] == "converged" and len(s["estimates"]["mass"]) == 2
    lo, hi = s["ci95"]["stiffness"][0]
    assert lo < 92.0 < hi and hi - lo < 1.0
    v = s["validation"]["rec2.csv"]["q2"]
    assert v["identified"]["rmse"] < v["nominal"]["rmse"] and v["identified"]["nrmse"] < 0.05
    assert (tmp_path / "out" / "fig_validation_rec2.png").is_file()
    # the interval maps as machine code by default (make test installs a C compiler); interpreted, the same fit
    from bistiff.nlp.compiled import has_compiler

    assert s["compiled"] is has_compiler()
    text = (tmp_path / "exp.toml").read_text()
    (tmp_path / "vm.toml").write_text(text + "compiled = false\n")
    assert main(["identify", str(tmp_path / "vm.toml"), "--out", str(tmp_path / "vm")]) == 0
    vm = json.loads((tmp_path / "vm" / "identification.json").read_text())
    assert vm["compiled"] is False and vm["iterations"] == s["iterations"]
    for name in ("mass", "stiffness"):
        assert vm["estimates"][name] == pytest.approx(s["estimates"][name], rel=1e-9)
    # identified.toml is an experiment bistiff runs
    assert main(["check", str(tmp_path / "out" / "identified.toml")]) == 0
    assert main(["run", str(tmp_path / "out" / "identified.toml"), "--out", str(tmp_path / "run"),
                 "--no-mujoco"]) == 0


def _identified_example(name: str, out):
    """``bistiff identify`` on examples/identify/NAME into ``out``: its identification.json and the truth."""
    from bistiff.cli import main
    from tests.helpers.paths import ROOT

    example = ROOT / "examples" / "identify"
    assert main(["identify", str(example / name), "--out", str(out)]) == 0
    return json.loads((out / "identification.json").read_text()), json.loads((example / "truth.json").read_text())


def test_the_shipped_example(tmp_path):
    """examples/identify from a fresh clone: masses and stiffnesses within 1 % of the truth, the lag and the latency
    within 1 ms, every 95 % interval holding the truth, and the held-out recording predicted far better than the
    nominal model predicts it."""
    s, truth = _identified_example("identify.toml", tmp_path / "out")
    assert s["status"] == "converged"
    for family in ("mass", "stiffness"):
        for i, (v, (lo, hi)) in enumerate(zip(s["estimates"][family], s["ci95"][family], strict=True)):
            want = truth[f"{family}{i + 1}"]
            assert v == pytest.approx(want, rel=1e-2) and lo <= want <= hi
    for name in ("motor_lag", "clutch_latency"):
        assert s["estimates"][name] == pytest.approx(truth[name], abs=1e-3)
    # identified.toml declares the plant's lag and latency: bistiff run plans for them
    from bistiff.experiments.config import load

    planned = load(tmp_path / "out" / "identified.toml")
    assert planned.motor_lag == s["estimates"]["motor_lag"]
    assert planned.clutch_latency == s["estimates"]["clutch_latency"]
    # the plan on the identified plant against the nominal plan, both judged there
    r = s["replan"]
    assert r["status"] == "planned" and r["judge"] == "identified"
    assert r["identified_plan"]["v_on_identified"] == pytest.approx(r["identified_plan"]["v_planned"], rel=1e-6)
    assert r["nominal_keeps"] == pytest.approx(
        r["nominal_plan"]["v_on_identified"] / r["identified_plan"]["v_on_identified"], rel=1e-12)
    # judged on the truth: the identified plan keeps 99 % of the truth's own optimum, which is no slower than the
    # plan made for the true masses and springs blind to the lag and the latency (how much faster: docs/identify.md)
    from bistiff.identify.replan import judge, plan_for

    truth_plant = truth_experiment(tmp_path / "out" / "identified.toml", truth)
    best = judge(plan_for(truth_plant), truth_plant)
    ours = judge(plan_for(planned), truth_plant)
    blind = judge(plan_for(replace(truth_plant, motor_lag=0.0, clutch_latency=0.0)), truth_plant)
    assert ours >= 0.99 * best
    assert best > blind
    for v in s["validation"]["rec2.csv"].values():
        assert v["identified"]["rmse"] < 0.2 * v["nominal"]["rmse"]


def test_the_mujoco_example_meets_the_other_engines_goals(tmp_path):
    """examples/identify/identify_mujoco.toml: bistiff excite's commands played on the MuJoCo export of the robot
    (another engine's physics, its clutches joint equalities); masses and stiffnesses within 3 % of the truth,
    the lag and the latency within 2 ms (the goals for another engine's recordings)."""
    s, truth = _identified_example("identify_mujoco.toml", tmp_path / "out")
    assert s["status"] == "converged"
    for family in ("mass", "stiffness"):
        for i, v in enumerate(s["estimates"][family]):
            assert v == pytest.approx(truth[f"{family}{i + 1}"], rel=3e-2)
    for name in ("motor_lag", "clutch_latency"):
        assert s["estimates"][name] == pytest.approx(truth[name], abs=2e-3)
    for v in s["validation"]["mujoco2.csv"].values():
        assert v["identified"]["rmse"] < 0.2 * v["nominal"]["rmse"]
