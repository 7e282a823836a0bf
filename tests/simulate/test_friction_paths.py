"""Every path through the frictional clutch logic, against closed forms.

One BSA joint without gravity, the motor still (theta fixed) and the link at rest: the spring inertia J_s
on its brake A is a linear oscillator with Coulomb friction, J_s psi'' = K (theta - psi) - M s, whose
pieces are cosines with omega = sqrt(K / J_s). Release at the start (settle), slip from a nonzero
velocity, the slip reversing at its stop (try_stick's reverse branch), sticking exactly at the stop, a
clutch engaging from zero capacity matched or slipping, an open clutch that must never act: each with the
times, positions and dissipation the closed form gives.
"""

import re

import numpy as np
import pytest

import bistiff as b
from bistiff.actuators.friction import FrictionModel
from bistiff.errors import ZenoError
from bistiff.simulate import Controls
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.friction import simulate_friction

K, JS = 100.0, 0.005
W = np.sqrt(K / JS)  # rad/s


@pytest.fixture(scope="module")
def joint():
    chain = b.ChainParams(links=(b.LinkParams(mass=1.0, length=0.5, inertia=0.01),), gravity=0.0)
    return FrictionModel(b.BsaSystem(chain, b.BsaParams(stiffness=(K,), spring_inertia=(JS,))))


def held(t_end, hold="constant"):
    """The motor still over [0, t_end]."""
    n = 1 if hold == "constant" else 2
    return Controls(np.array([0.0, t_end]), np.zeros((n, 1)), hold=hold)


def brake_only(M):
    """Brake A at M Nm throughout, coupling B open."""
    return ClutchCommands(names=("A", "B"), times=(np.array([0.0]), np.array([0.0])),
                          values=(np.array([M]), np.array([0.0])))


def x0(theta=0.0, psi=0.0, dpsi=0.0):
    return np.array([theta, psi, 0.0, dpsi, 0.0])  # theta, psi, q, dpsi, dq


def coulomb_holds(tr):
    for c in ("A", "B"):
        stick, zeta, M, g = tr[f"stick_{c}"] == 1, tr[f"zeta_{c}"], tr[f"M_{c}"], tr[f"g_{c}"]
        assert np.all(np.abs(zeta[stick]) <= M[stick] + 1e-9), c
        slip = ~stick & (M > 0)
        np.testing.assert_allclose(np.abs(zeta[slip]), M[slip], rtol=1e-12, atol=1e-12)
        # against the slip (eq. 13), but inside the hysteresis band |g| <= v_tol of a slip that starts at g = 0
        assert np.all(zeta[slip] * g[slip] <= tr.meta["v_tol"] * M[slip] * (1 + 1e-9) + 1e-12), c
    bal = tr["E_total"] - tr["E_total"][0] - tr["W_motor"] + tr["W_friction"] - tr["E_projections"]
    assert np.abs(bal).max() <= 1e-8  # J; achieved 2.5e-9 (16 events in the damped swing), most cases ~1e-10


@pytest.mark.parametrize("M", [30.0, 49.5])
def test_release_at_the_start_then_stick_at_the_stop(joint, M):
    """The spring deflected by 0.5 rad needs 50 Nm of the brake; with less it releases at once (settle, with the
    need in the message), psi swings to 2 (theta - M/K) and sticks there at t = pi/omega, where it needs
    K (theta - psi) < M. The friction dissipates M times the travel."""
    tr = simulate_friction(joint, x0(theta=0.5), held(0.05), brake_only(M))
    psi_eq = 0.5 - M / K
    need = f"{50:.4g} Nm > {M:.4g} Nm"
    assert [(e.kind, e.detail) for e in tr.events] == [("slip", f"A slips (needs {need})"), ("stick", "A sticks")]
    assert tr.events[0].t == 0.0
    assert tr.events[1].t == pytest.approx(np.pi / W, abs=1e-10)  # achieved ~1e-13
    before = tr.t < np.pi / W
    np.testing.assert_allclose(tr["psi1"][before], psi_eq * (1 - np.cos(W * tr.t[before])), atol=1e-10)
    np.testing.assert_allclose(tr["psi1"][~before], 2 * psi_eq, atol=1e-10)
    assert tr.final("W_friction") == pytest.approx(M * 2 * psi_eq, rel=1e-9)
    assert tr["stick_A"][0] == 0 and tr["stick_A"][-1] == 1
    assert tr.final("zeta_A") == pytest.approx(-K * (0.5 - 2 * psi_eq), abs=2e-7)  # Nm; achieved 1.7e-9
    assert all(e.energy_jump == pytest.approx(0.0, abs=1e-12) for e in tr.events)
    coulomb_holds(tr)


@pytest.mark.parametrize("M, theta", [(50.0, 0.5), (0.5, 0.0)])
def test_a_brake_that_can_hold_never_moves(joint, M, theta):
    """Exactly at capacity (50 Nm for 50 Nm) or with nothing to hold (a weak brake, 0.5 Nm, at rest): it sticks
    from the start and no event ever happens."""
    tr = simulate_friction(joint, x0(theta=theta), held(0.05), brake_only(M))
    assert tr.events == ()
    assert np.all(tr["stick_A"] == 1)
    np.testing.assert_allclose(tr["psi1"], 0.0, atol=1e-14)


def test_slip_from_speed_reverses_at_its_stop_then_sticks(joint):
    """psi thrown at -10 rad/s against a 3 Nm brake: it slips, stops where the spring needs more than 3 Nm, so the
    slip reverses (a stick that the joint solve cannot hold: "stick" then "reverse" at the same instant), swings
    half a period about -M/K and sticks where the spring needs less than M. Every instant from the closed form."""
    M, v0 = 3.0, -10.0
    c = M / K
    wt1 = np.arctan(-v0 / (c * W))  # the first stop: psi' = c w sin(wt) + v0 cos(wt) = 0
    t1 = wt1 / W
    psi1 = c * (1 - np.cos(wt1)) + v0 / W * np.sin(wt1)
    assert K * abs(psi1) > M  # the reverse case
    t2, psi2 = t1 + np.pi / W, 2 * (-c) - psi1
    assert K * abs(psi2) < M  # then it holds
    tr = simulate_friction(joint, x0(dpsi=v0), held(0.06), brake_only(M), v_tol=1e-3)
    kinds = [(e.kind, e.detail) for e in tr.events]
    assert kinds == [("stick", "A sticks"), ("reverse", "A slip reverses"), ("stick", "A sticks")]
    assert tr.events[0].t == tr.events[1].t == pytest.approx(t1, abs=1e-10)
    assert tr.events[2].t == pytest.approx(t2, abs=1e-10)
    assert all(e.energy_jump == pytest.approx(0.0, abs=1e-12) for e in tr.events)
    first, second = tr.t < t1, (tr.t > t1) & (tr.t < t2)
    tt = tr.t[first]
    np.testing.assert_allclose(tr["psi1"][first], c * (1 - np.cos(W * tt)) + v0 / W * np.sin(W * tt), atol=1e-10)
    np.testing.assert_allclose(tr["psi1"][second], -c + (psi1 + c) * np.cos(W * (tr.t[second] - t1)), atol=1e-10)
    np.testing.assert_allclose(tr["psi1"][tr.t > t2], psi2, atol=1e-10)
    assert tr.final("W_friction") == pytest.approx(M * (-psi1 + (psi2 - psi1)), rel=1e-9)
    assert not any(e.detail.startswith("B") for e in tr.events)  # the open coupling never acts
    coulomb_holds(tr)


def test_slip_from_speed_sticks_at_its_stop(joint):
    """psi thrown at -1 rad/s against 30 Nm: it stops at psi' = 0, where the spring needs far less than 30 Nm, and
    sticks exactly there (the zero crossing located, not the v_tol band: no projection energy)."""
    M, v0 = 30.0, -1.0
    c = M / K
    t1 = np.arctan(-v0 / (c * W)) / W
    tr = simulate_friction(joint, x0(dpsi=v0), held(0.03), brake_only(M), v_tol=1e-3)
    assert [(e.kind, e.t) for e in tr.events] == [("stick", pytest.approx(t1, abs=1e-10))]
    assert tr.events[0].energy_jump == pytest.approx(0.0, abs=1e-12)
    coulomb_holds(tr)


@pytest.mark.parametrize("dpsi", [0.0, 1.0])
def test_engaging_from_zero_capacity(joint, dpsi):
    """The coupling B ramps 0 -> 30 Nm over [0.01, 0.015] s; the brake is open. Matched (everything at rest) it
    sticks the instant its ramp starts; slipping (psi oscillating after a 1 rad/s kick) it is armed with the
    slip's sign and sticks where psi' = q', exactly (no projection energy, the hysteresis band 1e-3 rad/s)."""
    cmd = ClutchCommands(names=("A", "B"), times=(np.array([0.0]), np.array([0.0, 0.01, 0.015])),
                         values=(np.array([0.0]), np.array([0.0, 0.0, 30.0])))
    tr = simulate_friction(joint, x0(dpsi=dpsi), held(0.05, hold="linear"), cmd, v_tol=1e-3)
    sticks = [e for e in tr.events if e.kind == "stick"]
    assert [e.detail for e in sticks] == ["B sticks"]
    if dpsi == 0.0:
        assert tr.events == tuple(sticks) and sticks[0].t == 0.01
    else:
        assert sticks[0].t > 0.01
        k = np.flatnonzero(tr.t == sticks[0].t)[0]  # the sample before the projection
        assert abs(tr["g_B"][k]) < 1e-9  # the gap reached zero (to the root finder), not the band's edge
    assert sticks[0].energy_jump == pytest.approx(0.0, abs=1e-12)
    assert not any(e.detail.startswith("A") for e in tr.events)  # the open brake never acts
    assert tr["stick_B"][-1] == 1
    coulomb_holds(tr)


def test_output_contract(joint):
    """t_end cuts the horizon; the samples lie on the grid of the shortest control interval over
    ``samples_per_interval`` (default 8) plus every event; the tolerances are recorded; bad x0 is named."""
    M = 30.0
    full = simulate_friction(joint, x0(theta=0.5), Controls(np.linspace(0, 0.04, 5), np.zeros((4, 1))),
                             brake_only(M), rtol=1e-9, atol=1e-10, v_tol=2e-9)
    assert full.meta == {"system": "bsa-friction", "clutches": ["A", "B"], "rtol": 1e-9, "atol": 1e-10,
                         "v_tol": 2e-9}
    for tr, per in ((full, 8), (simulate_friction(joint, x0(theta=0.5), Controls(np.linspace(0, 0.04, 5),
                                                                              np.zeros((4, 1))),
                                                  brake_only(M), samples_per_interval=3), 3)):
        grid = np.linspace(0, 0.04, 4 * per + 1)
        assert all(np.min(np.abs(tr.t - g)) < 1e-15 for g in grid)
        off = np.flatnonzero([np.min(np.abs(grid - t)) > 1e-15 for t in tr.t])  # the ends of pieces:
        for k in off:  # an event, or the slip arming its guard at |g| = v_tol
            assert tr.t[k] in [e.t for e in tr.events] or abs(abs(tr["g_A"][k]) - tr.meta["v_tol"]) < 1e-12, tr.t[k]
    assert np.all(np.diff(full.t) >= 0) and full.t[0] == 0.0 and full.t[-1] == 0.04
    assert len(full.mode) == full.t.size and full["stick_A"].dtype == float
    segs = [(sg.t_start, sg.t_end, str(sg.mode)) for sg in full.segments]  # one per stick set, end to end
    assert segs == [(0.0, full.events[1].t, "{}"), (full.events[1].t, 0.04, "{A}")]
    assert all(str(m) == ("{A}" if t > full.events[1].t else "{}") for t, m in zip(full.t, full.mode, strict=True)
               if t != full.events[1].t)
    cut = simulate_friction(joint, x0(theta=0.5), Controls(np.linspace(0, 0.04, 5), np.zeros((4, 1))),
                            brake_only(M), t_end=0.0137)
    assert cut.t[-1] == 0.0137
    keep = full.t < 0.0137
    np.testing.assert_allclose(cut["psi1"][: keep.sum()], full["psi1"][keep], atol=1e-10)
    with pytest.raises(ValueError, match=re.escape("x0 has 3 entries: the BSA system has 5 states")):
        simulate_friction(joint, np.zeros(3), held(0.01), brake_only(M))


def test_event_limits(joint):
    """The run of the reverse case has 3 events, two at one instant: ``max_events`` = 3 and ``zeno_events`` = 3 let
    it through, 2 stop it, each with its message; a window of 0 s still counts events at one instant."""
    args = (joint, x0(dpsi=-10.0), held(0.06), brake_only(3.0))
    assert len(simulate_friction(*args, max_events=3, zeno_events=3, zeno_window=1.0).events) == 3
    with pytest.raises(ZenoError, match=r"^more than 2 stick/slip events by t = 0\.0\d+ s$"):
        simulate_friction(*args, max_events=2)
    with pytest.raises(ZenoError, match=r"^3 stick/slip events within 1 s at t = .* s \(chattering\)$"):
        simulate_friction(*args, zeno_events=2, zeno_window=1.0)
    with pytest.raises(ZenoError, match=r"^2 stick/slip events within 0 s"):
        simulate_friction(*args, zeno_events=1, zeno_window=0.0)
    assert len(simulate_friction(*args, zeno_events=2, zeno_window=0.0).events) == 3


def test_friction_checks_the_budget(joint):
    import time

    from bistiff.budget import BudgetExceeded, wall_budget

    with wall_budget(1e-6), pytest.raises(BudgetExceeded, match="while simulating the frictional clutches$"):
        time.sleep(1e-3)
        simulate_friction(joint, x0(theta=0.5), held(0.05), brake_only(30.0))


def test_missed_touch_finds_the_first_zero_between_steps(joint):
    """One integrator step over [0, 1] s whose ends are both positive, so no zero-crossing guard fires: clutch A's
    slip velocity dips twice, first staying above zero, then through it; B's dips through zero earlier. The
    search returns B's first zero (found by bisection here), not A's, and not the dip that stays above zero."""
    from types import SimpleNamespace

    from bistiff.simulate.stick_slip import StickSlip

    def g_a(t):
        return 0.52 + 0.5 * np.cos(4 * np.pi * t) - 0.04 * t  # minima 0.01 at t ~ 0.25, -0.01 at t ~ 0.75

    def g_b(t):
        return g_a(t + 0.05)

    def state(t):
        t = np.asarray(t, float)
        dpsi, dq = g_a(t), g_a(t) - g_b(t)  # A's gap is dpsi, B's is dpsi - dq
        return np.array([0 * t, 0 * t, 0 * t, dpsi, dq])

    def first_zero(f, lo, hi):
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if f(mid) > 0 else (lo, mid)
        return lo

    run = StickSlip(joint, held(1.0), brake_only(30.0), v_tol=1e-9, torque_tol=1e-9, max_events=10, zeno_events=10,
                     zeno_window=1e-6)
    run.armed[:] = True
    seg = SimpleNamespace(open_=np.array([False, False]))
    sol = SimpleNamespace(t=np.array([0.0, 1.0]), sol=state)
    s = np.ones(2)
    t_b = first_zero(g_b, 0.6, 0.7)
    t, j = run.missed_touch(sol, seg, s)
    assert j == 1 and t == pytest.approx(t_b, abs=1e-14)
    run.armed[1] = False  # B unarmed: A's zero, past the dip that stays above zero
    t, j = run.missed_touch(sol, seg, s)
    assert j == 0 and t == pytest.approx(first_zero(g_a, 0.65, 0.75), abs=1e-14)
    seg.open_[0] = True  # an open clutch is never searched
    assert run.missed_touch(sol, seg, s) is None


def test_coulomb_damped_swing_loses_2M_over_K_per_half_swing(joint):
    """The spring deflected by 0.5 rad, the brake at 3 Nm: released at once, psi swings about theta -+ M/K, and
    each half swing (pi/omega) loses 2 M/K of deflection. At each stop where K |theta - psi| > M the slip
    reverses; at the first stop within M/K (the 8th: 0.5 - 8 x 0.06 = 0.02 rad) it sticks for good."""
    M = 3.0
    c = M / K
    tr = simulate_friction(joint, x0(theta=0.5), held(0.2), brake_only(M))
    expect = [("slip", f"A slips (needs {50:.4g} Nm > {M:.4g} Nm)", 0.0)]
    for k in range(1, 8):
        expect += [("stick", "A sticks", k * np.pi / W), ("reverse", "A slip reverses", k * np.pi / W)]
    expect.append(("stick", "A sticks", 8 * np.pi / W))
    assert [(e.kind, e.detail) for e in tr.events] == [(k, d) for k, d, _ in expect]
    np.testing.assert_allclose([e.t for e in tr.events], [t for _, _, t in expect], rtol=0, atol=1e-10)
    d_final = (-1) ** 8 * (0.5 - 8 * 2 * c)
    assert tr.final("psi1") == pytest.approx(0.5 - d_final, abs=1e-9)
    swept = sum(0.5 - (2 * k - 1) * c for k in range(1, 9)) * 2  # each half swing travels 2 (|d| - c)
    assert tr.final("W_friction") == pytest.approx(M * swept, rel=1e-9)
    coulomb_holds(tr)


def test_engaging_with_a_small_mismatch_is_an_inelastic_impact(joint):
    """The link coasts at 5e-4 rad/s, psi at rest, both clutches open; the coupling B starts engaging at 0.01 s with
    the mismatch inside the 1e-3 rad/s band: it sticks at once, the velocities jump to the common one that
    conserves the momentum (J_s 0 + J dq = (J_s + J) v, J the link about its joint) and the stick event carries
    the energy lost, 1/2 J_s J / (J_s + J) dq^2, which the books count (E_projections)."""
    J = 0.01 + 1.0 * 0.25**2  # the link about its joint (c.o.m. at mid-link)
    dq = 5e-4
    cmd = ClutchCommands(names=("A", "B"), times=(np.array([0.0]), np.array([0.0, 0.01, 0.015])),
                         values=(np.array([0.0]), np.array([0.0, 0.0, 30.0])))
    tr = simulate_friction(joint, np.array([0.0, 0.0, 0.0, 0.0, dq]), held(0.03), cmd, v_tol=1e-3)
    assert [(e.kind, e.detail, e.t) for e in tr.events] == [("stick", "B sticks", 0.01)]
    loss = 0.5 * JS * J / (JS + J) * dq**2
    assert tr.events[0].energy_jump == pytest.approx(-loss, rel=1e-9)
    assert tr.final("E_projections") == pytest.approx(-loss, rel=1e-9)
    pre, post = np.flatnonzero(tr.t == 0.01)  # the instant is sampled before and after the jump
    assert (tr["dpsi1"][pre], tr["dq1"][pre]) == (0.0, pytest.approx(dq, rel=1e-12))
    assert tr["E_projections"][pre] == 0.0 and tr["E_projections"][post] == pytest.approx(-loss, rel=1e-9)
    assert tr["dq1"][post] == pytest.approx(J * dq / (JS + J), rel=1e-12)
    assert tr["dpsi1"][post] == pytest.approx(tr["dq1"][post], abs=1e-18)
    coulomb_holds(tr)


def test_a_release_that_turns_back_inside_the_band(joint):
    """The motor winds the spring (2 rad/s) until the brake's 30 Nm no longer hold it (theta = 0.3 rad at 0.15 s)
    and turns back 0.1 ms later: psi slips a little, stops and comes back before its slip velocity ever leaves
    the 1e-3 rad/s band, so the slip is caught by the band's lower edge (the unarmed guard) and the brake sticks
    there; the projection from -v_tol to rest dissipates 1/2 J_s v_tol^2."""
    v_tol = 1e-3
    t = np.array([0.0, 0.1501, 0.2])
    tr = simulate_friction(joint, x0(), Controls(t, np.array([[2.0], [-2.0]])), brake_only(30.0), v_tol=v_tol)
    assert [(e.kind, e.detail) for e in tr.events] == [("slip", "A slips"), ("stick", "A sticks")]
    assert tr.events[0].t == pytest.approx(0.15, abs=1e-9)
    assert 0.1501 < tr.events[1].t < 0.151
    k = np.flatnonzero(tr.t == tr.events[1].t)[0]
    assert tr["g_A"][k] == pytest.approx(-v_tol, rel=1e-9)  # caught at the band's edge
    assert 0 < tr["g_A"].max() < v_tol  # never armed
    assert tr.events[1].energy_jump == pytest.approx(-0.5 * JS * v_tol**2, rel=1e-6)
    coulomb_holds(tr)


def test_clutch_commands_from_a_schedule():
    """Every clutch's capacity through a three-switch schedule (20 ms ramps, with_release): the initial mode's
    clutches full and the others open, each switch ramping the released clutch down and the engaged one up,
    the ramps of a clutch switched twice both kept; an advance that lands exactly on the start is allowed, one
    beyond it refused; capacities inside a segment are linear (also on a zero-length one)."""
    from bistiff.simulate import Schedule

    sched = Schedule.of((0.0, "SEA-DEC"), (0.1, "DEC-DEC"), (0.2, "SEA-DEC"), (0.3, "SEA-SEA"))
    cmd = ClutchCommands.from_schedule(sched, b.ClutchParams(torque_max=30.0, t_separate=0.02, t_connect=0.02))
    assert cmd.names == ("A", "B", "C", "D")
    table = {0.0: [0, 30, 30, 0], 0.11: [15, 15, 30, 0], 0.15: [30, 0, 30, 0], 0.21: [15, 15, 30, 0],
             0.25: [0, 30, 30, 0], 0.31: [0, 30, 15, 15], 0.4: [0, 30, 0, 30]}
    for t, want in table.items():
        np.testing.assert_allclose(cmd.capacity(t), want, atol=1e-9, err_msg=str(t))
    np.testing.assert_allclose(cmd.breakpoints(), [0.0, 0.1, 0.12, 0.2, 0.22, 0.3, 0.32], rtol=0, atol=1e-15)
    assert cmd.open_on(0.15, 0.2).tolist() == [False, True, False, True]
    assert cmd.open_on(0.05, 0.35).tolist() == [False, False, False, False]  # D opens and closes inside
    lin = cmd.linear_on(0.1, 0.12)
    np.testing.assert_allclose(lin(0.11), cmd.capacity(0.11), atol=1e-12)
    np.testing.assert_array_equal(cmd.linear_on(0.15, 0.15)(0.15), cmd.capacity(0.15))
    one = ClutchCommands.from_schedule(Schedule.of((0.0, "DEC")), b.ClutchParams())
    assert one.names == ("A", "B") and one.capacity(1.0).tolist() == [30.0, 0.0]
    early = Schedule.of((0.0, "SEA-DEC"), (0.01, "DEC-SEA"))
    at_start = ClutchCommands.from_schedule(early, b.ClutchParams(), advance=0.01)
    assert at_start.capacity(0.0).tolist() == [0.0, 30.0, 30.0, 0.0]  # the ramps start at t0
    np.testing.assert_allclose(at_start.capacity(0.01), [15.0, 15.0, 15.0, 15.0])
    with pytest.raises(ValueError, match=r"^switch at 0\.01 s advanced by 0\.02 s falls before the start 0\.0 s$"):
        ClutchCommands.from_schedule(early, b.ClutchParams(), advance=0.02)


def test_projection_losses_add_up(joint):
    """Engagements with mismatches inside the 1e-3 rad/s band: psi (kicked at 5e-4 rad/s, swinging on its spring)
    meets the brake A ramping up at 0.01 s (it sticks, cannot hold the spring's 3.5e-4 Nm at zero capacity and
    slips back, then sticks at the band's edge), the coasting link meets the coupling B at 0.02 s. Each stick
    carries its own loss and the books carry their sum."""
    cmd = ClutchCommands(names=("A", "B"), times=(np.array([0.0, 0.01, 0.012]), np.array([0.0, 0.02, 0.022])),
                         values=(np.array([0.0, 0.0, 30.0]), np.array([0.0, 0.0, 30.0])))
    tr = simulate_friction(joint, np.array([0.0, 0.0, 0.0, 5e-4, 4e-4]), held(0.03), cmd, v_tol=1e-3)
    assert [(e.kind, e.detail) for e in tr.events] == [("stick", "A sticks"), ("reverse", "A slip reverses"),
                                                        ("stick", "A sticks"), ("stick", "B sticks")]
    assert tr.events[2].energy_jump == pytest.approx(-0.5 * JS * 1e-3**2, rel=1e-6)  # from the band's edge
    jumps = [e.energy_jump for e in tr.events]
    assert sum(j < -1e-12 for j in jumps) == 3
    assert tr.final("E_projections") == pytest.approx(sum(jumps), rel=1e-12)
    coulomb_holds(tr)


def test_engaging_while_slipping_from_rest(joint):
    """At rest at the start, so the open coupling B's slip velocity is zero and its guard unarmed; the deflected
    spring then swings psi, and when B starts engaging at 0.01 s it slips: armed there with the slip's sign, it
    sticks where psi' = q' exactly (no projection energy), not at the edge of the 1e-3 rad/s band."""
    cmd = ClutchCommands(names=("A", "B"), times=(np.array([0.0]), np.array([0.0, 0.01, 0.015])),
                         values=(np.array([0.0]), np.array([0.0, 0.0, 30.0])))
    tr = simulate_friction(joint, x0(theta=0.02), held(0.05), cmd, v_tol=1e-3)
    sticks = [e for e in tr.events if e.kind == "stick"]
    assert sticks and sticks[0].detail == "B sticks" and sticks[0].t > 0.01
    k = np.flatnonzero(tr.t == sticks[0].t)[0]
    assert abs(tr["g_B"][k]) < 1e-9
    assert sticks[0].energy_jump == pytest.approx(0.0, abs=1e-12)
    coulomb_holds(tr)
