"""The bad-input table of test_config_cli.py, in process: the loader and the problem it builds raise the same
one-line messages that the CLI prints (the CLI tests run bistiff in a subprocess, which a mutation tool's
in-process trampoline cannot reach; these can)."""

import re

import pytest

from bistiff.errors import BistiffError
from bistiff.experiments.config import load
from bistiff.experiments.experiment import ConfigError
from tests.helpers.files import BAD

CASES = [c for c in BAD if c[2] == "check" and c[1] is not None]


def checked(exp):
    """What ``bistiff check`` reads of an experiment: its problem, and its [simulate] table (which only the
    commands that use it read: issue 34)."""
    exp.problem()
    assert exp.simulate is not None
    return exp


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_in_process(case, tmp_path):
    _, text, _, message, _ = case
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises((BistiffError, ValueError)) as info:
        checked(load(path))
    got = str(info.value)
    if got.startswith(f"{path}: "):  # messages about the file itself name it
        assert message in got
    else:  # the whole message, not only the part the CLI table quotes
        assert got == message
    assert "\n" not in got  # one line


def test_every_check_case_is_covered():
    assert len(CASES) >= 40


# the controls-file cases of test_hostile.py that the reader itself refuses (the others, about the horizon, the
# input count and bounds, are the runner's, against the experiment)
READER_MESSAGES = ("could not convert string", "must be finite", "mode 'SEA-XXX'", "row 1 has", "not after its start",
                   "no column t_start", "no control rows")


def _reader_cases():
    from tests.helpers.files import CONTROLS_CASES

    return [c for c in CONTROLS_CASES if c[0] is not None and any(m in c[1] for m in READER_MESSAGES)]


@pytest.mark.parametrize("rows, message", _reader_cases())
def test_controls_reader_refuses_in_process(rows, message, tmp_path):
    from bistiff.simulate.inputs import load_controls_csv

    (tmp_path / "c.csv").write_text(rows)
    with pytest.raises(ValueError) as info:
        load_controls_csv(tmp_path / "c.csv")
    assert message in str(info.value) and "\n" not in str(info.value)


def test_controls_reader_cases_are_all_there():
    assert len(_reader_cases()) == 9


def test_controls_files_round_trip_exactly(tmp_path):
    """write_controls_csv then load_controls_csv: the same times, values (full float precision) and schedule."""
    import numpy as np

    from bistiff.simulate.inputs import load_controls_csv, write_controls_csv

    rows = [{"t_start": 0.0, "t_end": 0.1 / 3, "mode": "SEA-DEC", "u1": 2.0, "u2": np.pi / 7},
            {"t_start": 0.1 / 3, "t_end": 0.15, "mode": "SEA-DEC", "u1": -1e-17, "u2": 1.0},
            {"t_start": 0.15, "t_end": 0.2, "mode": "DEC-SEA", "u1": 0.0, "u2": -2.0}]
    write_controls_csv(tmp_path / "c.csv", rows)
    assert not (tmp_path / "c.csv.tmp").exists()
    assert (tmp_path / "c.csv").read_text().splitlines()[0] == "t_start,t_end,mode,u1,u2"
    controls, schedule = load_controls_csv(tmp_path / "c.csv")
    np.testing.assert_array_equal(controls.times, [0.0, 0.1 / 3, 0.15, 0.2])
    np.testing.assert_array_equal(controls.values, [[2.0, np.pi / 7], [-1e-17, 1.0], [0.0, -2.0]])
    assert [(t, m.name) for t, m in schedule.entries] == [(0.0, "SEA-DEC"), (0.15, "DEC-SEA")]


HEAD = "t_start,t_end,mode,u1,u2\n"


@pytest.mark.parametrize("body, message", [
    ("0.0,0.1,SEA-DEC,1,1\n0.12,0.2,DEC-SEA,0,0\n",
     "row 2 starts at t = 0.12 s but row 1 ends at 0.1 s; the intervals must be contiguous"),
    ("0.0,0.1,SEA-DEC,1,1\n0.1,0.15,SEA-DEC,1,1\n0.14,0.2,DEC-SEA,0,0\n",
     "row 3 starts at t = 0.14 s but row 2 ends at 0.15 s; the intervals must be contiguous"),
    ("0.0,0.1,SEA-DEC,1,1\n0.1,0.1,DEC-SEA,0,0\n", "row 2 ends at t = 0.1 s, not after its start 0.1 s"),
    ("0.0,0.1,SEA-DEC,1,1\n0.1000000000015,0.2,DEC-SEA,0,0\n", "row 2 starts at t = 0.1 s"),  # 1.5e-12 > 1e-12
])
def test_controls_reader_gaps_overlaps_and_empty_rows(body, message, tmp_path):
    """Contiguity is checked at every boundary, the first included, to 1e-12 s (relative beyond 1 s)."""
    from bistiff.simulate.inputs import load_controls_csv

    (tmp_path / "c.csv").write_text(HEAD + body)
    with pytest.raises(ValueError, match="^" + re.escape(f"{tmp_path / 'c.csv'}: {message}")):
        load_controls_csv(tmp_path / "c.csv")


def test_controls_reader_accepts_rounding_at_the_boundaries(tmp_path):
    """Boundaries that differ by rounding (below 1e-12 s, or 1e-12 relative beyond 1 s) are one instant."""
    from bistiff.simulate.inputs import load_controls_csv

    (tmp_path / "c.csv").write_text(HEAD + "0.0,2.0,SEA-DEC,1,1\n2.0000000000015,2.5,SEA-DEC,0,0\n"
                                    "2.5,2.6,SEA-DEC,0,0\n2.6000000000005,3.0,DEC-SEA,0,0\n")
    controls, schedule = load_controls_csv(tmp_path / "c.csv")
    assert controls.times.tolist() == [0.0, 2.0, 2.5, 2.6, 3.0]
    assert schedule.times == (0.0, 2.6000000000005)


def test_controls_reader_file_errors(tmp_path):
    """UTF-16 text, a malformed CSV field, a file without input columns: each with its one-line message."""
    from bistiff.simulate.inputs import load_controls_csv

    p = tmp_path / "c.csv"
    p.write_bytes((HEAD + "0.0,0.2,SEA-DEC,1,1\n").encode("utf-16"))
    with pytest.raises(ValueError, match="^" + re.escape(f"{p}: is not UTF-8 text (byte 0)") + "$"):
        load_controls_csv(p)
    p.write_text(HEAD + "0.0,0.2,SEA-DEC,1," + "9" * 200_000 + "\n")
    with pytest.raises(ValueError, match="^" + re.escape(f"{p}: malformed CSV (field larger than field limit")):
        load_controls_csv(p)
    p.write_text("t_start,t_end,mode\n0.0,0.2,SEA-DEC\n")
    with pytest.raises(ValueError, match="^" + re.escape(f"{p}: no input columns u1, u2, ...") + "$"):
        load_controls_csv(p)


def test_controls_reader_orders_inputs_by_number(tmp_path):
    """u10 comes after u9, not after u1 (a five-joint VSA has ten inputs); a single row is written and read back;
    a UTF-8 mode name beyond ASCII is refused by the mode parser, not by the decoder."""
    import numpy as np

    from bistiff.simulate.inputs import load_controls_csv, write_controls_csv

    row = {"t_start": 0.0, "t_end": 0.5} | {f"u{i}": float(i) for i in (2, 10, 1, 9, 3, 4, 5, 6, 7, 8)}
    write_controls_csv(tmp_path / "c.csv", [row])
    controls, schedule = load_controls_csv(tmp_path / "c.csv")
    assert schedule is None
    np.testing.assert_array_equal(controls.values, [[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]])
    (tmp_path / "x.csv").write_text("t_start,t_end,u1,x2,u2\n0.0,0.2,1.0,9.0,2.0\n")  # x2 is no input column
    assert load_controls_csv(tmp_path / "x.csv")[0].values.tolist() == [[1.0, 2.0]]
    (tmp_path / "m.csv").write_text(HEAD + "0.0,0.2,SEA-DÉC,1,1\n", encoding="utf-8")
    with pytest.raises(ValueError, match="mode 'SEA-DÉC'"):
        load_controls_csv(tmp_path / "m.csv")


@pytest.mark.parametrize("bounds, message", [
    ("q1 = 1.0", "problem.state_bounds.q1 = 1: must be [lo, hi]"),
    ("q1 = [1.0, 2.0, 3.0]", "problem.state_bounds.q1 = [1.0, 2.0, 3.0]: must be [lo, hi]"),
    ('q1 = [1.0, "x"]', "problem.state_bounds.q1[1] = 'x': must be a number"),
    ("q1 = [1.0, -1.0]", "problem.state_bounds.q1 = [1, -1]: lo must be <= hi"),
])
def test_state_bounds_refused(bounds, message, tmp_path):
    from tests.helpers.files import sub

    (tmp_path / "e.toml").write_text(sub("t_f = 0.2", "t_f = 0.2\nstate_bounds = { " + bounds + " }"))
    with pytest.raises(ConfigError) as info:
        load(tmp_path / "e.toml")
    assert str(info.value) == message


def test_state_bounds_read_and_a_point_allowed(tmp_path):
    from tests.helpers.files import sub

    bounds = "state_bounds = { q1 = [-0.5, 1.5], q2 = [0.25, 0.25] }"
    (tmp_path / "e.toml").write_text(sub("t_f = 0.2", "t_f = 0.2\n" + bounds))
    exp = load(tmp_path / "e.toml")
    assert exp.state_bounds == {"q1": (-0.5, 1.5), "q2": (0.25, 0.25)}


def test_shipped_experiments_by_name_and_grid():
    from bistiff.experiments.config import shipped, shipped_files

    names = sorted(shipped_files())
    with pytest.raises(ConfigError) as info:
        shipped("sim9")
    assert str(info.value) == f"experiment 'sim9': not shipped; choose one of {', '.join(names)}"
    assert shipped("sim1", intervals=(6, 3)).method.intervals == (6, 3)
    assert shipped("sim1").method.intervals != (6, 3)


# more refusals of the loader than the CLI table holds, each with its whole one-line message (a file named
# x.toml); the CLI's own reporting of such messages is tested in test_config_cli
def _more_cases():
    from tests.helpers.files import BASE, VSA, sub

    vsa_switch = VSA.replace("constant = [2.0, 2.0, 0.0, 0.0]\n",
                             "constant = [2.0, 2.0, 0.0, 0.0]\nswitch_times = [0.0]\n")
    return [
        (sub("t_f = 0.2\n", ""), "problem.t_f: missing (a number in s)"),
        (sub('modes = ["SEA-DEC", "DEC-SEA"]\n', ""),
         'problem.modes: missing; the BSA needs a mode sequence, e.g. ["SEA-DEC", "DEC-SEA"]'),
        (sub('modes = ["SEA-DEC", "DEC-SEA"]', 'modes = ["SEA-DEC", 3]'),
         "problem.modes[1] = 3: must be a mode name such as 'SEA-DEC'"),
        (sub('modes = ["SEA-DEC", "DEC-SEA"]', 'modes = ["SEA-DEC", "DEC-SEA", "DEC-SEA"]'),
         "problem.modes[2] = 'DEC-SEA': repeats the mode before it; merge the stages"),
        (sub('modes = ["SEA-DEC", "DEC-SEA"]', 'modes = "SEA-DEC"'), "problem.modes = 'SEA-DEC': must be a list"),
        (sub("t_f = 0.2", "t_f = 0.2\ntarget_speed = 2.0"),
         'problem.target_speed: only for objective = "min_effort"'),
        (sub('objective = "max_tcp_speed"', 'objective = "min_effort"'),
         'problem.target_speed: missing (a number in m/s) for objective = "min_effort"'),
        (sub("t_f = 0.2", "t_f = 0.2\nfree_durations = 1"),
         "problem.free_durations = 1: must be true or false"),
        (sub("t_f = 0.2", "t_f = 0.2\ndurations = [0.2]"),
         "problem.durations has 1 entries: must have one per stage (2)"),
        (sub("t_f = 0.2", "t_f = 0.2\nstate_bounds = 3"),
         "problem.state_bounds = 3: must be a table of name = [lo, hi]"),
        (sub("intervals = [8, 4]", "intervals = [8, 4, 2]"),
         "method.intervals has 3 entries: must be one number or one per stage (2)"),
        (sub('objective = "max_tcp_speed"', "objective = 3"), "problem.objective = 3: must be a string"),
        (sub("constant = [2.0, 2.0]\n", ""),
         'simulate.constant: missing (one value per input) for controls = "constant"'),
        (sub("constant = [2.0, 2.0]", 'constant = [2.0, "x"]'), "simulate.constant[1] = 'x': must be a number"),
        (sub('controls = "constant"', "controls = 3"), "simulate.controls = 3: must be a string"),
        (sub("switch_times = [0.0, 0.15]", "switch_times = [0.0]"),
         "simulate.switch_times has 1 entries: must have one per mode (2), the first 0"),
        (sub("switch_times = [0.0, 0.15]", "switch_times = [0.0, 0.25]"),
         "simulate.switch_times[1] = 0.25: must be <= 0.2 s"),
        (sub("switch_times = [0.0, 0.15]", "switch_times = [0.0, 0.15, 0.1]"),
         "simulate.switch_times has 3 entries: must have one per mode (2), the first 0"),
        (sub('modes = ["SEA-DEC", "DEC-SEA"]', 'modes = ["SEA-DEC", "DEC-SEA", "SEA-SEA"]').replace(
            "intervals = [8, 4]", "intervals = 4").replace("switch_times = [0.0, 0.15]",
                                                           "switch_times = [0.0, 0.15, 0.1]"),
         "simulate.switch_times[2] = 0.1: must be > the one before (0.15)"),
        (sub("switch_times = [0.0, 0.15]", "switch_times = [-0.1, 0.15]"),
         "simulate.switch_times[0] = -0.1: must be >= 0 s"),
        (vsa_switch, "simulate.switch_times: the vsa actuator has no clutches to switch"),
        (sub("switch_times = [0.0, 0.15]", "switch_times = [0.0, 0.15]\nfriction = 3"),
         "simulate.friction = 3: must be a table"),
        ("actuator = 3\n" + BASE.replace('[actuator]\nkind = "bsa"\nstiffness = 100.0\nspring_inertia = 0.001\n'
                                         'motor_velocity_max = 2.0\n', ""), "actuator = 3: must be a table"),
        (sub('kind = "bsa"', 'kind = "bsx"'),
         "actuator.kind = 'bsx': must be one of bsa, vsa, sea, rigid; did you mean 'bsa'?"),
        (sub("stiffness = 100.0", "stiffnes = 100.0"), "actuator.stiffnes: unknown key; did you mean 'stiffness'?"),
        (sub("spring_inertia = 0.001", "spring_inertia = [0.001, 0.002, 0.003]"),
         "actuator.spring_inertia has 3 entries: must be one number or one per joint (2)"),
        (sub("stiffness = 100.0", "stiffness = [100.0]"),
         "actuator.stiffness has 1 entries: must be one number or one per joint (2)"),
        (sub("[method]", "[limits]\nclutch_torque = [30.0]\n[method]"),
         "limits.clutch_torque has 1 entries: must be one number or one per joint (2)"),
        ("[method\n", "x.toml: malformed TOML: Expected ']' at the end of a table declaration (at line 1, column 8)"),
    ]



def test_loader_reads_what_it_accepts(tmp_path):
    """Accepted values as typed: horizon bounds, per-joint limits, a controls file relative to the experiment
    file (an absolute one kept), the default grids for one, two and three stages; a nameless text's TOML
    error has no file prefix."""
    from tests.helpers.files import BASE, sub

    (tmp_path / "e.toml").write_text(sub("t_f = 0.2", "t_f = 0.2\nt_f_bounds = [0.1, 0.3]").replace(
        "[method]", "[limits]\nclutch_torque = [30.0, 40.0]\nlink_speed = [3.0, 4.0]\n[method]").replace(
        'controls = "constant"', 'controls = "c.csv"'))
    exp = load(tmp_path / "e.toml")
    assert exp.t_f_bounds == (0.1, 0.3)
    assert exp.limits.brake_torque == (30.0, 40.0) and exp.limits.coupling_torque == (30.0, 40.0)
    assert exp.limits.link_speed == (3.0, 4.0)
    assert exp.simulate.controls == str(tmp_path / "c.csv")
    (tmp_path / "f.toml").write_text(BASE.replace('controls = "constant"', f'controls = "{tmp_path / "abs.csv"}"'))
    assert load(tmp_path / "f.toml").simulate.controls == str(tmp_path / "abs.csv")
    from bistiff.experiments.config import loads

    grids = {}
    for modes in ('["SEA-DEC"]', '["SEA-DEC", "DEC-SEA"]', '["SEA-DEC", "DEC-SEA", "SEA-SEA"]'):
        text = sub('modes = ["SEA-DEC", "DEC-SEA"]', f"modes = {modes}").replace("intervals = [8, 4]\n", "")
        text = text.replace("switch_times = [0.0, 0.15]\n", "")
        grids[modes.count(",") + 1] = loads(text).method.intervals
    assert grids == {1: 30, 2: (40, 20), 3: 20}
    with pytest.raises(ConfigError, match=r"^malformed TOML: "):
        loads("[method\n")


def test_loader_file_errors(tmp_path):
    """No file, a folder, not UTF-8, only comments, more than 1 MB: each named with its path."""
    p = tmp_path / "e.toml"
    cases = [(p, f"{p}: no such file"), (tmp_path, f"{tmp_path}: is a folder, not an experiment file")]
    for path, message in cases:
        with pytest.raises(ConfigError) as info:
            load(path)
        assert str(info.value) == message
    for content, message in [
        (b"# just a comment\n\n   \n",
         "is empty (comments at most); start from `bistiff experiments show sim1`"),
        ("name = 'é'\n".encode("latin-1"), "is not UTF-8 text (byte 8); TOML files are UTF-8"),
        (b"#" * 2_400_000, "2 MB; an experiment file is at most 1 MB (controls belong in a CSV file)"),
        (b"#" * 1_000_000 + b"\nname = 'x'", None),  # 1 MB and a byte: over the limit
    ]:
        p.write_bytes(content)
        with pytest.raises(ConfigError) as info:
            load(p)
        if message is not None:
            assert str(info.value) == f"{p}: {message}"
        else:
            assert "an experiment file is at most 1 MB" in str(info.value)
    p.write_bytes(b"#" * 999_990 + b"\n")  # just under the limit: read, and refused as empty
    with pytest.raises(ConfigError, match="is empty"):
        load(p)


def _table_cases():
    from tests.helpers.files import BASE, sub

    act = '[actuator]\nkind = "bsa"\nstiffness = 100.0\nspring_inertia = 0.001\nmotor_velocity_max = 2.0\n'
    links = ("[[links]]\nmass = 5.0\nlength = 0.34\ninertia = 0.0453\n"
             "[[links]]\nmass = 4.6\nlength = 0.34\ninertia = 0.0492\n")
    prob = '[problem]\nt_f = 0.2\nmodes = ["SEA-DEC", "DEC-SEA"]\nobjective = "max_tcp_speed"\n'
    fric = "switch_times = [0.0, 0.15]\n[simulate.friction]\n"
    return [
        (sub("gravity = 9.81\n", 'gravity = 9.81\nrobot = { preset = "paper" }\n'),
         "robot.preset: give either robot.preset or [[links]] tables, not both"),
        (sub("gravity = 9.81\n", "gravity = 9.81\nrobot = 3\n"), "robot = 3: must be a table"),
        (sub("gravity = 9.81\n" + links, 'gravity = 9.81\nrobot = { preset = "papr" }\n'),
         "robot.preset = 'papr': must be one of paper; did you mean 'paper'?"),
        (sub(links, "").replace("gravity = 9.81\n", "gravity = 9.81\nlinks = 3\n"),
         'links: missing or empty; give one [[links]] table per link, or robot.preset = "paper"'),
        (sub(links, "").replace("gravity = 9.81\n", "gravity = 9.81\nlinks = [3, 4]\n"),
         "links[0] = 3: must be a table"),
        (sub("mass = 5.0\n", ""), "links[0].mass: missing (a number)"),
        (sub("intervals = [8, 4]", "intervals = [8, 4]\nzzz = 1"),
         "method.zzz: unknown key; allowed: degree, scheme, intervals"),
        (sub("t_f = 0.2", "t_f = 0.2\ndurations = 3"), "problem.durations = 3: must be a list"),
        (sub("t_f = 0.2", "t_f = 0.2\nt_f_bounds = 3"), "problem.t_f_bounds = 3: must be a list"),
        (sub("t_f = 0.2", "t_f = 0.2\nt_f_bounds = [0.3, 0.1]"), "problem.t_f_bounds[0] = 0.3: must be <= 0.2 s"),
        (sub("switch_times = [0.0, 0.15]\n", fric + 'engage = "later"\n'),
         "simulate.friction.engage = 'later': must be one of with_release, after_release"),
        (sub("switch_times = [0.0, 0.15]\n", fric + "advance = -0.01\n"),
         "simulate.friction.advance = -0.01: must be >= 0 s"),
        (sub("switch_times = [0.0, 0.15]\n", fric + "advance = 0.5\n"),
         "simulate.friction.advance = 0.5: must be <= 0.2 s"),
        (sub("constant = [2.0, 2.0]", "constant = 3"), "simulate.constant = 3: must be a list"),
        (sub("switch_times = [0.0, 0.15]", "switch_times = 3"), "simulate.switch_times = 3: must be a list"),
        (sub(act, ""), 'actuator: missing; e.g. [actuator] kind = "bsa"'),
        (sub(prob, ""), "problem: missing; e.g. [problem] t_f = 0.2"),
        ("limits = 3\n" + BASE, "limits = 3: must be a table"),
        ("method = 3\n" + BASE.replace("[method]\nintervals = [8, 4]\n", ""), "method = 3: must be a table"),
        ("solver = 3\n" + BASE, "solver = 3: must be a table"),
        ("simulate = 3\n" + BASE.split("[simulate]")[0], "simulate = 3: must be a table"),
        (sub('name = "t"', "name = 3"), "name = 3: must be a string"),
        (sub('name = "t"', 'name = "t"\ndescription = 3'), "description = 3: must be a string"),
        (sub('kind = "bsa"\n', ""), "actuator.kind: missing"),
    ]


@pytest.mark.parametrize("text, message", _more_cases() + _table_cases())
def test_more_refusals_in_process(text, message):
    from bistiff.experiments.config import loads

    with pytest.raises(ConfigError) as info:
        checked(loads(text, name="x.toml"))
    assert str(info.value) == message


def test_loader_defaults_and_conversions(tmp_path):
    """What the loader fills in and converts: the experiment's default name, controls "optimize" without a
    [simulate] table (no constant, no friction), the engage reading read, integer durations as floats, a grid
    as a tuple, a VSA's single-stage durations and link-speed limit, the paper preset with its own gravity, a
    non-table file refused by ``parse``, a path under a file refused as unreadable, a size exactly at 1 MB read."""
    from bistiff.experiments.config import loads, parse
    from tests.helpers.files import BASE, VSA, sub

    bare = loads(BASE.replace('name = "t"\n', "").split("[simulate]")[0])
    assert bare.name == "experiment" and bare.simulate.controls == "optimize"
    assert bare.simulate.constant is None and bare.simulate.friction is None
    assert bare.method.intervals == (8, 4)
    fr = loads(sub("switch_times = [0.0, 0.15]\n", 'switch_times = [0.0, 0.15]\n[simulate.friction]\n'
                                                   'engage = "after_release"\n'))
    assert fr.friction().clutch.engage == "after_release"
    d = loads(sub("t_f = 0.2", "t_f = 2\ndurations = [1, 1]").replace("switch_times = [0.0, 0.15]",
                                                                     "switch_times = [0.0, 1.5]"))
    assert d.durations == (1.0, 1.0) and all(isinstance(x, float) for x in d.durations)
    v = loads(sub("t_f = 0.2", "t_f = 0.2\ndurations = [0.2]", VSA).replace("[method]",
                                                                         "[limits]\nlink_speed = 3.0\n[method]"))
    assert v.durations == (0.2,) and v.limits.link_speed == 3.0
    moon = loads(BASE.split("[[links]]")[0].replace("gravity = 9.81", "gravity = 1.62\nrobot = { preset = \"paper\" }")
                 + "[actuator]" + BASE.split("[actuator]")[1])
    assert moon.chain.gravity == 1.62 and moon.chain.n == 2
    with pytest.raises(ConfigError, match=r"^file = \[\]: must be a table$"):
        parse([])
    (tmp_path / "afile").write_text("x")
    with pytest.raises(ConfigError, match=r"afile/e.toml: cannot read \(Not a directory\)$"):
        load(tmp_path / "afile" / "e.toml")
    p = tmp_path / "e.toml"
    p.write_bytes(b"#" * 999_999 + b"\n")  # exactly 1 MB: read (and refused only as empty)
    with pytest.raises(ConfigError, match="is empty"):
        load(p)
    p.write_bytes(b"#" * 2_500_001)  # 2.500001 MB, printed rounded
    with pytest.raises(ConfigError, match=r": 3 MB; an experiment file is at most 1 MB"):
        load(p)
