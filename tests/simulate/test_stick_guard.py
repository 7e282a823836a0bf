"""A stuck clutch never transmits more than its capacity (issue 28, item 1): the friction simulator searches
the dense output for stick-to-slip events its guards cannot see (a crossing and return within one step), as
it does for slip-velocity zeros."""

from types import SimpleNamespace

import numpy as np
import pytest

import bistiff as b
from bistiff.actuators.friction import FrictionModel
from bistiff.hybrid.modes import clutch_names
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.friction import simulate_friction
from bistiff.simulate.inputs import load_controls_csv
from bistiff.simulate.stick_slip import StickSlip
from tests.helpers.paths import ROOT

PLAN = ROOT / "tests" / "data" / "sim3_friction_optimized_30_controls.csv"


def test_on_simulation_3s_friction_optimised_plan_no_stuck_clutch_exceeds_its_capacity():
    """Clutch D (joint 2's coupling) reaches its 30 Nm at 0.1666 s, just after its connect ramp: it slips there
    (it stayed stuck for 1.6 ms at up to 30.0205 Nm before)."""
    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    controls, schedule = load_controls_csv(PLAN)
    clutch = b.ClutchParams(torque_max=30.0, t_separate=0.02, t_connect=0.02, engage="with_release")
    commands = ClutchCommands.from_schedule(schedule, clutch)
    tr = simulate_friction(FrictionModel(bsa), bsa.rest_state(), controls, commands, samples_per_interval=10)
    for nm in clutch_names(2):
        stuck = tr[f"stick_{nm}"] > 0.5
        excess = np.abs(tr[f"zeta_{nm}"]) - tr[f"M_{nm}"]
        assert not stuck.any() or excess[stuck].max() <= 1e-8, (nm, excess[stuck].max())
    slips = [e for e in tr.events if "D slips" in e.detail]
    assert slips and slips[0].t == pytest.approx(0.16662, abs=1e-4)


def test_a_torque_that_passes_the_capacity_within_one_step_is_found():
    """A synthetic piece of one step: the stuck clutch's torque rises above its capacity and falls back before
    the step ends, so its guard sees no crossing; the search finds the crossing, to the root finder's accuracy."""
    run = StickSlip.__new__(StickSlip)
    run.n2, run.torque_tol, run.mask = 2, 1e-9, 0b01  # clutch 0 sticks
    run.sticks = lambda j: j == 0
    sol = SimpleNamespace(t=np.array([0.0, 1.0]), sol=lambda t: np.zeros(3))
    # zeta_0(t) = 30 + sin(pi t) - 0.5: above a 30 Nm capacity on (1/6, 5/6), below at both ends of the step
    ev = SimpleNamespace(zeta=lambda t, z: np.array([30.0 + np.sin(np.pi * t) - 0.5, 0.0]),
                         cap=lambda t: np.array([30.0, 30.0]))
    t_j, j = run.missed_slip(sol, ev)
    assert j == 0 and t_j == pytest.approx(1 / 6, abs=1e-9)
    ev_below = SimpleNamespace(zeta=lambda t, z: np.array([29.0, 0.0]), cap=ev.cap)
    assert run.missed_slip(sol, ev_below) is None  # below its capacity throughout: no event


def _run(sticking=(0, 1)):
    run = StickSlip.__new__(StickSlip)
    run.n2, run.torque_tol, run.mask = 2, TOL, 0b11
    run.sticks = lambda j: j in sticking
    return run


TOL = 2.0 ** -30  # exact in binary: 30 + TOL - 30 - TOL is 0
CAP = SimpleNamespace(cap=lambda t: np.array([30.0, 30.0]))


def _ev(*zetas):
    return SimpleNamespace(zeta=lambda t, z: np.array([f(t) for f in zetas]), cap=CAP.cap)


def test_the_missed_slip_search_in_detail():
    """The crossing to the root finder's full accuracy, in a later step of a piece; a piece that starts past the
    capacity slips at its start; of two clutches the earlier, and of two at once the first; a torque that only
    touches capacity + tolerance is no event; a clutch that does not stick is not searched."""
    sol = SimpleNamespace(t=np.array([0.25, 0.5, 1.0]), sol=lambda t: np.zeros(3))
    t_j, j = _run().missed_slip(sol, _ev(lambda t: 30.0 + TOL + (t - 0.6), lambda t: 0.0))  # capacity + tol at 0.6
    assert j == 0 and t_j == pytest.approx(0.6, abs=1e-13)
    assert _run().missed_slip(sol, _ev(lambda t: 31.0, lambda t: 0.0)) == (0.25, 0)  # past it at the start
    early, late = (lambda t: 30.0 + (t - 0.55)), (lambda t: 30.0 + (t - 0.7))
    assert _run().missed_slip(sol, _ev(late, early))[1] == 1
    assert _run().missed_slip(sol, _ev(early, early))[1] == 0
    assert _run(sticking=(1,)).missed_slip(sol, _ev(early, late))[1] == 1  # clutch 0 slips: not searched
    touch = SimpleNamespace(zeta=lambda t, z: np.array([30.0 + TOL, 0.0]), cap=CAP.cap)
    assert _run().missed_slip(sol, touch) is None
