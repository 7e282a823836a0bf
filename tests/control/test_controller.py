"""The controller a robot's loop runs (``bistiff.control.Controller``) and ``bistiff mpc-bench``."""

import json

import numpy as np
import pytest

from bistiff.cli import main
from bistiff.control.controller import Controller, run_loop
from bistiff.experiments.config import shipped, shipped_files


@pytest.fixture(scope="module")
def sim1_controller():
    exp = shipped("sim1")
    return exp, Controller(exp)


def test_in_a_1khz_loop_it_lands_on_the_plan(sim1_controller):
    """On the nominal plant, a step every 5 ms in a 1 kHz loop: the plan's speed within 0.1 %, the switch at the
    first loop sample after the plan's instant; a reset gives the same motion again."""
    exp, ctrl = sim1_controller
    tr, st = run_loop(ctrl)
    plan = ctrl.offline
    assert tr.final("v_tcp") == pytest.approx(plan.v_tcp, rel=1e-3)
    assert [e.t for e in tr.events] == [pytest.approx(np.ceil(plan.switch_times[0] * 1e3) / 1e3, abs=1e-9)]
    assert st["steps"] == 40 and st["feedback_ms"]["median"] > 0
    again, _ = run_loop(ctrl)
    assert again.final("v_tcp") == pytest.approx(tr.final("v_tcp"), rel=1e-12)


def test_on_a_plant_that_lags_and_switches_late_it_commands_ahead_and_lands_on_the_plan():
    """[actuator] motor_lag and clutch_latency: the controller's model has the lag as a state (the measured state
    ends with the motor velocities), each switch is commanded the latency before the plan's instant and the plant
    switches that much after the command: the plan's speed within 0.1 %."""
    from bistiff.experiments.config import loads

    lag, latency = 0.005, 0.003
    exp = loads(shipped_files()["sim1"].read_text().replace("motor_velocity_max = 2.0 # rad/s",
                f"motor_velocity_max = 2.0\nmotor_lag = {lag}\nclutch_latency = {latency}"))
    ctrl = Controller(exp, compiled=False)
    assert ctrl.problem.system.nx == 12 and ctrl.latency == latency
    held = ctrl.feedback(0.0, ctrl.problem.system.rest_state())
    assert held.switch_at == pytest.approx(ctrl.offline.switch_times[0] - latency)
    tr, st = run_loop(ctrl)
    assert tr.final("v_tcp") == pytest.approx(ctrl.offline.v_tcp, rel=1e-3)
    commanded = np.ceil((ctrl.offline.switch_times[0] - latency) * 1e3 - 1e-6) / 1e3  # the first loop sample after
    assert [e.t for e in tr.events] == [pytest.approx(np.ceil((commanded + latency) * 1e3 - 1e-6) / 1e3, abs=1e-9)]
    assert st["steps"] > 30


def test_between_steps_it_plays_the_plan_and_at_a_step_it_solves(sim1_controller):
    exp, ctrl = sim1_controller
    ctrl.reset()
    x0 = exp.problem().system.rest_state()
    held = ctrl.feedback(0.0, x0)  # nothing prepared: the plan's command
    assert np.allclose(held.u, ctrl.offline.controls()(0.0)[:2]) and ctrl.statistics()["steps"] == 0
    assert held.switch_at == pytest.approx(ctrl.offline.switch_times[0])
    ctrl.prepare(0.005)
    x = x0.copy()
    x[8] += 0.01  # measured off the plan
    cmd = ctrl.feedback(0.005, x)
    assert ctrl.statistics()["steps"] == 1 and cmd.mode == exp.modes[0]
    # the switch moves, by the durations' trust region at most (5 ms, to the rounding of the sums)
    assert cmd.switch_at is not None and abs(cmd.switch_at - ctrl.offline.switch_times[0]) <= 0.005 + 1e-9


def test_mpc_bench_prints_its_histogram_and_writes_its_file(tmp_path, capsys):
    assert main(["mpc-bench", "sim1", "--out", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert "MPC steps every 5 ms in a 1000 Hz loop" in out and "feedback (measurement to command): median" in out
    assert out.count(" ms | ") == 10  # the histogram's bins
    s = json.loads((tmp_path / "b" / "mpc_bench.json").read_text())
    for key in ("v_tcp", "v_tcp_plan", "steps", "feedback_ms", "prepare_ms", "feedback_ms_steps", "provenance"):
        assert key in s, key
    assert len(s["feedback_ms_steps"]) == s["steps"] == 40


def test_mpc_bench_refuses_what_it_cannot_run(tmp_path, capsys):
    assert main(["mpc-bench", "sim1", "--period", "0"]) == 2
    assert "--period 0 s" in capsys.readouterr().err
    path = tmp_path / "limited.toml"
    path.write_text(shipped_files()["sim1"].read_text() + "\n[limits]\nclutch_torque = 30.0\n")
    assert main(["mpc-bench", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "limits" in err[0]
