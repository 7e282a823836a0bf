"""Simulation 3 end to end (quick sweep): contract keys, physics of the result, figures."""

import pytest

from tests.conftest import reproduce_quick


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
