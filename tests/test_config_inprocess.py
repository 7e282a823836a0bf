"""The bad-input table of test_config_cli.py, in process: the loader and the problem it builds raise the same
one-line messages that the CLI prints (the CLI tests run bistiff in a subprocess, which a mutation tool's
in-process trampoline cannot reach; these can)."""

import pytest

from bistiff.errors import BistiffError
from bistiff.experiments.config import load
from tests.test_config_cli import BAD

CASES = [c for c in BAD if c[2] == "check" and c[1] is not None]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_in_process(case, tmp_path):
    _, text, _, message, _ = case
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises((BistiffError, ValueError)) as info:
        load(path).problem()
    assert message in str(info.value)
    assert "\n" not in str(info.value)  # one line


def test_every_check_case_is_covered():
    assert len(CASES) >= 40


# the controls-file cases of test_hostile.py that the reader itself refuses (the others, about the horizon, the
# input count and bounds, are the runner's, against the experiment)
READER_MESSAGES = ("could not convert string", "must be finite", "mode 'SEA-XXX'", "row 1 has", "not after its start",
                   "no column t_start", "no control rows")


def _reader_cases():
    from tests.test_hostile import CONTROLS_CASES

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
