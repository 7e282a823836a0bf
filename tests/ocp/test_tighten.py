"""Limits hold between collocation points (issue 28, item 2): the peaks are measured on the replayed motion too,
and a plan whose replay passes a limit is re-solved with that bound tightened until the replay holds it."""

import json

import numpy as np
import pytest

import bistiff as b
from bistiff.cli import main
from bistiff.ocp import Collocation, IpoptOptions, MaxTcpSpeed, OcpProblem, solve
from bistiff.ocp.problem import Limits
from bistiff.ocp.tighten import RTOL, hold_on_replay, replay_peaks
from tests.helpers.files import paper_experiment

MODES = ("SEA-DEC", "DEC-SEA")


@pytest.fixture(scope="module")
def limited():
    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=MODES,
                    limits=Limits(link_speed=8.0, spring_energy=3.0))
    method = Collocation(intervals=(20, 10))
    return bsa, pr, method, solve(pr, method, IpoptOptions())


def test_replay_peaks_are_the_replays_own_values(limited):
    """Against the replay's columns, computed independently: |dq_i|, 1/2 K (theta_i - psi_i)^2."""
    bsa, _, _, res = limited
    tr = res.replay(bsa)
    peaks = replay_peaks(bsa, tr)
    np.testing.assert_allclose(peaks["link_speed"], [np.abs(tr[f"dq{i}"]).max() for i in (1, 2)], rtol=1e-12)
    energy = [(0.5 * 100.0 * (tr[f"theta{i}"] - tr[f"psi{i}"]) ** 2).max() for i in (1, 2)]
    np.testing.assert_allclose(peaks["spring_energy"], energy, rtol=1e-12)


def test_the_collocation_points_hold_a_limit_the_replay_passes(limited):
    """The defect: every collocation point keeps 8 rad/s, the replay does not (what the robot would see)."""
    bsa, _, _, res = limited
    assert max(res.peaks["link_speed"]) <= 8.0 * (1 + 1e-6)
    assert max(replay_peaks(bsa, res.replay(bsa))["link_speed"]) > 8.0 * (1 + RTOL)


def test_the_held_plan_keeps_every_limit_on_its_replay(limited):
    bsa, pr, method, res = limited
    held = hold_on_replay(pr, method, IpoptOptions(), res)
    assert held.rounds and held.result.success
    peaks = replay_peaks(bsa, held.replay)
    assert max(peaks["link_speed"]) <= 8.0 * (1 + RTOL) and max(peaks["spring_energy"]) <= 3.0 * (1 + RTOL)
    assert held.result.v_tcp <= res.v_tcp + 1e-9  # tighter bounds cannot be faster
    assert min(held.solved_with.per_joint("link_speed", 2)) < 8.0  # solved with a tighter bound, reported


def test_run_reports_the_replayed_peaks_and_holds_them(tmp_path):
    exp = paper_experiment(tmp_path, name="l", intervals="[20, 10]", extra="[limits]\nlink_speed = 8.0\n")
    assert main(["run", str(exp), "--out", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    lim = s["limits"]["link_speed"]
    assert max(lim["replay_max"]) <= 8.0 * (1 + RTOL) and lim["limit"] == [8.0, 8.0]
    assert min(lim["solved_with"]) < 8.0 and s["limit_rounds"][0]["ipopt_status"] == "Solve_Succeeded"


def test_the_limits_table_of_the_docs_is_what_the_code_gives():
    """Issue 28, item 5: docs/experiment-files.md's table of Simulation 1 under each limit (written by
    benchmarks/studies/limits.py) against the table a fresh computation gives, number by number."""
    from benchmarks.studies import limits as lt

    from tests.helpers.paths import ROOT, docs_numbers

    dn = docs_numbers()
    text = (ROOT / "docs/experiment-files.md").read_text()
    mo = next(m for m in dn.BLOCK.finditer(text) if "limits.table" in m["args"])
    marker = dn.Marker.parse(mo["args"], inline=False)
    count, drift = dn.compare(mo["body"], lt.table({"rows": lt.rows()}), marker)
    assert not drift, drift
    assert count >= 20  # four cases, five numbers each at least
