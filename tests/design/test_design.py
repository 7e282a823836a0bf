"""Co-design (issue 14): design states against plain systems, their gradients, the optimum against a grid
and its own neighbours, the replay, the [design] table's refusals, and `bistiff design`'s contract."""

import json
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import bistiff as b
from bistiff.cli import main
from bistiff.design import co_optimise, grid, replay_speed
from bistiff.design.table import design_study, designed_system
from bistiff.experiments.config import ConfigError, loads, parse
from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem, solve
from bistiff.ocp.problem import Limits
from bistiff.ocp.tighten import RTOL
from tests.helpers.paths import EXAMPLES

ONE_LINK = EXAMPLES / "one_link_bsa.toml"
# one link, a 10 Nm clutch: the stiffness has an interior optimum (a stiffer spring holds less energy at the
# same torque, M^2 / 2K); the spring inertia goes to its upper bound
DESIGN = """
[limits]
clutch_torque = 10.0

[design]
stiffness = [20.0, 400.0]
spring_inertia = [1e-4, 1e-2]
horizons = [0.1, 0.2]
pareto_points = 3
"""


def _one_link(extra: str = DESIGN):
    return loads(ONE_LINK.read_text().split("[simulate]")[0] + extra)


@pytest.fixture(scope="module")
def one_link():
    return _one_link()


@pytest.fixture(scope="module")
def optimum(one_link):
    return co_optimise(one_link)


# --- the design states are the plain system's numbers ---------------------------------------------------------

@given(K=st.lists(st.floats(20.0, 400.0), min_size=2, max_size=2),
       J=st.lists(st.floats(1e-4, 1e-2), min_size=2, max_size=2), seed=st.integers(0, 2**16))
def test_designed_flows_jumps_and_energy_are_the_plain_systems(K, J, seed):
    """At any design, f, g, the constraint torques and the energy of the designed BSA are those of a BSA
    built with the same numbers; the design states have zero rate and pass every jump unchanged."""
    chain = b.paper_chain()
    designed = _designed_paper()
    plain = b.BsaSystem(chain, b.BsaParams(stiffness=tuple(K), spring_inertia=tuple(J)))
    rng = np.random.default_rng(seed)
    x = rng.normal(size=plain.nx)
    z = np.log([*K, *J])
    xd = np.concatenate([x, z])
    u = rng.normal(size=2)
    for mode in ("SEA-DEC", "DEC-SEA", "SEA-SEA", "DEC-DEC"):
        fd, fp = designed.flow(mode), plain.flow(mode)
        np.testing.assert_allclose(np.asarray(fd.f(xd, u)).ravel(), [*np.asarray(fp.f(x, u)).ravel(), 0, 0, 0, 0],
                                   rtol=1e-11, atol=1e-9)
        np.testing.assert_allclose(np.asarray(fd.g(xd)[0]).ravel(), [*np.asarray(fp.g(x)[0]).ravel(), *z],
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.asarray(fd.extra(xd, u)).ravel(), np.asarray(fp.extra(x, u)).ravel(),
                                   rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(np.asarray(designed.energy(xd, u)).ravel(), np.asarray(plain.energy(x, u)).ravel(),
                               rtol=1e-12, atol=1e-12)


_DESIGNED = {}


def _designed_paper():
    if "bsa" not in _DESIGNED:
        _DESIGNED["bsa"] = b.BsaSystem(b.paper_chain(), b.paper_bsa(),
                                       b.DesignSpace(stiffness=(20, 400), spring_inertia=(1e-4, 1e-2)))
    return _DESIGNED["bsa"]


def test_design_gradients_match_finite_differences_of_plain_systems():
    """d f / d ln K_i and d f / d ln J_s,i by CasADi's AD on the design states against central differences
    of plain systems built at K e^(+-h) (a second construction, not the same expression)."""
    chain, designed = b.paper_chain(), _designed_paper()
    K, J = np.array([80.0, 130.0]), np.array([2e-3, 5e-4])
    rng = np.random.default_rng(3)
    x = rng.normal(size=10)
    u = rng.normal(size=2)
    xd = np.concatenate([x, np.log(K), np.log(J)])
    h = 1e-5
    for mode in ("SEA-DEC", "DEC-SEA"):
        jac = ca.Function("j", [designed.x, designed.u], [ca.jacobian(designed.flow(mode).f(designed.x, designed.u),
                                                                      designed.x)])
        A = np.asarray(jac(xd, u))
        for col, (key, joint) in enumerate([("K", 0), ("K", 1), ("J", 0), ("J", 1)]):
            def f_at(s, key=key, joint=joint, mode=mode):
                Kp, Jp = K.copy(), J.copy()
                (Kp if key == "K" else Jp)[joint] *= math.exp(s)
                plain = b.BsaSystem(chain, b.BsaParams(stiffness=tuple(Kp), spring_inertia=tuple(Jp)))
                return np.asarray(plain.flow(mode).f(x, u)).ravel()
            fd = (f_at(h) - f_at(-h)) / (2 * h)
            np.testing.assert_allclose(A[:10, 10 + col], fd, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(fd).max()))
        assert np.all(A[10:, :] == 0)  # the design states' rates are zero, whatever the state


def test_sea_design_state_is_its_stiffness():
    chain = b.paper_chain()
    designed = b.SeaSystem(chain, b.paper_sea(), b.DesignSpace(stiffness=(20.0, 400.0)))
    plain = b.SeaSystem(chain, b.SeaParams(stiffness=(60.0, 250.0)))
    x = np.random.default_rng(1).normal(size=6)
    xd = np.concatenate([x, np.log([60.0, 250.0])])
    u = np.array([0.3, -1.2])
    np.testing.assert_allclose(np.asarray(designed.flow().f(xd, u)).ravel()[:6],
                               np.asarray(plain.flow().f(x, u)).ravel(), rtol=1e-12)
    assert designed.state_names[-2:] == ("lnK1", "lnK2") and designed.free_initial_states() == (6, 7)
    with pytest.raises(ValueError, match="design.spring_inertia: the sea actuator has no spring inertia"):
        b.SeaSystem(chain, b.paper_sea(), b.DesignSpace(spring_inertia=(1e-4, 1e-2)))


def test_pinned_design_is_the_plain_optimum(one_link):
    """The designed NLP with its design pinned (lo = hi) has the plain system's optimum (the same motion)."""
    designed = designed_system(one_link)
    K, J = 70.0, 3e-3
    pinned = one_link.problem(designed, state_bounds={"lnK1": (math.log(K),) * 2, "lnJs1": (math.log(J),) * 2})
    r_d = solve(pinned, one_link.method, one_link.ipopt)
    plain = one_link.system_with({"stiffness": [K], "spring_inertia": [J]})
    r_p = solve(one_link.problem(plain), one_link.method, one_link.ipopt)
    assert r_d.v_tcp == pytest.approx(r_p.v_tcp, rel=1e-8)
    assert designed.design_values(r_d.x0) == {"stiffness": [pytest.approx(K, rel=1e-12)],
                                              "spring_inertia": [pytest.approx(J, rel=1e-12)]}


# --- the co-design optimum ----------------------------------------------------------------------------------

def test_co_design_beats_a_dense_grid_and_replays(one_link, optimum):
    """At least the best of a 7 x 3 log grid of plain-system optima over the same bounds and limits; the
    optimum's controls replayed on a plain system with its values give its speed (goal: 0.5 %)."""
    rows = grid(one_link, {"stiffness": 7, "spring_inertia": 3})
    best = max(r["v_tcp"] for r in rows if r["success"])
    assert optimum.result.success
    assert optimum.result.v_tcp >= best - 1e-9, (optimum.result.v_tcp, best)
    assert optimum.replay_rel_error < 5e-3
    assert optimum.replay_v_tcp == pytest.approx(replay_speed(one_link, optimum.result), rel=1e-12)
    # within its bounds (Ipopt may relax a bound by its bound_relax_factor, 1e-8)
    (K,), (J,) = optimum.design["stiffness"], optimum.design["spring_inertia"]
    assert 20.0 * (1 - 1e-7) <= K <= 400.0 * (1 + 1e-7) and 1e-4 * (1 - 1e-7) <= J <= 1e-2 * (1 + 1e-7)
    assert 25.0 < K < 300.0  # interior: the clutch capacity makes K matter
    # issue 28, item 2: the replay's peaks are reported and hold the 10 Nm clutch (to RTOL) between points too
    peaks = optimum.replay_peaks
    assert max(peaks["brake_torque"] + peaks["coupling_torque"]) <= 10.0 * (1 + RTOL)
    assert max(peaks["brake_torque"] + peaks["coupling_torque"]) > 9.9  # the limit binds
    assert optimum.summary()["replay_peaks"] == peaks


def test_optimum_is_stationary_in_the_stiffness(one_link, optimum):
    """Plain-system optima 2 % either side of the optimal K (J_s at its bound) are no faster, and the
    central difference of the speed in ln K is small against the one-sided slopes of a 20 % step."""
    (K,), (J,) = optimum.design["stiffness"], optimum.design["spring_inertia"]

    def v(k):
        r = solve(one_link.problem(one_link.system_with({"stiffness": [k], "spring_inertia": [J]})),
                  one_link.method, one_link.ipopt, initial_guess=optimum.result)
        assert r.success
        return r.v_tcp

    v0 = optimum.result.v_tcp
    lo, hi = v(K * math.exp(-0.02)), v(K * math.exp(0.02))
    assert lo <= v0 + 1e-8 and hi <= v0 + 1e-8
    slope = abs(hi - lo) / 0.04
    far = abs(v(K * math.exp(0.2)) - v0) / 0.2
    assert slope < 0.2 * far, (slope, far)


def test_co_design_without_a_capacity_takes_the_stiffest_spring():
    """On ideal clutches the speed only grows with K (the spring stores more at the motor's travel limit)."""
    exp = _one_link(DESIGN.replace("clutch_torque = 10.0", "link_speed = 1000.0"))
    opt = co_optimise(exp, starts=2)
    assert opt.design["stiffness"][0] == pytest.approx(400.0, rel=1e-6)


def test_starts_agree_on_the_best_basin(optimum):
    """Several starts reach the best basin (the same design to the coarse grid's accuracy), and the refined
    optimum lies there too: the multistart does not hang on one lucky start."""
    best = max(r["v_tcp"] for r in optimum.starts if r["status"] == "Solve_Succeeded")
    there = [r for r in optimum.starts if r["status"] == "Solve_Succeeded" and r["v_tcp"] > best - 1e-6]
    assert len(there) >= 2
    for r in there:
        assert r["design"]["stiffness"][0] == pytest.approx(there[0]["design"]["stiffness"][0], rel=1e-5)
    assert optimum.design["stiffness"][0] == pytest.approx(there[0]["design"]["stiffness"][0], rel=0.05)


# --- the [design] table --------------------------------------------------------------------------------------

BAD = [
    ("stiffness = [400.0, 20.0]", "design.stiffness = [400, 20]: lo must be <= hi"),
    ("stiffness = [0.0, 20.0]", "design.stiffness[0] = 0: must be > 0 Nm/rad"),
    ("stiffness = [10.0]", "design.stiffness = [10.0]: must be [lo, hi]"),
    ("stiffness = 100.0", "design.stiffness = 100: must be [lo, hi]"),
    ("stiffness = ['a', 2.0]", "design.stiffness[0] = 'a': must be a number"),
    ("spring_inertia = [1e-4, 1e4]", "design.spring_inertia[1] = 10000: must be <= 1000 kg m^2"),
    ("horizons = [0.2, 0.1]\nstiffness = [20.0, 400.0]", "design.horizons[1] = 0.1: must be > the one before (0.2)"),
    ("horizons = []\nstiffness = [20.0, 400.0]", "design.horizons: is empty; give the actuator map's t_f values"),
    ("horizons = [-1.0]\nstiffness = [20.0, 400.0]", "design.horizons[0] = -1: must be > 0 s"),
    ("target_speed = 0.0\nstiffness = [20.0, 400.0]", "design.target_speed = 0: must be > 0 m/s"),
    ("pareto_points = 1\nstiffness = [20.0, 400.0]", "design.pareto_points = 1: must be an integer in 2..100"),
    ("pareto_points = 2.5\nstiffness = [20.0, 400.0]", "design.pareto_points = 2.5: must be an integer in 2..100"),
    ("target_speed = 3.0", "design: gives no parameter to design; add stiffness = [lo, hi]"),
    ("stifness = [20.0, 400.0]", "design.stifness: unknown key; did you mean 'stiffness'?"),
]


@pytest.mark.parametrize("body,message", BAD)
def test_design_table_refusals(body, message):
    """The study reads its own table (``design_study``); the loader leaves it to it."""
    with pytest.raises(ConfigError) as exc:
        design_study(_one_link(f"\n[design]\n{body}\n"))
    assert str(exc.value).startswith(message), str(exc.value)


@pytest.mark.parametrize("kind,body,message", [
    ("vsa", "stiffness = [20.0, 400.0]", "design.stiffness: the vsa actuator has no stiffness to design"),
    ("sea", "spring_inertia = [1e-4, 1e-2]", "design.spring_inertia: the sea actuator has no spring inertia to design"),
    ("rigid", "stiffness = [20.0, 400.0]", "design.stiffness: the rigid actuator has no stiffness to design"),
])
def test_design_table_refuses_what_the_actuator_lacks(kind, body, message):
    data = tomllib.loads(ONE_LINK.read_text().split("[simulate]")[0])
    data["actuator"] = {"kind": kind, **({"stiffness": 100.0} if kind == "sea" else {})}
    del data["problem"]["modes"]
    data["method"] = {"intervals": 12}
    data["design"] = tomllib.loads(body)
    with pytest.raises(ConfigError, match=message):
        design_study(parse(data))


def test_no_design_table_no_designed_system(one_link):
    exp = loads(ONE_LINK.read_text())
    with pytest.raises(ConfigError, match=r"design: missing; add a \[design\] table"):
        designed_system(exp)
    assert designed_system(one_link) is designed_system(one_link)


# --- limits of every elastic actuator; the rigid chain's speed -----------------------------------------------

def test_rigid_maximum_speed_is_the_stretched_arm_at_full_rate(rigid):
    """A velocity source reaches |v| = l1 w + l2 (2 w) (the arm stretched, both rates at their bound w)."""
    r = solve(OcpProblem(system=rigid, t_f=0.2, objective=MaxTcpSpeed()), Collocation(intervals=20))
    assert r.v_tcp == pytest.approx(0.34 * 2.0 + 0.34 * 4.0, rel=1e-6)


@pytest.mark.parametrize("kind", ["sea", "vsa"])
def test_spring_torque_limit_of_sea_and_vsa(kind, sea, vsa):
    system = {"sea": sea, "vsa": vsa}[kind]
    free = solve(OcpProblem(system=system, t_f=0.3, objective=MaxTcpSpeed()), Collocation(intervals=30))
    cap = 0.5 * max(free.peaks["spring_torque"])
    lim = solve(OcpProblem(system=system, t_f=0.3, objective=MaxTcpSpeed(), limits=Limits(spring_torque=cap)),
                Collocation(intervals=30))
    assert max(lim.peaks["spring_torque"]) <= cap * (1 + 1e-6)
    assert lim.v_tcp < free.v_tcp
    with pytest.raises(ValueError, match="limits.brake_torque: only for the bsa actuator"):
        OcpProblem(system=system, t_f=0.3, objective=MaxTcpSpeed(), limits=Limits(brake_torque=cap))


def test_rigid_refuses_spring_limits(rigid):
    with pytest.raises(ValueError, match="limits.spring_torque: the rigid actuator has no spring"):
        OcpProblem(system=rigid, t_f=0.3, objective=MaxTcpSpeed(), limits=Limits(spring_torque=1.0))


# --- bistiff design ----------------------------------------------------------------------------------------

def test_design_command_writes_the_contract_and_resumes(tmp_path, capsys):
    exp_file = tmp_path / "one.toml"
    exp_file.write_text(ONE_LINK.read_text().split("[simulate]")[0] + DESIGN)
    out = tmp_path / "out"
    capsys.readouterr()
    assert main(["design", str(exp_file), "--out", str(out), "--workers", "2"]) == 0
    d = out / "design"
    s = json.loads((d / "summary.json").read_text())
    assert capsys.readouterr().out.strip().splitlines()[-1] == f"summary: {d / 'summary.json'}"  # issue 34, item 4
    from tests.helpers.outputs import undocumented

    assert undocumented(d, "design") == []  # docs/outputs.md names every file
    o = s["optimum"]
    for key in ("stiffness", "spring_inertia", "v_tcp", "ipopt_status", "controls_csv"):
        assert key in o
    assert o["ipopt_status"] == "Solve_Succeeded" and abs(o["replay_v_tcp"] - o["v_tcp"]) <= 5e-3 * o["v_tcp"]
    assert o["reported_step"] == "free durations"  # the step whose status and speed are reported
    assert all("reported_step" in p for p in s["pareto"])
    controls = Path(o["controls_csv"])
    assert controls.parent == d.resolve() and controls.read_text().splitlines()[0] == "t_start,t_end,mode,u1"
    assert {p["front"] for p in s["pareto"]} == {"clutch_torque", "spring_energy", "stiffness"}
    for p in s["pareto"]:
        assert {"bound", "stiffness", "spring_inertia", "v_tcp", "ipopt_status"} <= set(p)
        if p["ipopt_status"] == "Solve_Succeeded":
            assert p["peak"] <= p["bound"] * (1 + 1e-6)
    # the clutch front's point at the experiment's own capacity (10 Nm) would be the optimum: the fronts
    # bracket it, and the looser the bound, the faster
    clutch = sorted((p for p in s["pareto"] if p["front"] == "clutch_torque"), key=lambda p: p["bound"])
    assert all(a["v_tcp"] <= c["v_tcp"] + 1e-6 for a, c in zip(clutch, clutch[1:], strict=False))
    assert clutch[0]["v_tcp"] <= o["v_tcp"] + 1e-6 <= clutch[-1]["v_tcp"] + 2e-6
    series = {(p["actuator"], p["task"]) for p in s["actuator_map"]}
    assert len(series) == 12 and all({"actuator", "task", "t_f", "value", "ipopt_status"} <= set(p)
                                     for p in s["actuator_map"])
    rigid = [p for p in s["actuator_map"] if p["actuator"] == "rigid" and p["task"] == "max_speed"]
    assert all(p["value"] == pytest.approx(0.4 * 2.0, rel=1e-6) for p in rigid)  # one link: l w
    for f in ("optimum_trajectory.csv", "actuator_map.csv", "pareto_clutch_torque.csv", "fig_pareto.png",
              "fig_actuator_map.png"):
        assert (d / f).exists(), f
    # a rerun solves nothing and writes the same summary
    capsys.readouterr()
    assert main(["design", str(exp_file), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "0 to solve" in err and "to solve with" in err
    assert json.loads((d / "summary.json").read_text())["optimum"]["v_tcp"] == o["v_tcp"]
    from tests.helpers.round_trip import assert_round_trip

    assert_round_trip(d, tmp_path / "back", rel=1e-5)  # the optimum's controls, on its designed actuator


def test_design_command_bad_input(tmp_path, capsys):
    plain = tmp_path / "plain.toml"
    plain.write_text(ONE_LINK.read_text())
    assert main(["design", str(plain), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["bistiff: error: design: missing; add a [design] table (stiffness = [lo, hi], spring_inertia = "
                   "[lo, hi])"]
    exp_file = tmp_path / "one.toml"
    exp_file.write_text(ONE_LINK.read_text().split("[simulate]")[0] + DESIGN)
    assert main(["design", str(exp_file), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert capsys.readouterr().err.strip() == "bistiff: error: --workers = 0: must be an integer in 1..256"
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "design").mkdir()
    (tmp_path / "mine" / "design" / "thesis.tex").write_text("mine")
    assert main(["design", str(exp_file), "--out", str(tmp_path / "mine")]) == 2
    assert (tmp_path / "mine" / "design" / "thesis.tex").read_text() == "mine"


def test_design_on_a_dask_cluster_gives_the_local_result(tmp_path, dask_cluster, capsys):
    """The same cases on a Dask scheduler and worker on 127.0.0.1 (as discover's test starts them)."""
    small = DESIGN.replace("horizons = [0.1, 0.2]", "horizons = [0.2]").replace("pareto_points = 3",
                                                                               "pareto_points = 2")
    exp_file = tmp_path / "one.toml"
    exp_file.write_text(ONE_LINK.read_text().split("[simulate]")[0].replace("intervals = [12, 6]",
                                                                           "intervals = [8, 4]") + small)
    assert main(["design", str(exp_file), "--out", str(tmp_path / "dask"), "--scheduler", dask_cluster]) == 0
    assert f"on {dask_cluster}" in capsys.readouterr().err
    assert main(["design", str(exp_file), "--out", str(tmp_path / "local"), "--workers", "1"]) == 0
    remote, local = (json.loads((tmp_path / d / "design" / "summary.json").read_text()) for d in ("dask", "local"))
    assert remote["optimum"]["v_tcp"] == local["optimum"]["v_tcp"]
    assert [p["value"] for p in remote["actuator_map"]] == [p["value"] for p in local["actuator_map"]]
    assert [p["v_tcp"] for p in remote["pareto"]] == [p["v_tcp"] for p in local["pareto"]]


def test_check_reads_the_design_table(tmp_path, capsys):
    """``bistiff check`` reads every study's table, as the study would."""
    f = tmp_path / "bad.toml"
    f.write_text(ONE_LINK.read_text().split("[simulate]")[0] + "\n[design]\nstiffness = [400.0, 20.0]\n")
    assert main(["check", str(f)]) == 2
    assert capsys.readouterr().err.strip() == "bistiff: error: design.stiffness = [400, 20]: lo must be <= hi"


def test_the_maps_best_bsa_is_the_best_of_its_refined_candidates():
    """At t_f = 0.7 s on the shipped study's 30 Nm clutches the coarse grid ranked SEA-DEC -> SEA-SEA first;
    refined alone it gave 6.4795 m/s while the one-stage SEA-SEA it also enumerates reaches 6.5169 on the real
    grid. The map's best BSA is at least every sequence it refines, solved independently here."""
    from bistiff.design.studies import _discovered, map_experiment
    from bistiff.experiments.config import shipped

    exp = map_experiment(shipped("design"), "bsa_discovered")
    best = _discovered(exp, 0.7)["max_speed"]
    sea_sea = solve(exp.problem(exp.system(), modes=(b.Mode.parse("SEA-SEA"),), t_f=0.7, objective=MaxTcpSpeed()),
                    replace(exp.method, intervals=(sum(exp.intervals()),)), exp.ipopt)
    assert best.success and best.v_tcp >= sea_sea.v_tcp - 1e-6, (best.mode_sequence, best.v_tcp, sea_sea.v_tcp)


def test_the_map_says_where_the_sea_beats_the_bsa():
    from bistiff.design.run import sea_beats_bsa

    pts = [{"actuator": "sea_fixed", "task": "max_speed", "t_f": 0.7, "value": 6.6},
           {"actuator": "bsa_discovered", "task": "max_speed", "t_f": 0.7, "value": 6.0},
           {"actuator": "sea_fixed", "task": "min_effort", "t_f": 0.7, "value": 0.2},
           {"actuator": "bsa_discovered", "task": "min_effort", "t_f": 0.7, "value": 0.1},
           {"actuator": "sea_fixed", "task": "max_speed", "t_f": 0.2, "value": 2.0},
           {"actuator": "bsa_discovered", "task": "max_speed", "t_f": 0.2, "value": None}]
    assert sea_beats_bsa(pts) == [{"task": "max_speed", "t_f": 0.7, "sea_fixed": 6.6, "bsa_discovered": 6.0,
                                   "by": pytest.approx(0.1)}]


def test_a_map_cell_does_not_depend_on_the_order_of_the_horizons():
    """Issue 28, item 3: on a 20 + 10 grid the paper-sequence BSA at t_f = 1.0 s reached 4.9415 m/s with the
    horizons given up (0.6, 0.8, 1.0) and 4.8644 given down: each horizon was warm-started from the one listed
    before. Now each cell is the best of the chains up and down, whatever the order; and at least what either
    single chain reaches, computed here from the series' own step."""
    from bistiff.design.studies import _map, _solve_series, map_experiment
    from bistiff.experiments.config import shipped

    exp = shipped("design", intervals=(20, 10))
    horizons = (0.6, 0.8, 1.0)
    up = {(p["task"], p["t_f"]): p["value"] for p in _map(exp, "bsa_paper", horizons)["points"]}
    down = {(p["task"], p["t_f"]): p["value"] for p in _map(exp, "bsa_paper", horizons[::-1])["points"]}
    assert up == down
    sub = map_experiment(exp, "bsa_paper")
    for order in (horizons, horizons[::-1]):
        prev: dict = {"max_speed": None, "min_effort": None}
        for t_f in order:
            cell = _solve_series(sub, "bsa_paper", t_f, prev)
            for task, r in cell.items():
                if r is not None and r.success:
                    better = (lambda a, c: a >= c - 1e-6 * abs(c)) if task == "max_speed" else \
                        (lambda a, c: a <= c + 1e-6 * abs(c))
                    value = r.v_tcp if task == "max_speed" else r.effort
                    assert better(up[(task, t_f)], value), (order, task, t_f, up[(task, t_f)], value)
                    prev[task] = r


def test_the_cases_of_one_series_share_its_solvers():
    """Issue 32: a worker solves many cases of one series (bsa_discovered has one per horizon); each built
    its own system, so every NLP solver was built again (17 s of the 40 s of a horizon). The horizon is an NLP
    parameter: a second horizon on the same experiment builds nothing new, and its cells are those of a fresh
    experiment (the same numbers, not merely close)."""
    from bistiff.design.studies import _map

    exp = _one_link()
    first = _map(exp, "sea_fixed", (0.1,))
    systems = [v for k, v in exp.__dict__.items() if k.startswith("_memo_map_experiment")]
    assert len(systems) == 1
    built = len(systems[0].system().cache("transcriptions"))
    solvers = sum(len(tr.solvers) for tr in systems[0].system().cache("transcriptions").values())
    second = _map(exp, "sea_fixed", (0.2,))
    assert len(systems[0].system().cache("transcriptions")) == built
    assert sum(len(tr.solvers) for tr in systems[0].system().cache("transcriptions").values()) == solvers
    fresh = _map(_one_link(), "sea_fixed", (0.2,))
    assert second == fresh and first != second


def test_the_map_cases_come_longest_first_and_cover_every_series():
    from bistiff.design.run import SERIES_BY_COST, map_cases
    from bistiff.design.studies import ACTUATOR_SERIES

    assert sorted(SERIES_BY_COST) == sorted(a for a in ACTUATOR_SERIES if a != "bsa_discovered")
    cases = map_cases({}, (0.1, 0.3, 0.2))
    assert [c.args for c in cases] == [("vsa",), ("bsa_paper",), ("sea_designed",), ("sea_fixed",),
                                       ("bsa_discovered", (0.3,)), ("bsa_discovered", (0.2,)),
                                       ("bsa_discovered", (0.1,)), ("rigid",)]
