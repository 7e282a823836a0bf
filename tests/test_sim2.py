"""Simulation 2 at smoke size: case contract, target reached, launch metrics on known signals."""

import numpy as np
import pytest

from bistiff.experiments.sim2 import launch_metrics
from bistiff.simulate.trajectory import Trajectory
from tests.conftest import reproduce_quick

KEYS = ("actuator", "t_f", "v_tcp", "effort", "ipopt_status", "solve_seconds", "launch_seconds", "oscillations")


@pytest.fixture(scope="module")
def sim2(tmp_path_factory):
    return reproduce_quick("sim2", tmp_path_factory)


def test_cases_contract(sim2):
    d, s = sim2
    cases = s["cases"]
    assert {(c["actuator"], c["t_f"]) for c in cases} == {("bsa", 0.2), ("bsa", 0.4), ("vsa", 0.2), ("vsa", 0.4)}
    for c in cases:
        for k in KEYS:
            assert k in c, k
        if c["success"]:
            assert c["v_tcp"] == pytest.approx(3.0, abs=1e-5)
            assert 0 < c["launch_seconds"] <= c["t_f"]
    assert (d / "fig12_bsa.png").exists() and (d / "fig12_vsa.pdf").exists()
    assert (d / "bsa_energies_tf0.2.csv").exists()


def _traj(t, Ep):
    z = np.zeros_like(t)
    return Trajectory(t=t, columns={"E_gravity_potential": z, "E_spring_potential_1": Ep}, mode=("x",) * t.size,
                      segments=(), events=())


def test_launch_metrics_counts_swings():
    t = np.linspace(0, 1, 2001)
    ramp = _traj(t, np.where(t < 0.9, t, 0.9 - 10 * (t - 0.9)))  # one wind-up, then release
    m = launch_metrics(ramp)
    assert m["oscillations"] == 0 and m["launch_seconds"] == pytest.approx(0.1, abs=1e-3)
    swing = _traj(t, (0.3 + t) * (1 + np.sin(2 * np.pi * 5 * t)) * (t < 0.95))  # 5 growing swings, the last the peak
    assert launch_metrics(swing)["oscillations"] == 4
