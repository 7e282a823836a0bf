"""The Python API refuses wrong types at its entry points, naming the argument (issue 29): a wrong value fails
with TypeError or ValueError where it was passed, never with an AttributeError deep inside.

Each public entry point gets values of the wrong kind (hypothesis draws them: None, numbers, strings, lists,
dicts, and the other entry points' right values: arguments swapped).
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import bistiff as b
from bistiff.actuators.friction import FrictionModel
from bistiff.experiments.config import load, loads, parse
from bistiff.ocp import Collocation, IpoptOptions, MaxTcpSpeed, OcpProblem, solve
from bistiff.simulate import Controls, Schedule, simulate
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.friction import simulate_friction

CHAIN = b.paper_chain()
BSA = b.BsaSystem(CHAIN, b.paper_bsa())
CONTROLS = Controls(np.array([0.0, 0.1, 0.2]), np.array([[2.0, 2.0], [0.0, 0.0]]))
SCHEDULE = Schedule.of((0.0, "SEA-DEC"), (0.15, "DEC-SEA"))
PROBLEM = OcpProblem(system=BSA, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA"))

# values that are none of the entry points' argument types (the others' right values swap arguments)
WRONG = st.one_of(st.none(), st.integers(), st.floats(allow_nan=False), st.text(max_size=8),
                  st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
                  st.sampled_from([CHAIN, b.paper_bsa(), BSA, CONTROLS, PROBLEM, Collocation(), MaxTcpSpeed()]))

# (entry point, argument name, the call with ``bad`` in that argument, the types that are right there)
CASES = [
    ("BsaSystem", "chain", lambda bad: b.BsaSystem(bad, b.paper_bsa()), (b.ChainParams,)),
    ("BsaSystem", "bsa", lambda bad: b.BsaSystem(CHAIN, bad), (b.BsaParams,)),
    ("VsaSystem", "vsa", lambda bad: b.VsaSystem(CHAIN, bad), (b.VsaParams,)),
    ("SeaSystem", "sea", lambda bad: b.SeaSystem(CHAIN, bad), (b.SeaParams,)),
    ("RigidSystem", "chain", lambda bad: b.RigidSystem(bad), (b.ChainParams,)),
    ("ChainParams", "links", lambda bad: b.ChainParams(links=bad), ()),
    ("FrictionModel", "bsa", lambda bad: FrictionModel(bad), (b.BsaSystem,)),
    ("OcpProblem", "system", lambda bad: OcpProblem(system=bad, t_f=0.2, objective=MaxTcpSpeed(), modes=(None,)),
     (b.System,)),
    ("OcpProblem", "objective", lambda bad: OcpProblem(system=BSA, t_f=0.2, objective=bad,
                                                       modes=("SEA-DEC", "DEC-SEA")), (MaxTcpSpeed,)),
    ("OcpProblem", "t_f", lambda bad: OcpProblem(system=BSA, t_f=bad, objective=MaxTcpSpeed(),
                                                 modes=("SEA-DEC", "DEC-SEA")), (int, float)),
    ("solve", "problem", lambda bad: solve(bad), (OcpProblem,)),
    ("solve", "method", lambda bad: solve(PROBLEM, bad), (Collocation, type(None))),
    ("solve", "options", lambda bad: solve(PROBLEM, Collocation(intervals=(4, 2)), bad), (IpoptOptions, type(None))),
    ("simulate", "system", lambda bad: simulate(bad, np.zeros(10), CONTROLS, SCHEDULE), (b.System,)),
    ("simulate", "controls", lambda bad: simulate(BSA, np.zeros(10), bad, SCHEDULE), (Controls,)),
    ("simulate", "schedule", lambda bad: simulate(BSA, np.zeros(10), CONTROLS, bad), (Schedule, type(None))),
    ("simulate_friction", "model", lambda bad: simulate_friction(bad, np.zeros(10), CONTROLS, None), ()),
    ("simulate_friction", "controls", lambda bad: simulate_friction(FrictionModel(BSA), np.zeros(10), bad,
                                                                    ClutchCommands.from_schedule(
                                                                        SCHEDULE, b.ClutchParams())), (Controls,)),
    ("loads", "text", lambda bad: loads(bad), (str,)),
    ("load", "path", lambda bad: load(bad), (str,)),
    ("parse", "file", lambda bad: parse(bad), (dict,)),
]


@pytest.mark.parametrize("entry, arg, call, right", CASES, ids=[f"{c[0]}-{c[1]}" for c in CASES])
@given(bad=WRONG)
def test_a_wrong_type_is_refused_where_it_is_passed(entry, arg, call, right, bad):
    if right and isinstance(bad, right) and not isinstance(bad, bool):
        return  # a right value (a string is a path, a number is a t_f): not this test's case
    with pytest.raises((TypeError, ValueError)) as exc:
        call(bad)
    assert arg in str(exc.value), f"{entry}({arg}={bad!r}): {type(exc.value).__name__}: {exc.value}"


def test_the_message_says_what_is_expected():
    with pytest.raises(TypeError, match=r"problem: expected an OcpProblem, got str 'sim1'"):
        solve("sim1")
    with pytest.raises(TypeError, match=r"chain: expected a ChainParams .*got BsaParams"):
        b.BsaSystem(b.paper_bsa(), CHAIN)  # arguments swapped
    with pytest.raises(TypeError, match=r"controls: expected a Controls .*got NoneType None"):
        simulate(BSA, np.zeros(10), None, SCHEDULE)
    with pytest.raises(TypeError, match=r"text: expected the text of a TOML file .*got int 42"):
        loads(42)
