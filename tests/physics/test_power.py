"""The positive / negative work split of a sampled power signal, against areas computed by hand."""

import numpy as np
import pytest

from bistiff.analysis.power import split_work


@pytest.mark.parametrize("t, p, pos, neg", [
    ([0.0, 1.0], [1.0, -1.0], 0.25, -0.25),  # crossing at 0.5: two triangles
    ([0.0, 3.0], [2.0, -1.0], 2.0, -0.5),  # crossing at t = 2: 1/2 2 2 and 1/2 (-1) 1
    ([0.0, 1.0], [-1.0, 3.0], 1.125, -0.125),  # crossing at 0.25
    ([0.0, 2.0], [1.0, 2.0], 3.0, 0.0),  # one sign: the trapezoid
    ([0.0, 1.0], [-1.0, -3.0], 0.0, -2.0),
    ([0.0, 1.0, 1.0, 2.0], [1.0, 1.0, 7.0, 1.0], 5.0, 0.0),  # a repeated time adds nothing; (1 + 7)/2 + 1
    ([0.0, 1.0, 3.0], [1.0, -1.0, 1.0], 0.75, -0.75),  # two crossings, each interval split exactly
])
def test_split_work_by_hand(t, p, pos, neg):
    a, b = split_work(np.array(t), np.array(p))
    assert a == pytest.approx(pos, abs=1e-15) and b == pytest.approx(neg, abs=1e-15)


def test_split_work_sums_to_the_trapezoid():
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.01, 0.1, 200))
    p = rng.normal(size=200)
    a, b = split_work(t, p)
    assert a >= 0 >= b
    assert a + b == pytest.approx(float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t))), rel=1e-12, abs=1e-12)
