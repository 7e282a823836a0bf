"""Bad recordings and [identify] tables: one line naming the file, the row and the column, exit code 2, no files."""

import pytest

from bistiff.cli import main
from tests.helpers.recordings import record, robot, write_csv

HEAD = ('[robot]\npreset = "paper"\n[actuator]\nkind = "bsa"\nstiffness = 100.0\nspring_inertia = 0.001\n'
        '[problem]\nt_f = 0.2\nmodes = ["SEA-DEC", "DEC-SEA"]\n')


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec")
    write_csv(record(robot(), duration=0.05), d / "good.csv")
    return (d / "good.csv").read_text().splitlines()


def _run(tmp_path, lines, capsys, table='free = ["mass"]\n', name="rec.csv"):
    (tmp_path / name).write_text("\n".join(lines) + "\n")
    (tmp_path / "exp.toml").write_text(HEAD + f'[identify]\nrecordings = ["{name}"]\n' + table)
    code = main(["identify", str(tmp_path / "exp.toml"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "Traceback" not in err, err
    assert not (tmp_path / "out" / "identification.json").exists()
    return err


def _cell(lines, row, column, value):
    header = lines[0].split(",")
    cells = lines[row - 1].split(",")
    cells[header.index(column)] = value
    return [*lines[:row - 1], ",".join(cells), *lines[row:]]


@pytest.mark.parametrize("value,says", [("nan", "row 5, column q2: nan (values must be finite)"),
                                        ("inf", "row 5, column q2: inf (values must be finite)"),
                                        ("abc", "row 5, column q2: 'abc' is not a number")])
def test_a_value_that_is_not_a_finite_number(tmp_path, capsys, good, value, says):
    assert _run(tmp_path, _cell(good, 5, "q2", value), capsys) == f"bistiff: error: rec.csv: {says}"


def test_time_that_does_not_increase(tmp_path, capsys, good):
    lines = _cell(good, 7, "t", good[5].split(",")[0])
    assert "rec.csv: row 7, column t:" in _run(tmp_path, lines, capsys) and "does not increase" in \
        _run(tmp_path, lines, capsys)


def test_missing_unknown_and_miscounted_columns(tmp_path, capsys, good):
    header = good[0].split(",")
    drop = header.index("u2")
    no_u2 = [",".join(c for i, c in enumerate(line.split(",")) if i != drop) for line in good]
    assert "rec.csv: no column 'u2'" in _run(tmp_path, no_u2, capsys)
    renamed = [good[0].replace("theta1", "gyro1"), *good[1:]]
    assert "rec.csv: unknown column 'gyro1'" in _run(tmp_path, renamed, capsys)
    three = [good[0] + ",q3", *(line + ",0.0" for line in good[1:])]
    assert "rec.csv: column 'q3': the robot has 2 joints" in _run(tmp_path, three, capsys)


def test_an_unknown_mode_name(tmp_path, capsys, good):
    err = _run(tmp_path, _cell(good, 4, "mode", "SEA-XYZ"), capsys)
    assert err.startswith("bistiff: error: rec.csv: row 4, column mode: mode 'SEA-XYZ'")


def test_fewer_samples_than_free_parameters(tmp_path, capsys, good):
    err = _run(tmp_path, good[:3], capsys, table='free = ["mass", "inertia", "com", "stiffness", "spring_inertia"]\n')
    assert "measured values for 10 free parameters" in err


@pytest.mark.parametrize("table,says", [
    ('free = ["masses"]\n', "identify.free: 'masses' is not a parameter"),
    ('free = ["mass"]\nknown = {mass = [5.0, 4.6]}\n', "mass1, mass2 both free and known"),
    ('free = ["torque_max"]\n', "identifying the friction clutches' capacity is not supported yet"),
    ('free = ["mass"]\nnoise = {gyro = 0.1}\n', "identify.noise.gyro: not a channel"),
    ('free = ["mass"]\nbounds = {mass = [3.0, 1.0]}\n', "need lo < hi"),
    ('free = ["mass"]\ncompiled = "yes"\n', "identify.compiled = 'yes': must be true or false")])
def test_bad_identify_tables(tmp_path, capsys, good, table, says):
    assert says in _run(tmp_path, good, capsys, table=table)


def test_a_missing_recording(tmp_path, capsys, good):
    (tmp_path / "exp.toml").write_text(HEAD + '[identify]\nrecordings = ["nowhere.csv"]\nfree = ["mass"]\n')
    assert main(["identify", str(tmp_path / "exp.toml"), "--out", str(tmp_path / "out")]) == 2
    assert "nowhere.csv: no such recording" in capsys.readouterr().err
