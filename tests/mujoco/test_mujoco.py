"""MuJoCo, the second opinion (issue 30): the exported model is bistiff's robot (names, inertias, bias forces and
springs against bistiff's own expressions at random robots and states), its replays agree with bistiff's
simulators on 1-, 2- and 3-link robots with ideal clutches and on friction clutches that stick at exactly their
capacity, and the command's contract and bad inputs."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bistiff as b
from bistiff.hybrid.modes import Mode
from bistiff.mujoco import ExportError, MjcfOptions, mjcf, replay
from bistiff.params import ClutchParams
from bistiff.simulate import Controls, Schedule, simulate
from tests.helpers.files import paper_experiment
from tests.helpers.physics import draw_bsa

mujoco = pytest.importorskip("mujoco")  # `make test` installs it (requirements.lock); never skipped in CI


def _compiled(system, opts=None):
    model = mujoco.MjModel.from_xml_string(mjcf(system, opts))
    return model, mujoco.MjData(model)


def _set(model, data, names, values):
    for name, value in zip(names, values, strict=True):
        j = model.joint(name)
        data.qpos[model.jnt_qposadr[j.id]] = value


@st.composite
def bsa_and_state(draw):
    system = draw_bsa(draw, st)
    n = system.n
    q = np.array([draw(st.floats(-3.0, 3.0)) for _ in range(4 * n)])
    theta = np.array([draw(st.floats(-2.0, 2.0)) for _ in range(n)])
    return system, theta, q


@settings(max_examples=15, deadline=None)
@given(bsa_and_state())
def test_the_export_is_bistiffs_robot_at_any_state(case):
    """MuJoCo's M, bias forces, spring torques and TCP equal bistiff's at a random robot and state: the
    links' M(q) and h(q, dq), each rotor's J_s alone (no coupling to the links, as eq. 1's blkdiag), the
    spring K (theta - psi) on the rotor, gravity only on the links."""
    system, theta, s = case
    n = system.n
    psi, q, dpsi, dq = s[:n], s[n:2 * n], s[2 * n:3 * n], s[3 * n:]
    model, data = _compiled(system)
    joints = [f"q{i}" for i in range(1, n + 1)] + [f"psi{i}" for i in range(1, n + 1)]
    assert [model.joint(i).name for i in range(model.njnt)] == joints  # the links first, then the rotors
    _set(model, data, joints, np.concatenate([q, psi]))
    data.qvel[:] = np.concatenate([dq, dpsi])
    data.ctrl[:] = theta
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    chain = system.chain
    Mq = np.asarray(chain.M(q))
    np.testing.assert_allclose(M[:n, :n], Mq, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(M[n:, n:], np.diag(system.params.spring_inertia), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(M[:n, n:], 0.0, atol=1e-12)
    h = np.asarray(chain.h(q, dq)).ravel()
    np.testing.assert_allclose(data.qfrc_bias[:n], h, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(data.qfrc_bias[n:], 0.0, atol=1e-9)  # a rotor on its axis feels no gravity
    K = np.asarray(system.params.stiffness)
    np.testing.assert_allclose(data.actuator_force[:n], K * (theta - psi), rtol=1e-12, atol=1e-9)
    tcp = np.asarray(chain.tcp(q)[0]).ravel()
    site = data.site_xpos[model.site("tcp").id]
    np.testing.assert_allclose([site[0], site[2]], tcp, atol=1e-12)


def test_the_clutches_are_named_and_switched_as_the_schedule_says():
    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    model, _ = _compiled(bsa)
    names = [model.equality(i).name for i in range(model.neq)]
    assert names == ["brake1", "coupling1", "brake2", "coupling2"]
    assert not any(model.eq_active0)  # the replay activates the mode's at each switch
    fmodel, _ = _compiled(bsa, MjcfOptions(clutch="friction"))
    assert fmodel.neq == 0 and [fmodel.tendon(i).name for i in range(fmodel.ntendon)] == ["coupling1", "coupling2"]
    assert fmodel.opt.noslip_iterations == 20
    # the coupling tendon is q_i - psi_i
    d = mujoco.MjData(fmodel)
    _set(fmodel, d, ["q1", "psi1"], [0.7, 0.2])
    mujoco.mj_forward(fmodel, d)
    assert d.ten_length[0] == pytest.approx(0.5, abs=1e-12)


def _random_plan(system, seed, t_f=0.2, intervals=10):
    rng = np.random.default_rng(seed)
    vmax = system.params.motor_velocity_max
    U = rng.uniform(-vmax, vmax, (intervals, system.n))
    modes = [Mode.parse("-".join("SEA" if rng.random() < 0.5 else "DEC" for _ in range(system.n)), system.n)
             for _ in range(2)]
    if modes[0] == modes[1]:
        modes[1] = Mode.parse("-".join("DEC" if c.name == "SEA" else "SEA" for c in modes[0].clutches), system.n)
    return Controls(np.linspace(0, t_f, intervals + 1), U), Schedule(((0.0, modes[0]), (0.6 * t_f, modes[1])))


@pytest.mark.parametrize("n", [1, 2, 3])
def test_ideal_replays_agree_with_bistiffs_simulator(n):
    """Random commands and a switch with its jump, on 1-3 links: the links' motion within 1e-3 rad and
    rad/s all along and the final TCP speed within 1e-3 relative (the paper's robot: 5e-6, docs/mujoco.md)."""
    links = tuple(b.LinkParams(mass=1.0 + 0.5 * i, length=0.4 - 0.05 * i, inertia=0.02) for i in range(n))
    system = b.BsaSystem(b.ChainParams(links=links), b.BsaParams(stiffness=(80.0,) * n, spring_inertia=(2e-3,) * n))
    controls, schedule = _random_plan(system, seed=n)
    ours = simulate(system, system.rest_state(), controls, schedule, samples_per_interval=10)
    theirs = replay(system, system.rest_state(), controls, schedule).trajectory
    for i in range(1, n + 1):
        for name in (f"q{i}", f"dq{i}", f"psi{i}"):
            np.testing.assert_allclose(theirs[name], np.interp(theirs.t, ours.t, ours[name]), atol=1e-3)
    assert theirs.final("v_tcp") == pytest.approx(ours.final("v_tcp"), rel=1e-3)


@pytest.mark.parametrize("kind", ["sea", "vsa"])
def test_sea_and_vsa_replays_agree(kind):
    chain = b.paper_chain()
    system = b.SeaSystem(chain, b.paper_sea()) if kind == "sea" else b.VsaSystem(chain, b.paper_vsa())
    rng = np.random.default_rng(3)
    lo, hi = system.input_bounds()
    controls = Controls(np.linspace(0, 0.2, 11), rng.uniform(0.5 * lo, 0.5 * hi, (10, system.nu)))
    x0 = system.rest_state()
    if kind == "vsa":
        x0[list(system.state_names).index("k1")] = 60.0
        x0[list(system.state_names).index("k2")] = 40.0
    ours = simulate(system, x0, controls, samples_per_interval=10)
    theirs = replay(system, x0, controls).trajectory
    assert theirs.final("v_tcp") == pytest.approx(ours.final("v_tcp"), rel=1e-4)
    np.testing.assert_allclose(theirs["q2"], np.interp(theirs.t, ours.t, ours["q2"]), atol=1e-4)


def test_a_friction_brake_sticks_until_exactly_its_capacity():
    """One link hanging, its brake engaged (M = 30 Nm) and the motor winding the spring at 2 rad/s: the spring
    torque 100 * 2 t reaches the capacity at t* = 0.15 s. Before it the rotor does not move (MuJoCo's noslip
    makes sticking sticking), after it the brake slips at its capacity, as in bistiff's friction simulator."""
    from bistiff.actuators.friction import FrictionModel
    from bistiff.simulate.clutch_commands import ClutchCommands
    from bistiff.simulate.friction import simulate_friction

    chain = b.ChainParams(links=(b.LinkParams(mass=1.0, length=0.4, inertia=0.02),))
    system = b.BsaSystem(chain, b.BsaParams(stiffness=(100.0,), spring_inertia=(1e-3,), motor_velocity_max=2.0))
    controls = Controls(np.linspace(0, 0.25, 26), np.full((25, 1), 2.0))
    schedule = Schedule.of((0.0, "DEC"))
    clutch = ClutchParams(torque_max=30.0, t_separate=0.02, t_connect=0.02)
    commands = ClutchCommands.from_schedule(schedule, clutch)
    tr = replay(system, system.rest_state(), controls, schedule, MjcfOptions(clutch="friction"),
                commands=commands).trajectory
    t, psi = tr.t, tr["psi1"]
    assert np.abs(psi[t < 0.149]).max() < 1e-7  # stuck, to the solver's tolerance
    assert psi[-1] > 1e-2  # slipping after t*
    ref = simulate_friction(FrictionModel(system), system.rest_state(), controls, commands, samples_per_interval=100)
    slip = next(e.t for e in ref.events if e.kind == "slip")
    assert slip == pytest.approx(0.15, abs=1e-6)
    moved = t[np.argmax(np.abs(psi) > 1e-6)]
    assert moved == pytest.approx(slip, abs=2e-3)
    spring = 100.0 * (tr["theta1"] - psi)  # what the stuck brake held when it let go: its capacity
    assert np.interp(moved, t, spring) == pytest.approx(30.0, rel=1e-2)
    # slipping, the rotor accelerates under spring minus capacity: the same motion in both engines
    np.testing.assert_allclose(psi, np.interp(t, ref.t, ref["psi1"]), atol=1e-4)
    assert tr.final("psi1") == pytest.approx(ref.final("psi1"), rel=2e-3)


def test_what_the_export_refuses():
    with pytest.raises(ExportError, match="rigid"):
        mjcf(b.RigidSystem(b.paper_chain()))
    with pytest.raises(ExportError, match="only a BSA has clutches"):
        mjcf(b.SeaSystem(b.paper_chain(), b.paper_sea()), MjcfOptions(clutch="friction"))
    with pytest.raises(ExportError, match="timestep"):
        MjcfOptions(timestep=0.5)
    with pytest.raises(ExportError, match="solref"):
        MjcfOptions(timestep=1e-3, solref=(1e-4, 1.0))
    with pytest.raises(ExportError, match="clutch"):
        MjcfOptions(clutch="magnetic")


def test_run_writes_the_mujoco_contract(tmp_path):
    """`bistiff run` replays its plan in MuJoCo by default: DIR/mujoco/ with model.xml (loadable alone),
    trajectory.csv (bistiff's column names) and summary.json (the issue's keys), and the run's summary says it."""
    from bistiff.cli import main

    exp = paper_experiment(tmp_path, intervals="[10, 5]")
    assert main(["run", str(exp), "--out", str(tmp_path / "o")]) == 0
    d = tmp_path / "o" / "mujoco"
    s = json.loads((d / "summary.json").read_text())
    for key in ("v_tcp_bistiff", "v_tcp_mujoco", "rel_diff", "clutch_model", "timestep", "solref",
                "noslip_iterations", "mujoco_version", "wall_seconds"):
        assert key in s, key
    assert s["clutch_model"] == "ideal" and s["mujoco_version"] == mujoco.__version__
    assert abs(s["rel_diff"]) <= 5e-4  # the goal at the default settings (measured 5e-6: docs/mujoco.md)
    run = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert run["mujoco"]["rel_diff"] == s["rel_diff"] and s["v_tcp_bistiff"] == run["replay_v_tcp"]
    model = mujoco.MjModel.from_xml_path(str(d / "model.xml"))  # stand-alone: what the viewer opens
    assert model.njnt == 4
    header = (d / "trajectory.csv").read_text().splitlines()[0].split(",")
    states = (tmp_path / "o" / "states.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["t", "mode"] and set(header) - {"tcp_vx", "tcp_vy"} <= set(states)
    assert {"q1", "q2", "psi1", "psi2", "dq1", "dq2", "theta1", "theta2", "v_tcp"} <= set(header)
    # the command on the same folder writes the same (and says it on stdout)
    assert main(["mujoco", str(tmp_path / "o")]) == 0
    assert json.loads((d / "summary.json").read_text())["v_tcp_mujoco"] == pytest.approx(s["v_tcp_mujoco"], rel=1e-12)


def test_bad_folders_are_one_line_errors(tmp_path, capsys):
    from bistiff.cli import main

    assert main(["mujoco", str(tmp_path / "absent")]) == 2
    assert capsys.readouterr().err.strip() == f"bistiff: error: {tmp_path / 'absent'}: no such folder"
    (tmp_path / "summary.json").write_text("{}")
    assert main(["mujoco", str(tmp_path / "summary.json")]) == 2
    assert capsys.readouterr().err.strip() == f"bistiff: error: {tmp_path / 'summary.json'}: is a file, not a folder"
    (tmp_path / "empty").mkdir()
    assert main(["mujoco", str(tmp_path / "empty")]) == 2
    assert "no plans.json" in capsys.readouterr().err  # the manifest of the plans a command wrote
    run = tmp_path / "run"
    exp = paper_experiment(tmp_path)
    assert main(["run", str(exp), "--out", str(run), "--no-mujoco"]) == 0
    assert not (run / "mujoco").exists()
    (run / "controls.csv").unlink()
    capsys.readouterr()
    assert main(["mujoco", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no controls.csv" in err[0]
    assert not (run / "mujoco").exists()  # nothing half-written


def test_mujoco_missing_is_an_exit_3_and_writes_nothing(tmp_path, capsys, monkeypatch):
    import sys

    from bistiff.cli import main

    exp = paper_experiment(tmp_path)
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` raises ImportError
    assert main(["run", str(exp), "--out", str(tmp_path / "o")]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("bistiff: MuJoCo is not available") and "--no-mujoco" in err[-1]
    assert not (tmp_path / "o").exists()


def test_a_rigid_run_says_why_it_has_no_mujoco_replay(tmp_path):
    from bistiff.cli import main

    exp = paper_experiment(tmp_path, name="r", kind="rigid", intervals="8")
    assert main(["run", str(exp), "--out", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert "rigid" in s["mujoco"]["skipped"] and not (tmp_path / "o" / "mujoco").exists()


def test_discovers_best_is_replayed(tmp_path, capsys):
    import tomllib

    from bistiff.cli import main
    from bistiff.discover import discover
    from tests.helpers.files import BASE

    data = tomllib.loads(BASE.replace("intervals = [8, 4]", "intervals = [4, 2]"))
    discover(data, tmp_path / "d", max_length=1, intervals_per_stage=6, workers=1)
    assert main(["mujoco", str(tmp_path / "d")]) == 0
    m = json.loads((tmp_path / "d" / "mujoco" / "summary.json").read_text())
    assert m["plan"] == "best" and abs(m["rel_diff"]) <= 5e-4
    assert "best: v_TCP(t_f)" in capsys.readouterr().out  # the result on stdout
    from tests.helpers.round_trip import assert_round_trip

    assert_round_trip(tmp_path / "d", tmp_path / "back")  # and its controls go back into `bistiff simulate`


def test_a_model_mujoco_refuses_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    """MuJoCo failing to compile the export (the installed MuJoCo, not the user's input): exit 3 naming it,
    nothing written."""
    import importlib

    from bistiff.cli import main

    replay_module = importlib.import_module("bistiff.mujoco.replay")  # the module (the package exports its function)

    exp = paper_experiment(tmp_path)
    monkeypatch.setattr(replay_module, "mjcf", lambda *a, **k: "<mujoco><worldbody><body><joint type='nope'/>"
                                                               "</body></worldbody></mujoco>")
    assert main(["run", str(exp), "--out", str(tmp_path / "o")]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("bistiff: MuJoCo refused the exported model (XML Error: invalid keyword: 'nope'")
    assert not (tmp_path / "o").exists()


def test_a_replay_that_disagrees_says_so(tmp_path, capsys, monkeypatch):
    """Beyond its tolerance (5e-4 on ideal clutches) MuJoCo's replay prints a warning with the likely cause and
    the remedy and writes ``agrees: false``: `bistiff mujoco` with a step too coarse for the motion, and a
    command whose summary records it (the tolerance tightened here, so the default step disagrees)."""
    from bistiff.cli import main
    from bistiff.engine.second_opinion import AGREEMENT

    exp = paper_experiment(tmp_path, extra='[simulate]\ncontrols = "constant"\nconstant = [2.0, 2.0]\n'
                                            'switch_times = [0.0, 0.1]\n')
    assert main(["simulate", str(exp), "--out", str(tmp_path / "o"), "--no-mujoco"]) == 0
    capsys.readouterr()
    assert main(["mujoco", str(tmp_path / "o"), "--timestep", "0.01", "--out", str(tmp_path / "coarse")]) == 0
    out, err = capsys.readouterr()
    s = json.loads((tmp_path / "coarse" / "mujoco" / "summary.json").read_text())
    assert s["agrees"] is False and s["tolerance"] == 5e-4 and abs(s["rel_diff"]) > 5e-4
    (warning,) = [ln for ln in err.splitlines() if ln.startswith("warning: MuJoCo disagrees")]
    assert "0.01 s step" in warning and "--timestep 0.001" in warning
    assert "disagrees, beyond 0.0005" in out
    assert main(["mujoco", str(tmp_path / "o"), "--out", str(tmp_path / "fine")]) == 0
    assert json.loads((tmp_path / "fine" / "mujoco" / "summary.json").read_text())["agrees"] is True
    assert "warning" not in capsys.readouterr().err
    monkeypatch.setitem(AGREEMENT, "ideal", 1e-12)
    assert main(["simulate", str(exp), "--out", str(tmp_path / "strict"), "--force"]) == 0
    assert json.loads((tmp_path / "strict" / "summary.json").read_text())["mujoco"]["agrees"] is False
    assert "warning: MuJoCo disagrees" in capsys.readouterr().err
