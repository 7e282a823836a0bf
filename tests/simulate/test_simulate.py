"""The event-driven simulators: closed-form cases, exact switching, energy balance, friction convergence."""

import dataclasses

import numpy as np
import pytest

import bistiff as b
from bistiff.actuators.friction import FrictionModel
from bistiff.hybrid.modes import Mode, StickSet
from bistiff.simulate import Controls, Schedule, simulate
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.friction import simulate_friction

PAPER = Schedule.of((0.0, "SEA-DEC"), (0.157, "DEC-SEA"))


def bang(n_int=40, t_f=0.2, u=(2.0, -2.0)):
    return Controls(np.linspace(0, t_f, n_int + 1), np.tile(u, (n_int, 1)))


def test_sea_harmonic_oscillator_closed_form():
    """One link, no gravity, motor at rest: q(t) = q0 cos(w t), w = sqrt(K / (J + m c^2))."""
    chain = b.ChainParams(links=(b.LinkParams(mass=1.0, length=0.5, inertia=0.01),), gravity=0.0)
    sea = b.SeaSystem(chain, b.SeaParams(stiffness=(4.0,)))
    tr = simulate(sea, [0.0, 0.1, 0.0], Controls.constant([0.0], 2.0), samples_per_interval=200)
    w = np.sqrt(4.0 / (0.01 + 0.25**2))
    np.testing.assert_allclose(tr["q1"], 0.1 * np.cos(w * tr.t), atol=1e-9)


def test_bsa_single_joint_sea_mode_oscillator():
    """One BSA joint in SEA mode: the spring inertia adds to the link inertia."""
    chain = b.ChainParams(links=(b.LinkParams(mass=1.0, length=0.5, inertia=0.01),), gravity=0.0)
    bsa = b.BsaSystem(chain, b.BsaParams(stiffness=(4.0,), spring_inertia=(0.005,)))
    x0 = np.array([0.0, 0.1, 0.1, 0.0, 0.0])  # theta, psi, q, dpsi, dq
    tr = simulate(bsa, x0, Controls.constant([0.0], 1.5), Schedule.of((0.0, "SEA")))
    w = np.sqrt(4.0 / (0.01 + 0.25**2 + 0.005))
    np.testing.assert_allclose(tr["q1"], 0.1 * np.cos(w * tr.t), atol=1e-9)
    np.testing.assert_allclose(tr["psi1"], tr["q1"], atol=1e-12)


def test_switching_time_hit_exactly_and_jump_applied_once(bsa):
    tr = simulate(bsa, np.zeros(10), bang(), PAPER)
    assert [e.t for e in tr.events] == [0.157]
    assert tr.mode_sequence == (Mode.parse("SEA-DEC"), Mode.parse("DEC-SEA"))
    assert tr.segments[0].t_end == 0.157 and tr.segments[1].t_start == 0.157
    after = np.flatnonzero(tr.t == 0.157)
    assert after.size == 2  # the instant is sampled before and after the jump
    pre, post = after
    assert abs(tr["dpsi2"][pre]) < 1e-10 and abs(tr["dpsi2"][post]) > 0.1  # coupling impact on joint 2
    assert abs(tr["dpsi1"][post]) < 1e-12  # braked joint 1
    assert tr.events[0].energy_jump < 0  # an inelastic impact
    # applying the jump once more would change nothing: dpsi2 already equals dq2
    assert tr["dpsi2"][post] == pytest.approx(tr["dq2"][post], abs=1e-12)


@pytest.mark.parametrize("kind", ["bsa", "vsa", "sea"])
def test_energy_balance_elastic_systems(kind, bsa, vsa, sea):
    """E(t) - E(0) = motor work + impact losses along the run, for every elastic system kind."""
    system = {"bsa": bsa, "vsa": vsa, "sea": sea}[kind]
    rng = np.random.default_rng(3)
    lo, hi = system.input_bounds()
    U = rng.uniform(lo, hi, size=(20, system.nu))
    x0 = system.rest_state()
    if kind == "vsa":
        x0[2:4] = 50.0
    tr = simulate(system, x0, Controls(np.linspace(0, 0.2, 21), U), PAPER if kind == "bsa" else None)
    bal = tr["E_total"] - tr["E_total"][0] - tr["W_motor"] - tr["E_impacts"]
    assert np.abs(bal).max() <= 1e-8


def test_rigid_energy_balance_within_intervals(rigid):
    """The rigid chain's input steps change its kinetic energy impulsively; within each interval of
    constant input the energy change equals the motor work u^T h(q, u) integrated."""
    rng = np.random.default_rng(5)
    grid = np.linspace(0, 0.2, 11)
    U = rng.uniform(-2, 2, size=(10, 2))
    tr = simulate(rigid, np.zeros(2), Controls(grid, U))
    for a, c in zip(grid[:-1], grid[1:], strict=True):
        i = np.flatnonzero(tr.t == a)[-1]  # first sample of the interval (after the input step)
        j = np.flatnonzero(tr.t == c)[0]  # last sample of the interval (before the next step)
        dE = tr["E_total"][j] - tr["E_total"][i]
        assert dE == pytest.approx(tr["W_motor"][j] - tr["W_motor"][i], abs=1e-9)
    np.testing.assert_allclose([tr["q1"][-1], tr["q2"][-1]], np.diff(grid) @ U, atol=1e-9)  # q = integral of u


def test_trajectory_csv_round_trip(bsa, tmp_path):
    tr = simulate(bsa, np.zeros(10), bang(), PAPER)
    path = tmp_path / "t.csv"
    tr.to_csv(path)
    header = path.read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "mode", "theta1"] and "v_tcp" in header and "E_total" in header
    data = np.genfromtxt(path, delimiter=",", skip_header=1, usecols=[0, header.index("v_tcp")])
    np.testing.assert_array_equal(data[:, 0], tr.t)  # full precision (repr)
    np.testing.assert_array_equal(data[:, 1], tr["v_tcp"])
    modes = [line.split(",")[1] for line in path.read_text().splitlines()[1:]]
    assert modes == [str(m) for m in tr.mode] and set(modes) == {"SEA-DEC", "DEC-SEA"}
    assert [p.name for p in tmp_path.iterdir()] == ["t.csv"]  # written under a temporary name, then renamed


def test_trajectory_csv_without_clutches(rigid, tmp_path):
    """A system without clutches writes an empty mode column."""
    tr = simulate(rigid, np.zeros(2), bang())
    tr.to_csv(tmp_path / "r.csv")
    assert {line.split(",")[1] for line in (tmp_path / "r.csv").read_text().splitlines()[1:]} == {""}


def test_bad_schedule_rejected(bsa):
    with pytest.raises(ValueError, match="repeats"):
        Schedule.of((0.0, "SEA-DEC"), (0.1, "SEA-DEC"))
    with pytest.raises(ValueError, match="outside"):
        simulate(bsa, np.zeros(10), bang(), Schedule.of((0.0, "SEA-DEC"), (0.3, "DEC-SEA")))
    with pytest.raises(ValueError, match="DEC or SEA"):
        Schedule.of((0.0, "SEA-XYZ"))


@pytest.fixture(scope="module")
def friction(bsa):
    return FrictionModel(bsa)


def test_friction_energy_balance_and_modes(friction):
    cmd = ClutchCommands.from_schedule(PAPER, b.ClutchParams(), advance=0.01)
    tr = simulate_friction(friction, np.zeros(10), bang(), cmd)
    bal = tr["E_total"] - tr["E_total"][0] - tr["W_motor"] + tr["W_friction"] - tr["E_projections"]
    assert np.abs(bal).max() <= 1e-7  # J; achieved ~3e-9
    assert tr.final("W_friction") > 0
    seq = [s.mode for s in tr.segments]
    assert str(seq[0]) == "{B,C}" and str(seq[-1]) == "{A,D}"  # Table II modes 8 and 7
    assert (seq[0].table_ii, seq[-1].table_ii) == (8, 7)
    assert seq[0] == StickSet.of_mode(Mode.parse("SEA-DEC")) and seq[-1] == StickSet.of_mode(Mode.parse("DEC-SEA"))
    assert np.all(np.diff(tr["W_friction"]) >= -1e-12)  # dissipation never negative


def test_friction_converges_to_ideal_jumps(bsa, friction):
    """M_max up, ramps down (M_max * ramp -> 0): the final TCP speed approaches the ideal model's."""
    ideal = simulate(bsa, np.zeros(10), bang(), PAPER).final("v_tcp")
    errs = []
    for m in (300.0, 3000.0, 30000.0):
        ramp = 0.02 * (30.0 / m) ** 2
        cmd = ClutchCommands.from_schedule(PAPER, b.ClutchParams(torque_max=m, t_separate=ramp, t_connect=ramp))
        errs.append(abs(simulate_friction(friction, np.zeros(10), bang(), cmd).final("v_tcp") - ideal) / ideal)
    assert errs[-1] < 0.01
    assert errs[0] > errs[1] > errs[2]


def test_friction_is_deterministic(friction):
    cmd = ClutchCommands.from_schedule(PAPER, b.ClutchParams(), advance=0.01)
    a = simulate_friction(friction, np.zeros(10), bang(), cmd)
    c = simulate_friction(friction, np.zeros(10), bang(), cmd)
    np.testing.assert_array_equal(a["v_tcp"], c["v_tcp"])
    assert a.events == c.events


def test_friction_engaging_at_matched_speed_and_from_zero_capacity(friction):
    """Hard cases: a clutch engaging when its gap is already zero, with capacity ramping up from zero.

    At rest with the motors still, every gap is zero; the clutches that the schedule engages later start
    from zero capacity. Nothing may fire endlessly, and the state must stay at rest.
    """
    still = Controls(np.linspace(0, 0.1, 11), np.zeros((10, 2)))
    sch = Schedule.of((0.0, "SEA-DEC"), (0.05, "DEC-SEA"))
    tr = simulate_friction(friction, np.zeros(10), still, ClutchCommands.from_schedule(sch, b.ClutchParams()))
    np.testing.assert_allclose(tr["q1"], 0.0, atol=1e-12)
    assert len(tr.events) < 10


def test_friction_chatter_is_bounded(friction):
    """A weak clutch (1 Nm) against a strong spring: many stick/slip changes, but a finite, fast run."""
    cmd = ClutchCommands.from_schedule(PAPER, b.ClutchParams(torque_max=1.0))
    tr = simulate_friction(friction, np.zeros(10), bang(), cmd)
    assert tr.t[-1] == pytest.approx(0.2)
    assert len(tr.events) > 5  # it does stick and slip repeatedly
    bal = tr["E_total"] - tr["E_total"][0] - tr["W_motor"] + tr["W_friction"] - tr["E_projections"]
    assert np.abs(bal).max() <= 1e-8  # J; achieved ~2e-11


def test_tangential_stick_is_seen():
    """Simulation 3 with the commands not advanced: clutch C's slip velocity touches zero almost tangentially
    near t = 0.16987 s and C sticks for about 0.3 us (an independent friction simulator sees it too). A
    zero-crossing guard between two integrator steps cannot; the local-minimum search on the dense output can."""
    from bistiff.experiments.config import shipped
    from bistiff.ocp import solve

    exp = shipped("sim3")
    res = solve(exp.problem(), exp.method, exp.ipopt)
    cmd = ClutchCommands.from_schedule(res.schedule(), exp.friction().clutch, advance=0.0)
    tr = simulate_friction(FrictionModel(exp.bsa_system()), res.x0, res.controls(), cmd)
    c_events = [(e.t, e.kind) for e in tr.events if e.detail.startswith("C ")]
    sticks = [t for t, kind in c_events if kind == "stick" and abs(t - 0.16987) < 1e-4]
    assert len(sticks) == 1, c_events
    release = min(t for t, kind in c_events if kind == "slip" and t > sticks[0])
    assert 1e-7 < release - sticks[0] < 1e-6  # held for about 0.3 us
    bal = tr["E_total"] - tr["E_total"][0] - tr["W_motor"] + tr["W_friction"] - tr["E_projections"]
    assert np.abs(bal).max() <= 1e-8  # achieved 9e-10 on the paper's run


def test_engage_readings_of_the_clutch_commands():
    """At a switch of joint 2 (DEC -> SEA at 0.1 s, 20 ms ramps): the brake C releases over [0.1, 0.12] in
    both readings; the coupling D ramps up over [0.1, 0.12] with "with_release", over [0.12, 0.14] with
    "after_release"."""
    sched = Schedule.of((0.0, "SEA-DEC"), (0.1, "SEA-SEA"))
    base = b.ClutchParams(torque_max=30.0, t_separate=0.02, t_connect=0.02)
    C, D = 2, 3
    w = ClutchCommands.from_schedule(sched, base)
    a = ClutchCommands.from_schedule(sched, dataclasses.replace(base, engage="after_release"))
    for cmd in (w, a):
        assert cmd.capacity(0.11)[C] == pytest.approx(15.0) and cmd.capacity(0.12)[C] == pytest.approx(0.0, abs=1e-12)
    assert w.capacity(0.11)[D] == pytest.approx(15.0) and w.capacity(0.12)[D] == pytest.approx(30.0)
    assert a.capacity(0.12)[D] == pytest.approx(0.0, abs=1e-12) and a.capacity(0.13)[D] == pytest.approx(15.0)
    assert a.capacity(0.14)[D] == pytest.approx(30.0)
    with pytest.raises(ValueError, match="clutch.engage"):
        b.ClutchParams(engage="later")


@pytest.fixture(scope="module")
def sim1_plan():
    from bistiff.experiments.config import shipped
    from bistiff.ocp import solve

    exp = shipped("sim3")
    return exp, solve(exp.problem(), exp.method, exp.ipopt)


@pytest.mark.parametrize("torque, advance, pin", [(30.0, 0.01, 2.6889), (60.0, 0.0, 2.7720), (60.0, 0.01, 2.8018)])
def test_friction_clutches_obey_coulomb(sim1_plan, torque, advance, pin):
    """Physics of every sample, whatever the path through the stick/slip logic (the 60 Nm cases release and
    re-stick): a sticking clutch transmits at most its capacity, |zeta_j| <= M_j(t); a slipping one exactly
    its capacity, against its slip (zeta_j g_j <= 0, eq. 13); and the books balance. The final speeds are
    regression pins of the Simulation 3 sweep (not the paper's numbers)."""
    exp, res = sim1_plan
    clutch = dataclasses.replace(exp.friction().clutch, torque_max=torque)
    cmd = ClutchCommands.from_schedule(res.schedule(), clutch, advance=advance)
    tr = simulate_friction(FrictionModel(exp.bsa_system()), res.x0, res.controls(), cmd)
    for c in tr.meta["clutches"]:
        stick, zeta, M, g = tr[f"stick_{c}"] == 1, tr[f"zeta_{c}"], tr[f"M_{c}"], tr[f"g_{c}"]
        assert np.all(np.abs(zeta[stick]) <= M[stick] + 1e-6), c
        slip = ~stick & (M > 0)
        np.testing.assert_allclose(np.abs(zeta[slip]), M[slip], rtol=1e-12, atol=1e-12)
        # against the slip, but for the v_tol = 1e-9 rad/s band where a slip starts from g = 0
        assert np.all(zeta[slip] * g[slip] <= M[slip] * 1e-9 + 1e-12), c
    bal = tr["E_total"] - tr["E_total"][0] - tr["W_motor"] + tr["W_friction"] - tr["E_projections"]
    assert np.abs(bal).max() <= 1e-8  # achieved ~1e-9
    assert tr.final("v_tcp") == pytest.approx(pin, abs=1e-4)
    assert any(e.kind == "slip" for e in tr.events) and any(e.kind == "stick" for e in tr.events)


def test_work_split_against_the_sampled_power(bsa):
    """Positive and negative motor work, integrated with the state (W_pos, W_neg), agree with the positive
    and negative parts of the sampled motor power (``split_work``, the trapezoid with exact zero crossings),
    each with its sign: positive work >= 0 >= negative work, per actuator."""
    from bistiff.analysis.power import split_work, work_summary

    t = np.linspace(0, 0.3, 31)
    u = np.column_stack([2 * np.sin(20 * t[:-1]), -2 * np.cos(15 * t[:-1])])
    tr = simulate(bsa, np.zeros(10), Controls(t, u), Schedule.of((0.0, "SEA-SEA")), samples_per_interval=40)
    w = work_summary(tr, 2)
    for i in range(2):
        pos, neg = split_work(tr.t, tr[f"P_motor{i + 1}"])
        assert w.positive[i] > 0 > w.negative[i]
        assert w.positive[i] == pytest.approx(pos, rel=1e-3) and w.negative[i] == pytest.approx(neg, rel=1e-3)
    assert sum(w.positive) + sum(w.negative) == pytest.approx(w.injected, rel=1e-9)
    assert w.quadrature_error == abs(sum(w.positive) + sum(w.negative) - w.injected) < 1e-9 * abs(w.injected)


def test_work_summary_counts_from_the_first_sample(bsa):
    """A trajectory whose quadratures do not start at zero (a piece of a longer run): the work is what was done
    between its first and last samples."""
    from dataclasses import replace

    from bistiff.analysis.power import work_summary

    t = np.linspace(0, 0.3, 31)
    u = np.column_stack([2 * np.sin(20 * t[:-1]), -2 * np.cos(15 * t[:-1])])
    tr = simulate(bsa, np.zeros(10), Controls(t, u), Schedule.of((0.0, "SEA-SEA")))
    w = work_summary(tr, 2)
    shifted = replace(tr, columns={k: (v + 7.0 if k.startswith("W_") else v) for k, v in tr.columns.items()})
    s = work_summary(shifted, 2)
    for a, c in ((w.positive, s.positive), (w.negative, s.negative)):
        np.testing.assert_allclose(c, a, rtol=0, atol=1e-12)
    assert s.injected == pytest.approx(w.injected, abs=1e-12)


def test_work_summary_needs_the_quadratures(bsa):
    """Without W_pos/W_neg/W_motor (the friction simulator's trajectories) work_summary says so, instead of
    silently splitting some other power column."""
    from dataclasses import replace

    from bistiff.analysis.power import work_summary

    t = np.linspace(0, 0.1, 11)
    tr = simulate(bsa, np.zeros(10), Controls(t, np.full((10, 2), 1.0)), Schedule.of((0.0, "SEA-SEA")))
    bare = replace(tr, columns={k: v for k, v in tr.columns.items() if not k.startswith("W_pos")})
    with pytest.raises(ValueError, match=r"no work quadratures \(W_pos1, W_pos2\)$"):
        work_summary(bare, 2)


def test_ideal_sampling_horizon_and_switch_events(bsa):
    """The documented output: ``samples_per_interval`` (default 8) equal steps inside every control interval, both
    ends included; ``t_end`` cuts the horizon; a switch is logged as kind "switch" with "OLD -> NEW"."""
    t = np.linspace(0.0, 0.1, 11)
    u = np.column_stack([np.linspace(1.0, 2.0, 10), np.linspace(-1.0, -2.0, 10)])  # a new value every interval
    sched = Schedule.of((0.0, "SEA-DEC"), (0.05, "DEC-SEA"))
    for s, per in ((3, 4), (None, 9)):
        kw = {} if s is None else {"samples_per_interval": s}
        tr = simulate(bsa, np.zeros(10), Controls(t, u), sched, **kw)
        assert tr.t.size == 10 * per
        for k in range(10):
            np.testing.assert_allclose(tr.t[k * per:(k + 1) * per], np.linspace(t[k], t[k + 1], per), atol=1e-15)
    assert [(e.kind, e.detail) for e in tr.events] == [("switch", "SEA-DEC -> DEC-SEA")]
    # one segment per mode: the intervals' pieces with the same mode merged
    assert [(sg.t_start, sg.t_end, str(sg.mode)) for sg in tr.segments] == [(0.0, 0.05, "SEA-DEC"),
                                                                          (0.05, 0.1, "DEC-SEA")]
    cut = simulate(bsa, np.zeros(10), Controls(t, u), sched, t_end=0.0737)
    assert cut.t[-1] == 0.0737 and cut.t.size == 7 * 9 + 4  # 7 whole intervals, then 0.37 of one: 3 steps
    np.testing.assert_array_equal(cut.t[:63], tr.t[:63])
    short = simulate(bsa, np.zeros(10), Controls(np.append(t[:8], 0.0737), u[:8]), sched)  # the grid ends there
    for name in bsa.state_names:
        np.testing.assert_allclose(cut[name][:63], tr[name][:63], rtol=0, atol=1e-12)
        assert cut.final(name) == pytest.approx(short.final(name), abs=1e-12)


def test_ideal_linear_hold_closed_form(rigid):
    """Rigid joints are velocity sources: with a linear hold q(t) is the exact integral of the interpolated input,
    a quadratic on every interval (the samples' inputs are the interpolated values)."""
    t = np.linspace(0.0, 0.1, 6)
    v = np.column_stack([[0.0, 1.0, -1.0, 2.0, 2.0, 0.5], [1.0, 0.0, 0.0, -3.0, 1.0, 1.0]])
    tr = simulate(rigid, np.zeros(2), Controls(t, v, hold="linear"), samples_per_interval=4)
    for i in range(2):
        np.testing.assert_allclose(tr[f"dq{i + 1}"], np.interp(tr.t, t, v[:, i]), atol=1e-14)
        k = np.clip(np.searchsorted(t, tr.t, side="right") - 1, 0, 4)
        area = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:, i] + v[:-1, i]) * np.diff(t))])
        tau = tr.t - t[k]
        slope = (v[k + 1, i] - v[k, i]) / (t[k + 1] - t[k])
        np.testing.assert_allclose(tr[f"q{i + 1}"], area[k] + v[k, i] * tau + 0.5 * slope * tau**2, atol=1e-12)


def test_ideal_simulation_checks_the_budget(bsa):
    """A run's wall-clock budget stops the simulator between intervals, naming the phase."""
    import time

    from bistiff.budget import BudgetExceeded, wall_budget

    with wall_budget(1e-6), pytest.raises(BudgetExceeded, match="while simulating$"):
        time.sleep(1e-3)
        simulate(bsa, np.zeros(10), bang(), PAPER)


def test_ideal_simulator_refuses_bad_calls_with_their_messages(bsa, rigid):
    """Each refusal names its problem in one line (the Python API's, not only the CLI's)."""
    sched = Schedule.of((0.0, "SEA-DEC"))
    cases = [
        (lambda: simulate(bsa, np.zeros(10), bang(), sched, t_end=0.0),
         "t_end = 0.0: must be > the first control time 0.0"),
        (lambda: simulate(bsa, np.zeros(10), Controls.constant([1.0], 0.2), sched),
         "controls have 1 inputs: the bsa system takes 2"),
        (lambda: simulate(bsa, np.zeros(10), bang()), "the bsa system needs a switching schedule"),
        (lambda: simulate(bsa, np.zeros(10), bang(), Schedule.of((0.01, "SEA-DEC"))),
         "schedule starts at 0.01: must start at the first control time 0.0"),
        (lambda: simulate(bsa, np.zeros(10), bang(), Schedule.of((0.0, "SEA-DEC"), (0.25, "DEC-SEA"))),
         "switching time 0.25 lies outside [0.0, 0.2]"),
        (lambda: simulate(rigid, np.zeros(2), bang(), Schedule.of((0.0, "SEA-DEC"), (0.1, "DEC-SEA"))),
         "the rigid system has no clutches to switch"),
        (lambda: simulate(bsa, np.zeros(9), bang(), sched), "x0 has 9 entries: the bsa system has 10 states"),
        (lambda: simulate(bsa, np.full(10, np.nan), bang(), sched), "x0 must be finite"),
        (lambda: Schedule(()), "schedule: needs at least the initial mode"),
        (lambda: Schedule.of((0.0, "SEA-DEC"), (0.1, "DEC-SEA"), (0.1, "SEA-SEA")),
         "schedule: switching times [0.0, 0.1, 0.1] must be strictly increasing"),
        (lambda: Schedule.of((0.0, "SEA-DEC"), (0.1, "SEA-DEC")),
         "schedule: mode SEA-DEC at t = 0.1 repeats the mode before it"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError) as info:
            call()
        assert str(info.value) == message


def test_schedules_keep_their_modes_and_the_meta_its_tolerances(bsa):
    """Mode objects pass through Schedule.of unchanged (equal to their parsed names); a run records its
    tolerances."""
    m = Mode.parse("SEA-DEC")
    sched = Schedule.of((0.0, m), (0.1, "DEC-SEA"))
    assert sched.entries[0][1] is m and sched.modes == (m, Mode.parse("DEC-SEA")) and sched.times == (0.0, 0.1)
    tr = simulate(bsa, np.zeros(10), bang(), sched, rtol=1e-9, atol=1e-10)
    assert tr.meta == {"system": "bsa", "rtol": 1e-9, "atol": 1e-10}


def test_a_short_piece_gets_its_two_ends(bsa):
    """A switch just after a grid time leaves a piece shorter than one sample step: it is sampled at its two ends,
    the rest of that interval in proportion (ceil(8 x fraction) steps)."""
    t = np.linspace(0.0, 0.1, 11)
    u = np.column_stack([np.linspace(1.0, 2.0, 10), np.linspace(-1.0, -2.0, 10)])
    tr = simulate(bsa, np.zeros(10), Controls(t, u), Schedule.of((0.0, "SEA-DEC"), (0.0505, "DEC-SEA")))
    assert tr.t.size == 9 * 9 + 2 + 9  # nine whole intervals, then [0.05, 0.0505] and [0.0505, 0.06] (8 steps)
    k = np.flatnonzero(tr.t == 0.0505)
    assert k.size == 2 and tr.t[k[0] - 1] == 0.05


@pytest.mark.parametrize("which", ["ideal", "friction"])
def test_integrator_failures_are_reported(bsa, friction, monkeypatch, which):
    """When the integrator gives up, the error names the time (and, ideal, the mode and interval) and scipy's
    message."""
    import importlib
    from types import SimpleNamespace

    from bistiff.errors import IntegrationError

    where = {"ideal": "ideal", "friction": "stick_slip"}  # the modules that call solve_ivp
    mod = importlib.import_module(f"bistiff.simulate.{where[which]}")

    def failing(*args, **kwargs):
        return SimpleNamespace(success=False, status=-1, message="Required step size is less than spacing",
                               t=np.array([0.0]), y=np.zeros((1, 1)))

    monkeypatch.setattr(mod, "solve_ivp", failing)
    if which == "ideal":
        with pytest.raises(IntegrationError) as info:
            simulate(bsa, np.zeros(10), bang(), PAPER)
        assert str(info.value) == ("integration failed in mode SEA-DEC on [0, 0.157] s: Required step size is less "
                                   "than spacing")
    else:
        with pytest.raises(IntegrationError) as info:
            simulate_friction(friction, np.zeros(10), bang(), ClutchCommands.from_schedule(PAPER, b.ClutchParams()))
        assert str(info.value) == "integration failed at t = 0 s: Required step size is less than spacing"


def test_impact_losses_add_up_over_switches(bsa, rigid):
    """Two switches, two inelastic impacts: E_impacts is their running sum and the books balance; a switch at
    t_end is accepted and changes nothing (no interval follows it); a system without clutches takes a
    schedule of its initial entry alone."""
    sched = Schedule.of((0.0, "SEA-DEC"), (0.08, "DEC-SEA"), (0.15, "SEA-SEA"))
    tr = simulate(bsa, np.zeros(10), bang(), sched)
    jumps = [e.energy_jump for e in tr.events]
    assert len(jumps) == 2 and all(j < -1e-5 for j in jumps)  # J: -7.7e-3 and -5.7e-5
    assert tr.final("E_impacts") == pytest.approx(sum(jumps), rel=1e-12)
    assert tr["E_impacts"][tr.t < 0.08].max() == 0.0
    bal = tr["E_total"] - tr["E_total"][0] - tr["W_motor"] - tr["E_impacts"]
    assert np.abs(bal).max() < 1e-8
    end = simulate(bsa, np.zeros(10), bang(), Schedule.of((0.0, "SEA-DEC"), (0.157, "DEC-SEA"), (0.2, "SEA-SEA")))
    ref = simulate(bsa, np.zeros(10), bang(), PAPER)
    assert [e.t for e in end.events] == [0.157]
    np.testing.assert_array_equal(end["v_tcp"], ref["v_tcp"])
    a = simulate(rigid, np.zeros(2), bang(), Schedule.of((0.0, "SEA-SEA")))
    np.testing.assert_array_equal(a["q1"], simulate(rigid, np.zeros(2), bang())["q1"])


def test_controls_contract():
    """Controls: float arrays from any numbers, the interval holding a time (right-continuous, the last one
    closed), the breakpoints where the input changes (value or slope), the linear hold's interpolation, and
    one-line refusals."""
    c = Controls([0, 1, 2, 3], [[1], [1], [2]])
    assert c.times.dtype == float and c.values.dtype == float and c.values.shape == (3, 1)
    assert [c.interval(t) for t in (-1.0, 0.0, 0.5, 1.0, 2.999, 3.0, 1e9)] == [0, 0, 0, 1, 2, 2, 2]
    assert c.breakpoints().tolist() == [0.0, 2.0, 3.0]  # equal values on [0, 2) merge
    assert Controls([0, 1, 2, 3], [[1], [2], [2]]).breakpoints().tolist() == [0.0, 1.0, 3.0]
    assert Controls([0, 1, 3], [[0], [1], [3]], hold="linear").breakpoints().tolist() == [0.0, 3.0]  # one slope
    assert Controls([0, 1, 2, 3], [[0], [1], [3], [5]], hold="linear").breakpoints().tolist() == [0.0, 1.0, 3.0]
    lin = Controls([0.0, 1.0, 2.0, 3.0, 4.0], [[0.0], [1.0], [2.0], [0.0], [0.0]], hold="linear")
    assert lin.breakpoints().tolist() == [0.0, 2.0, 3.0, 4.0]  # equal slopes on [0, 2) merge
    assert [float(lin(t)[0]) for t in (0.25, 1.5, 2.5, 3.5, 4.0)] == [0.25, 1.5, 1.0, 0.0, 0.0]
    assert Controls([0.0, 0.1], [[1.0, 2.0]]).nu == 2
    cases = [
        (lambda: Controls([0.0, 1.0], [[1.0]], hold="cubic"),
         "controls.hold = 'cubic': must be 'constant' or 'linear'"),
        (lambda: Controls([0.0], np.zeros((0, 1))), "controls.times: need at least two strictly increasing times"),
        (lambda: Controls([0.0, 1.0, 1.0], [[1.0], [1.0]]),
         "controls.times: need at least two strictly increasing times"),
        (lambda: Controls([0.0, 1.0, 2.0], [[1.0], [1.0]], hold="linear"),
         "controls.values has 2 rows: linear hold on 3 times needs 3"),
        (lambda: Controls([0.0, 1.0], [[np.inf]]), "controls: times and values must be finite"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError) as info:
            call()
        assert str(info.value) == message


def test_schedule_from_plain_entries_and_trajectory_lookup(bsa):
    """A Schedule built directly from (time, name) pairs holds floats and parsed modes; a trajectory's "t" is its
    time axis, and an unknown column is named with the ones there are."""
    s = Schedule(((0, "SEA-DEC"), (0.1, "DEC-SEA")))
    assert s.entries == ((0.0, Mode.parse("SEA-DEC")), (0.1, Mode.parse("DEC-SEA")))
    assert isinstance(s.entries[0][0], float)
    tr = simulate(bsa, np.zeros(10), bang(), PAPER)
    assert tr["t"] is tr.t
    with pytest.raises(KeyError) as info:
        tr["q9"]
    assert info.value.args[0] == f"no column 'q9'; columns are {', '.join(tr.columns)}"


def test_sample_columns_by_hand(sea):
    """The TCP and power columns against their definitions, for an SEA (the spring torque K (theta - q) acts on
    the link): |p_tcp| <= the reach, v_tcp = |(vx, vy)|, the motor's power into the spring
    P_in = tau dtheta = P_motor and the spring's into the link P_out = tau dq."""
    t = np.linspace(0, 0.2, 21)
    u = np.column_stack([2 * np.sin(30 * t[:-1]), -2 * np.cos(20 * t[:-1])])
    tr = simulate(sea, np.zeros(6), Controls(t, u))
    K = 100.0
    assert np.all(np.hypot(tr["tcp_x"], tr["tcp_y"]) <= 0.68 + 1e-12)
    np.testing.assert_allclose(np.hypot(tr["tcp_vx"], tr["tcp_vy"]), tr["v_tcp"], rtol=1e-12, atol=1e-15)
    for i in (1, 2):
        tau = K * (tr[f"theta{i}"] - tr[f"q{i}"])
        np.testing.assert_allclose(tr[f"P_in{i}"], tau * tr[f"dtheta{i}"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(tr[f"P_motor{i}"], tr[f"P_in{i}"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(tr[f"P_out{i}"], tau * tr[f"dq{i}"], rtol=1e-12, atol=1e-12)
    # the TCP's position by hand from the joint angles (q = 0 hanging, angles relative)
    x = 0.34 * (np.sin(tr["q1"]) + np.sin(tr["q1"] + tr["q2"]))
    y = -0.34 * (np.cos(tr["q1"]) + np.cos(tr["q1"] + tr["q2"]))
    np.testing.assert_allclose(tr["tcp_x"], x, atol=1e-12)
    np.testing.assert_allclose(tr["tcp_y"], y, atol=1e-12)
