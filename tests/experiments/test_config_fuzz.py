"""Hypothesis fuzzing of the experiment loader: any input loads into a valid experiment or fails with a
ConfigError (the documented kind, reported in one line); never another exception."""

import copy
import tomllib

from hypothesis import given, settings
from hypothesis import strategies as st

from bistiff.experiments.config import ConfigError, Experiment, loads, parse
from tests.helpers.files import BASE

VALID = tomllib.loads(BASE)

leaves = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                   st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                   st.lists(st.floats(-5, 5), max_size=4), st.lists(st.text(max_size=8), max_size=3))
values = st.recursive(leaves, lambda c: st.dictionaries(st.text(max_size=8), c, max_size=4), max_leaves=8)


def _paths(d, prefix=()):
    if isinstance(d, dict):
        for k, v in d.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield (*prefix, i)
            yield from _paths(v, (*prefix, i))


PATHS = list(_paths(VALID))


def _outcome(data):
    try:
        exp = parse(data)
    except ConfigError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg
        return None
    assert isinstance(exp, Experiment)
    exp.system()  # a loaded experiment builds its system
    return exp


@settings(max_examples=150)
@given(st.sampled_from(PATHS), values, st.booleans())
def test_mutated_valid_file(path, value, delete):
    data = copy.deepcopy(VALID)
    node = data
    for key in path[:-1]:
        node = node[key]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    _outcome(data)


@settings(max_examples=100)
@given(st.dictionaries(st.sampled_from(["links", "actuator", "problem", "method", "solver", "simulate", "gravity",
                                        "name", "extra"]), values, max_size=6))
def test_arbitrary_tables(data):
    _outcome(data)


@settings(max_examples=100)
@given(st.text(max_size=200))
def test_arbitrary_text(text):
    try:
        loads(text)
    except ConfigError as exc:
        assert "\n" not in str(exc)
