"""`bistiff robustness` (issue 13, second part): seeded samples, the summary contract, resumption after a
killed run, the Dask path, and the [robustness] table's refusals."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

import bistiff as b
from bistiff.cli import main
from bistiff.experiments.config import ConfigError, loads
from bistiff.robustness.spec import RobustnessSpec, draw, plant_of, robustness_spec
from tests.helpers.paths import CONFIGS

SHIPPED = CONFIGS / "robustness.toml"


SMALL = """
[robustness]
mass = 0.1
stiffness = 0.1
clutch_jitter = 0.005
motor_lag = 0.01
samples = {samples}
one_factor = {one_factor}
oracle = {oracle}
"""


def _small(tmp_path, samples=4, extra="", one_factor=False, oracle=False):
    """The shipped experiment on a coarse grid with four of its perturbations (a test's worth of cases)."""
    head = SHIPPED.read_text().split("[robustness]")[0].replace("intervals = [40, 20]", "intervals = [8, 4]")
    text = head + SMALL.format(samples=samples, one_factor=str(one_factor).lower(), oracle=str(oracle).lower()) + extra
    path = tmp_path / "rob.toml"
    path.write_text(text)
    return path


def test_same_seed_same_samples_and_each_sample_its_own():
    system = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    spec = RobustnessSpec(mass=0.1, stiffness=0.2, x0_offset=0.01, clutch_jitter=0.005, samples=20, seed=4)
    a, c = draw(spec, system, 1), draw(spec, system, 1)
    assert [s.row() for s in a] == [s.row() for s in c]
    other = draw(spec.with_(seed=5), system, 1)
    assert all(s.row() != t.row() for s, t in zip(a, other, strict=True))
    # a sample depends on its index only: a longer draw begins with the same samples
    longer = draw(spec.with_(samples=30), system, 1)
    assert [s.row() for s in longer[:20]] == [s.row() for s in a]
    for s in a:  # within the distributions
        assert all(abs(e) <= 0.1 for e in s.relative["mass"]) and all(abs(e) <= 0.2 for e in s.relative["stiffness"])
        assert all(abs(j) <= 0.005 for j in s.clutch_jitter)
        assert s.relative["inertia"] == (0.0, 0.0)
    # the plant has the sample's numbers
    plant = plant_of(system.chain_params, system.params, a[0])
    for i in range(2):
        assert plant.chain_params.links[i].mass == pytest.approx(
            system.chain_params.links[i].mass * (1 + a[0].relative["mass"][i]), rel=1e-15)
        assert plant.params.stiffness[i] == pytest.approx(100.0 * (1 + a[0].relative["stiffness"][i]), rel=1e-15)


def test_robustness_command_contract(tmp_path, capsys):
    out = tmp_path / "out"
    capsys.readouterr()
    assert main(["robustness", str(_small(tmp_path, one_factor=True, oracle=True)), "--out", str(out),
                 "--workers", "2"]) == 0
    s = json.loads((out / "robustness" / "summary.json").read_text())
    from tests.helpers.outputs import undocumented

    assert undocumented(out / "robustness", "robustness") == []  # docs/outputs.md names every file
    said = capsys.readouterr().out.strip().splitlines()  # issue 34, items 4 and 6: in words, and where
    assert said[-1] == f"summary: {out / 'robustness' / 'summary.json'}"
    open_loop = next(ln for ln in said if ln.strip().startswith("open loop:"))
    assert f"95 % of the samples reach {s['open_loop']['v_tcp_p5']:.3f} m/s or more (p5)" in open_loop
    assert f"{100 * s['open_loop']['success_rate']:.0f} % of them reach 95 % of the nominal speed" in open_loop
    assert f"against each sample's bound (re-planned on its true plant): p5 " \
           f"{100 * s['oracle']['versus']['open_loop']['ratio_p5']:.1f} %" in open_loop
    for c in ("open_loop", "lqr_time", "lqr_state"):
        keys = {"v_tcp_nominal", "v_tcp_mean", "v_tcp_std", "v_tcp_p5", "v_tcp_p50", "v_tcp_p95", "success_rate",
                "samples"}
        assert keys <= set(s[c]) and s[c]["samples"] == 4
        assert s[c]["v_tcp_p5"] <= s[c]["v_tcp_p50"] <= s[c]["v_tcp_p95"]
        assert 0.0 <= s[c]["success_rate"] <= 1.0
    assert s["plan"]["ipopt_status"] == "Solve_Succeeded" and s["plan"]["reported_step"] == "free durations"
    rows = (out / "robustness" / "samples.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 * 4 and rows[0].startswith("sample,mass1,mass2")
    # the re-plan on each sample's true plant bounds every controller on that sample (same modes and bounds;
    # the controllers' jittered switches and lagged motors are motions it could have chosen)
    with (out / "robustness" / "samples.csv").open() as fh:
        table = list(csv.DictReader(fh))
    best = {r["sample"]: float(r["v_tcp"]) for r in table if r["controller"] == "oracle"}
    assert len(best) == 4 and s["oracle"]["failed_samples"] == 0
    for r in table:
        assert float(r["v_tcp"]) <= best[r["sample"]] * (1 + 1e-6), r
    assert {r["ipopt_status"] for r in table if r["controller"] == "oracle"} == {"Solve_Succeeded"}
    assert {r["reported_step"] for r in table if r["controller"] == "oracle"} == {"free durations"}
    assert all(0.0 < float(r["switched_at"]) < 0.2 for r in table if r["controller"] == "oracle")
    assert s["oracle"]["motor_lag_modelled"] is True  # the 10 ms lag from rest is the plant's: the bound has it
    for c in ("open_loop", "lqr_time", "lqr_state"):
        v = s["oracle"]["versus"][c]
        assert v["ratio_p5"] <= v["ratio_p50"] <= 1 + 1e-6 and 0.0 <= v["success_rate"] <= 1.0
    assert max(best.values()) - min(best.values()) > 1e-3  # the plants differ: so do their best motions
    assert (out / "robustness" / "fig_speed_histograms.png").exists()
    assert (out / "robustness" / "fig_one_factor.png").exists()
    # one factor at a time: every perturbation the table sets, at each size, for every controller
    sweep = s["one_factor"]
    set_in_table = {"mass", "stiffness", "clutch_jitter", "motor_lag"}
    assert {r["factor"] for r in sweep} == set_in_table
    assert len([r for r in sweep if r["factor"] == "mass"]) == 6 * 3
    assert len([r for r in sweep if r["factor"] == "motor_lag"]) == 3 * 3  # a lag is not negative
    # a heavier arm with the same motor limits is slower, in every controller
    for c in ("open_loop", "lqr_time", "lqr_state"):
        v = {r["error"]: r["v_tcp"] for r in sweep if r["factor"] == "mass" and r["controller"] == c}
        assert v[0.2] < v[0.1] < s[c]["v_tcp_nominal"] < v[-0.1] < v[-0.2]
    from bistiff.paper.report import write_report

    md, html = write_report(out)
    assert "## Robustness: the plan in closed loop" in md.read_text()
    assert 'alt="fig_one_factor"' in html.read_text() and 'alt="fig_speed_histograms"' in html.read_text()
    assert "Re-planned on each sample's true plant" in md.read_text()
    # the same seed again: the same numbers
    again = tmp_path / "again"
    assert main(["robustness", str(_small(tmp_path)), "--out", str(again), "--workers", "1"]) == 0
    s2 = json.loads((again / "robustness" / "summary.json").read_text())
    assert all(s2[c] == s[c] for c in ("open_loop", "lqr_time", "lqr_state"))


def test_no_perturbation_every_controller_has_the_nominal_speed(tmp_path):
    path = tmp_path / "none.toml"
    text = SHIPPED.read_text().replace("intervals = [40, 20]", "intervals = [8, 4]")
    head, _ = text.split("[robustness]")
    path.write_text(head + "[robustness]\nsamples = 2\n")
    out = tmp_path / "o"
    assert main(["robustness", str(path), "--out", str(out), "--workers", "1"]) == 0
    s = json.loads((out / "robustness" / "summary.json").read_text())
    for c in ("open_loop", "lqr_time", "lqr_state"):
        assert s[c]["v_tcp_mean"] == pytest.approx(s[c]["v_tcp_nominal"], rel=1e-3)
        assert s[c]["success_rate"] == 1.0


@pytest.mark.parametrize("start", ["rest", "settled"])
def test_the_bound_has_the_motor_lag_from_rest(tmp_path, start):
    """Re-planned with the lag as a state, the bound of an unperturbed plant with a 10 ms lag from rest is the
    plan through the lag (nothing left to re-plan: within 0.1 %), below the plan's own speed (the lag costs
    speed); its commands through the exact lag replay its speed. A lag settled at the first command is not
    modelled (the bound is the plant's with ideal motors: the plan).
    """
    from bistiff.ocp import solve
    from bistiff.robustness.bound import oracle as _oracle
    from bistiff.simulate.ideal import simulate
    from bistiff.simulate.inputs import Controls

    exp = loads(_small(tmp_path).read_text())
    system = exp.system()
    plan = solve(exp.problem(system), exp.method, exp.ipopt)
    spec = RobustnessSpec(motor_lag=0.01, motor_start=start, samples=1)
    s = draw(spec, system, 1)[0]
    got = _oracle(exp, plan, plant_of(exp.chain, exp.actuator, s), s, spec)
    assert got["ipopt_status"] == "Solve_Succeeded" and got["lag_modelled"] is (start == "rest")
    if start == "settled":
        assert got["v_tcp"] == pytest.approx(plan.v_tcp, rel=1e-6)
        return
    c = plan.controls()
    through = simulate(system, plan.x0, Controls(c.times, c.values, lag=0.01), plan.schedule()).final("v_tcp")
    assert through < got["v_tcp"] < 0.97 * plan.v_tcp and got["v_tcp"] == pytest.approx(through, rel=1e-3)
    lagged = system.with_motor_lag(0.01)
    r = solve(exp.problem(lagged, x0=lagged.with_motor_velocity(plan.x0, [0, 0])), exp.method, exp.ipopt,
                initial_guess=plan.with_motor_velocity(lagged))
    assert r.v_tcp == pytest.approx(got["v_tcp"], rel=1e-9)
    assert got["switched_at"] == pytest.approx(r.switch_times[0], rel=1e-6)  # the bound's own switch instant
    c = r.controls()
    replay = simulate(system, plan.x0, Controls(c.times, c.values, lag=0.01), r.schedule()).final("v_tcp")
    assert replay == pytest.approx(r.v_tcp, rel=1e-6)  # the 8 + 4 intervals' collocation error


@pytest.mark.parametrize("lag", [0.0, 0.01])
def test_the_bound_on_one_shared_nlp_is_the_plants(tmp_path, lag):
    """Each sample's bound re-planned on the uncertain model at its errors (``bound.shared_plant``: the errors
    as NLP parameters, one NLP for every sample) equals the bound re-planned on the sample's plant as built
    (its own NLP): speed and switch instant at rounding, with and without the motor lag from rest; the
    samples share one transcription."""
    from bistiff.ocp import solve
    from bistiff.robustness import bound

    exp = loads(_small(tmp_path).read_text())
    system = exp.system()
    plan = solve(exp.problem(system), exp.method, exp.ipopt)
    spec = RobustnessSpec(mass=0.1, inertia=0.1, com=0.1, stiffness=0.1, spring_inertia=0.1, x0_offset=0.01,
                          motor_lag=lag, samples=3, seed=2)
    shared = []
    for s in draw(spec, system, 1):
        plant = plant_of(exp.chain, exp.actuator, s)
        got = bound.oracle(exp, plan, plant, s, spec)
        x0, start = plan.x0 + s.x0_offset, plan
        if lag:
            plant = plant.with_motor_lag(lag)
            x0, start = plant.with_motor_velocity(x0, [0, 0]), plan.with_motor_velocity(plant)
        built = solve(exp.problem(plant, x0=x0), exp.method, exp.ipopt, initial_guess=start)
        assert got["ipopt_status"] == "Solve_Succeeded" and got["v_tcp"] == pytest.approx(built.v_tcp, rel=1e-10)
        assert got["switched_at"] == pytest.approx(built.switch_times[0], rel=1e-9)
        shared.append(bound.shared_plant(exp, spec, s, lag))
    assert all(m is not None for m in shared) and len({id(m.cache("transcriptions")) for m in shared}) == 1
    assert len(shared[0].cache("transcriptions")) == 1  # one NLP (the fine grid's) for the three samples


def test_a_killed_run_resumes(tmp_path):
    """kill -9 after the first case file: the rerun solves only the rest and gives the uninterrupted result."""
    exp = _small(tmp_path, samples=20)
    out = tmp_path / "k"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    p = subprocess.Popen([sys.executable, "-m", "bistiff.cli", "robustness", str(exp), "--out", str(out),
                          "--workers", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    deadline = time.time() + 120
    while time.time() < deadline and not list((out / "robustness" / "cases").glob("*.json")):
        time.sleep(0.2)
    p.send_signal(signal.SIGKILL)
    p.wait()
    kept = list((out / "robustness" / "cases").glob("*.json"))
    assert kept and not (out / "robustness" / "summary.json").exists()
    r = subprocess.run([sys.executable, "-m", "bistiff.cli", "robustness", str(exp), "--out", str(out),
                        "--workers", "1"], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    assert f"{len(kept)} on disk, {2 - len(kept)} to solve" in r.stderr
    resumed = json.loads((out / "robustness" / "summary.json").read_text())
    fresh = tmp_path / "fresh"
    assert main(["robustness", str(exp), "--out", str(fresh), "--workers", "2"]) == 0
    clean = json.loads((fresh / "robustness" / "summary.json").read_text())
    assert all(resumed[c] == clean[c] for c in ("open_loop", "lqr_time", "lqr_state"))


def test_robustness_on_a_dask_cluster(tmp_path, dask_cluster, capsys):
    out = tmp_path / "d"
    assert main(["robustness", str(_small(tmp_path, samples=2)), "--out", str(out), "--scheduler",
                 dask_cluster]) == 0
    assert f"on {dask_cluster}" in capsys.readouterr().err
    local = tmp_path / "l"
    assert main(["robustness", str(_small(tmp_path, samples=2)), "--out", str(local), "--workers", "1"]) == 0
    a, c = (json.loads((d / "robustness" / "summary.json").read_text()) for d in (out, local))
    assert a["lqr_state"] == c["lqr_state"] and a["open_loop"] == c["open_loop"]


@pytest.mark.parametrize("body,message", [
    ("mass = -0.1", "robustness.mass = -0.1: must be >= 0"),
    ("mass = 1.5", "robustness.mass = 1.5: must be <= 0.9"),
    ("samples = 0", "robustness.samples = 0: must be an integer >= 1"),
    ("seed = 1.5", "robustness.seed = 1.5: must be an integer >= 0"),
    ("one_factor = 1", "robustness.one_factor = 1: must be true or false"),
    ("oracle = 'yes'", "robustness.oracle = 'yes': must be true or false"),
    ('controllers = ["pid"]', "robustness.controllers = ['pid']: must be a list of distinct names of open_loop, "
                              "lqr_time, lqr_state, mpc"),
    ("controllers = []", "robustness.controllers = []: must be a list of distinct names of open_loop, lqr_time, "
                         "lqr_state, mpc"),
    ("mpc_period = 0", "robustness.mpc_period = 0: must be > 0"),
    ("mpc_max_iter = 0", "robustness.mpc_max_iter = 0: must be an integer >= 1"),
    ("realtime = 1", "robustness.realtime = 1: must be true or false"),
    ("mpc_switch = 'clock'", "robustness.mpc_switch = 'clock': must be 'plan' or 'state'"),
    ("lqr_r = 0", "robustness.lqr_r = 0: must be > 0"),
    ("lqr_q = [1, -1]", "robustness.lqr_q[1] = -1: must be >= 0"),
    ("jiter = 0.1", "robustness.jiter: unknown key"),
    ("clutch_jitter = 'a'", "robustness.clutch_jitter = 'a': must be a number"),
    ("switch_lead = 'early'", "robustness.switch_lead = 'early': must be 'auto' or a time >= 0 (s)"),
    ("switch_lead = -0.001", "robustness.switch_lead = -0.001: must be >= 0 s"),
    ("mpc_torque_noise = 0.1", "robustness.mpc_torque_noise: a sensor of the estimating MPC (mpc_estimate = true)"),
    ("mpc_estimate = true\nmpc_torque_noise = -1", "robustness.mpc_torque_noise = -1: must be >= 0 Nm"),
])
def test_robustness_table_refusals(body, message):
    head = SHIPPED.read_text().split("[robustness]")[0]
    with pytest.raises(ConfigError) as exc:
        robustness_spec(loads(head + f"[robustness]\n{body}\n"))
    assert str(exc.value).startswith(message), str(exc.value)


def test_robustness_command_bad_input(tmp_path, capsys):
    plain = tmp_path / "plain.toml"
    plain.write_text(SHIPPED.read_text().split("[robustness]")[0])
    assert main(["robustness", str(plain), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.strip().startswith("bistiff: error: robustness: missing; add a [robustness] table")
    assert main(["robustness", str(_small(tmp_path)), "--out", str(tmp_path / "o"), "--samples", "0"]) == 2
    assert capsys.readouterr().err.strip() == "bistiff: error: --samples = 0: must be an integer >= 1"


def test_a_compiled_mpc_without_a_c_compiler_stops_before_any_case(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-bistiff")
    path = _small(tmp_path, samples=2, extra='controllers = ["mpc"]\nmpc_compiled = true\nmpc_solver = "rti"\n')
    assert main(["robustness", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bistiff: error: compiled functions need a C compiler") and "\n" not in err
    assert not (tmp_path / "o" / "robustness").exists()


def test_without_a_c_compiler_the_shooting_mpc_runs_interpreted_and_says_so(tmp_path, monkeypatch):
    """The default MPC (multiple-shooting real-time iterations, its blocks compiled where a C compiler is): with
    none it runs on the interpreted blocks, and the summary says so (``mpc.compiled``)."""
    monkeypatch.setenv("CC", "no-such-compiler-bistiff")
    path = _small(tmp_path, samples=1, extra='controllers = ["mpc"]\n')
    assert main(["robustness", str(path), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    s = json.loads((tmp_path / "o" / "robustness" / "summary.json").read_text())
    assert s["spec"]["mpc_solver"] == "shooting" and s["mpc"]["compiled"] is False and s["mpc"]["steps"] > 0


def test_a_compiled_mpc_compiles_before_the_cases_and_says_so(tmp_path, capsys, monkeypatch):
    """``mpc_compiled = true``: the MPC's KKT functions (two stage counts, check and values each) are compiled in
    the command's process before any case, with a progress line; the cases load them from the cache."""
    monkeypatch.setenv("BISTIFF_CACHE", str(tmp_path / "cache"))
    path = _small(tmp_path, samples=1, extra='controllers = ["mpc"]\nmpc_compiled = true\nmpc_solver = "rti"\n')
    out = tmp_path / "o"
    assert main(["robustness", str(path), "--out", str(out), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "robustness: compiling the MPC's KKT functions (once per machine" in err
    assert err.index("KKT functions ready") < err.index("1 samples in")
    assert len(list((tmp_path / "cache").glob("*.so"))) == 4
    s = json.loads((out / "robustness" / "summary.json").read_text())
    assert s["mpc"]["samples"] == 1 and s["mpc"]["step_failures"] == 0


def test_every_controller_is_also_judged_on_friction_clutches(tmp_path):
    """With a [simulate.friction] table every sample also runs every controller on the friction model; its
    nominal is the plan on those clutches (Simulation 3's reading: about 2.7 m/s, not the ideal 3.13)."""
    friction = SHIPPED.read_text().split("[simulate.friction]")[1]
    path = _small(tmp_path, samples=2, extra="torque_max = 0.1\n\n[simulate.friction]" + friction)
    out = tmp_path / "f"
    assert main(["robustness", str(path), "--out", str(out), "--workers", "1"]) == 0
    s = json.loads((out / "robustness" / "summary.json").read_text())
    f = s["friction"]
    for c in ("open_loop", "lqr_time", "lqr_state"):
        assert f[c]["samples"] + f[c]["failed_samples"] == 2
        assert f[c]["v_tcp_nominal"] == f["open_loop"]["v_tcp_nominal"]
    assert 2.0 < f["open_loop"]["v_tcp_nominal"] < s["open_loop"]["v_tcp_nominal"]
    text = (out / "robustness" / "samples.csv").read_text().splitlines()
    for c in ("open_loop", "lqr_time", "lqr_state"):
        assert len([r for r in text if f",{c}_friction," in r]) == 2
    assert "torque_max1" in text[0]
    assert (out / "robustness" / "fig_speed_histograms_friction.png").exists()
    from bistiff.paper.report import write_report

    md, _ = write_report(out)
    assert "LQR, state-triggered clutches, friction clutches (of their nominal" in md.read_text()


def test_lqr_weights_from_the_table(tmp_path, capsys):
    """The table's weights reach the LQR: a wrong length is refused before any case runs; a heavy input
    weight gives gains near zero, so the LQR's speed approaches the open loop's. (With every input correcting,
    ``lqr_hold_bounds = false``: by default the motors the plan holds at their bounds give no feedback, and on
    this plan those are all the motors the links feel, so the LQR is the open loop whatever its weights.)"""
    path = _small(tmp_path, samples=2, extra="lqr_q = [1, 1]\n")
    assert main(["robustness", str(path), "--out", str(tmp_path / "w")]) == 2
    assert capsys.readouterr().err.strip() == ("bistiff: error: robustness.lqr_q has 2 entries: the bsa system has 10 "
                                              "states")
    assert not (tmp_path / "w" / "robustness" / "cases").exists()
    runs = {}
    for r in ("1.0", "1e9"):  # the motor settled at its first command: from rest, both LQRs saturate alike
        out = tmp_path / f"r{r}"
        table = f'lqr_r = {r}\nmotor_start = "settled"\nlqr_hold_bounds = false\n'
        assert main(["robustness", str(_small(tmp_path, samples=2, extra=table)), "--out", str(out),
                     "--workers", "1"]) == 0
        runs[r] = json.loads((out / "robustness" / "summary.json").read_text())
    heavy, light = runs["1e9"], runs["1.0"]
    assert heavy["lqr_time"]["v_tcp_mean"] == pytest.approx(heavy["open_loop"]["v_tcp_mean"], rel=1e-5)
    assert light["lqr_time"]["v_tcp_mean"] != pytest.approx(light["open_loop"]["v_tcp_mean"], rel=1e-5)


def test_a_subset_of_controllers(tmp_path):
    path = _small(tmp_path, samples=2, extra='controllers = ["lqr_state", "open_loop"]\n')
    out = tmp_path / "c"
    assert main(["robustness", str(path), "--out", str(out), "--workers", "1"]) == 0
    s = json.loads((out / "robustness" / "summary.json").read_text())
    assert "open_loop" in s and "lqr_state" in s and "lqr_time" not in s
    assert s["spec"]["controllers"] == ["open_loop", "lqr_state"]


def test_check_reads_the_robustness_table(tmp_path, capsys):
    """``bistiff check`` reads every study's table, as the study would."""
    f = tmp_path / "bad.toml"
    f.write_text(SHIPPED.read_text().split("[robustness]")[0] + "[robustness]\nmass = 1.5\n")
    assert main(["check", str(f)]) == 2
    assert capsys.readouterr().err.strip().startswith("bistiff: error: robustness.mass = 1.5: must be <= 0.9")
