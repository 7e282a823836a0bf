"""``Schedule.shifted``: the clutch commands a latency before their switches, and back (hypothesis)."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from bistiff.hybrid.modes import Mode
from bistiff.simulate.inputs import Schedule

MODES = [Mode.parse(m) for m in ("SEA-DEC", "DEC-SEA", "SEA-SEA", "DEC-DEC")]


@st.composite
def schedules(draw):
    n = draw(st.integers(1, 5))
    gaps = draw(st.lists(st.floats(1e-3, 0.1), min_size=n - 1, max_size=n - 1))
    first = draw(st.integers(0, 3))
    modes = [MODES[first]]
    for _ in range(n - 1):
        modes.append(draw(st.sampled_from([m for m in MODES if m != modes[-1]])))
    times = [0.0]
    for g in gaps:
        times.append(times[-1] + g)
    return Schedule(tuple(zip(times, modes, strict=True)))


@given(schedules(), st.floats(0.0, 5e-4))
def test_issued_then_acting_is_the_plan(schedule, latency):
    """Commands issued a latency early switch the plan's modes at the plan's instants; the first mode stays at the
    start; every mode and its order are kept; a mode at an instant is the one in force."""
    issued = schedule.shifted(-latency)
    assert issued.modes == schedule.modes and issued.entries[0] == schedule.entries[0]
    back = issued.shifted(latency)
    for (a, m), (b, k) in zip(back.entries, schedule.entries, strict=True):
        assert m == k and a == pytest.approx(b, abs=1e-12)
    for (t, m) in schedule.entries:
        assert schedule.mode_at(t) == m


def test_a_command_before_the_start_is_refused():
    s = Schedule.of((0.0, "SEA-DEC"), (0.002, "DEC-SEA"))
    with pytest.raises(ValueError, match="first switch at t = 0.002 s moved by -3 ms"):
        s.shifted(-0.003)
    assert Schedule.of((0.0, "SEA-DEC")).shifted(-1.0).entries == ((0.0, Mode.parse("SEA-DEC")),)
