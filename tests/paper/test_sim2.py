"""Simulation 2 at smoke size: case contract, target reached, launch metrics on known signals."""

import numpy as np
import pytest

from bistiff.paper.sim2 import launch_metrics
from bistiff.simulate.trajectory import Trajectory
from tests.helpers.runs import reproduce_quick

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
        assert c["success"], c  # every case must solve: a failed solve is not a pass
        assert c["v_tcp"] == pytest.approx(3.0, abs=1e-5)
        assert 0 < c["launch_seconds"] <= c["t_f"]
    assert (d / "fig12_bsa.png").exists() and (d / "fig12_vsa.pdf").exists()
    assert (d / "bsa_energies_tf0.2.csv").exists()


def test_the_two_sweeps_in_two_processes_are_the_sweeps_one_after_the_other(sim2):
    """``reproduce sim2`` runs the BSA's and the VSA's sweeps in two processes: the same cases, in the same
    order, to the last digit, as one process running them in turn (``workers = 1``, as ``reproduce all`` does)."""
    from bistiff.paper.sim2 import Sim2Config, run

    lines: list[str] = []
    serial = [c.row() for c in run(Sim2Config.quick(), progress=lines.append, workers=1)]
    keys = ("actuator", "t_f", "v_tcp", "effort", "ipopt_status", "iterations", "switch_times", "start", "tried",
            "launch_seconds", "oscillations")
    assert [{k: c[k] for k in keys} for c in sim2[1]["cases"]] == [{k: c[k] for k in keys} for c in serial]
    assert len(lines) == len(serial) and lines[0].startswith("sim2: bsa t_f = 0.2 s: Solve_Succeeded")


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


def test_efforts_never_increase_with_the_horizon(sim2):
    """Resting first is free (at rest, springs relaxed, zero input), so the minimum effort is non-increasing
    in t_f; the sweep reports each case's upper bound (the least effort of a shorter horizon) and meets it."""
    _, s = sim2
    for kind in ("bsa", "vsa"):
        rows = sorted((c for c in s["cases"] if c["actuator"] == kind), key=lambda c: c["t_f"])
        assert rows[0]["effort_upper_bound"] is None
        for a, b in zip(rows, rows[1:], strict=False):
            assert b["effort_upper_bound"] == pytest.approx(min(r["effort"] for r in rows if r["t_f"] < b["t_f"]))
            assert b["effort"] <= b["effort_upper_bound"] * (1 + 1e-6), (kind, a, b)


def test_rest_first_is_the_same_motion_later(bsa):
    """A solution padded with rest at the start reaches the same speed at the same effort (replayed)."""
    from bistiff.ocp import Collocation, MinEffort, OcpProblem, solve
    from bistiff.simulate import simulate

    r = solve(OcpProblem(system=bsa, t_f=0.3, objective=MinEffort(target_speed=2.0), modes=("SEA-DEC", "DEC-SEA")),
              Collocation(intervals=(16, 8)))
    p = r.rest_first(0.1)
    assert p.t_f == pytest.approx(0.4, abs=r.durations[0] / 16)
    assert p.switch_times[0] == pytest.approx(r.switch_times[0] + (p.t_f - r.t_f))
    a = simulate(bsa, r.x0, r.controls(), r.schedule())
    b = simulate(bsa, p.x0, p.controls(), p.schedule())
    assert b.final("v_tcp") == pytest.approx(a.final("v_tcp"), rel=1e-9)
    assert b.final("W_motor") == pytest.approx(a.final("W_motor"), rel=1e-9, abs=1e-12)
    assert np.abs(b["q1"][b.t <= p.t_f - r.t_f]).max() == 0.0  # it rests, exactly
