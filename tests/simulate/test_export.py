"""The joint-trajectory export (issue 16): `run` writes trajectory.csv / .npz with the documented columns,
and `bistiff simulate` reads either back (controls held row to row, the schedule from the mode column) to the
run's own replay."""

import json

import numpy as np
import pytest

from bistiff.cli import main
from bistiff.simulate.export import is_trajectory_file, load_trajectory
from tests.helpers.runs import coarse_urdf_run


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return coarse_urdf_run(tmp_path_factory, "export")


def test_the_export_has_the_documented_columns(run_dir):
    out, _ = run_dir
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header == ["t", "mode", "clutch1", "clutch2", "q1", "q2", "dq1", "dq2", "theta1", "theta2", "dtheta1",
                      "dtheta2", "psi1", "psi2", "dpsi1", "dpsi2", "u1", "u2"]
    z = np.load(out / "trajectory.npz")
    assert list(z["columns"]) == header
    assert z["clutch1"][0] == "SEA" and z["clutch1"][-1] == "DEC" and z["clutch2"][0] == "DEC"
    np.testing.assert_array_equal(z["u1"], z["dtheta1"])  # a BSA's inputs are its motor velocities
    assert is_trajectory_file(out / "trajectory.csv") and not is_trajectory_file(out / "controls.csv")


@pytest.mark.parametrize("name", ["trajectory.csv", "trajectory.npz", "controls.csv"])
def test_simulate_reads_the_export_back(run_dir, tmp_path, name):
    """And the run's own controls.csv (its optimum lies within Ipopt's bound relaxation of the motor bound, once
    refused by simulate's bound check)."""
    out, text = run_dir
    run_summary = json.loads((out / "summary.json").read_text())
    exp = tmp_path / "replay.toml"
    exp.write_text(text + f'\n[simulate]\ncontrols = "{out / name}"\n')
    sim = tmp_path / "sim"
    assert main(["simulate", str(exp), "--out", str(sim)]) == 0
    s = json.loads((sim / "summary.json").read_text())
    assert s["v_tcp"] == pytest.approx(run_summary["replay_v_tcp"], rel=1e-9)
    if name == "controls.csv":
        return
    controls, schedule = load_trajectory(out / name)
    assert schedule is not None and [str(m) for m in schedule.modes] == ["SEA-DEC", "DEC-SEA"]
    assert schedule.times[1] == pytest.approx(run_summary["switch_times"][0], rel=1e-12)


def test_a_malformed_trajectory_is_refused(tmp_path):
    bad = tmp_path / "t.csv"
    bad.write_text("t,mode,q1\n0,SEA,0\n")
    with pytest.raises(ValueError, match="a trajectory needs the columns t and u1"):
        load_trajectory(bad)
    bad.write_text("t,mode,u1\n0.1,SEA,0\n0.0,SEA,0\n")
    with pytest.raises(ValueError, match="the times must not decrease"):
        load_trajectory(bad)


def test_a_trajectory_file_read_column_by_column(tmp_path):
    """What a hand-written or spreadsheet file may hold: a byte-order mark, inputs u1 ... u10 ordered by number,
    two sample times (the least), rows sharing a time (the last holds), a schedule from the mode column."""
    path = tmp_path / "t.csv"
    head = ",".join(["t", "mode"] + [f"u{i}" for i in (10, 2, 1, 3, 4, 5, 6, 7, 8, 9)])
    rows = ["0,SEA-DEC," + ",".join(str(i) for i in (10, 2, 1, 3, 4, 5, 6, 7, 8, 9)),
            "0.1,SEA-DEC," + ",".join("0" for _ in range(10)),
            "0.1,DEC-SEA," + ",".join("-1" for _ in range(10)),
            "0.3,DEC-SEA," + ",".join("-1" for _ in range(10))]
    path.write_bytes(("\ufeff" + head + "\r\n" + "\r\n".join(rows) + "\r\n").encode("utf-8"))
    controls, schedule = load_trajectory(path)
    np.testing.assert_array_equal(controls.times, [0.0, 0.1, 0.3])
    np.testing.assert_array_equal(controls.values[0], np.arange(1.0, 11.0))  # u1 ... u10, by number
    np.testing.assert_array_equal(controls.values[1], -np.ones(10))  # the last row at t = 0.1
    assert [(t, m.name) for t, m in schedule.entries] == [(0.0, "SEA-DEC"), (0.1, "DEC-SEA")]
    path.write_text("t,u1\n0,1\n0.2,1\n")  # two times: one interval, no mode column: no schedule
    controls, schedule = load_trajectory(path)
    assert controls.values.shape == (1, 1) and schedule is None


@pytest.mark.parametrize("text, message", [
    ("t,u1\n", "t.csv: no samples"),
    ("t,u1\n0,1\n", "t.csv: needs two sample times or more"),
    ("t,u1\n0,1\n0,2\n", "t.csv: needs two sample times or more"),
    ("t,u1\n0,1\n0.1,fast\n", "t.csv: malformed trajectory: column u1, row 2: 'fast' is not a number"),
    ("t,u1\nnow,1\n0.1,1\n", "t.csv: malformed trajectory: column t, row 1: 'now' is not a number"),
])
def test_what_a_trajectory_file_cannot_be_is_named(tmp_path, text, message):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        load_trajectory(path)
    assert str(info.value) == f"{path}: {message.split(': ', 1)[1]}"


def test_an_npz_is_read_without_pickles(tmp_path):
    good, bad = tmp_path / "t.npz", tmp_path / "p.npz"
    np.savez(good, t=np.array([0.0, 0.1, 0.2]), u1=np.array([1.0, 2.0, 2.0]))
    controls, schedule = load_trajectory(good)
    np.testing.assert_array_equal(controls.values.ravel(), [1.0, 2.0]) and schedule is None
    np.savez(bad, t=np.array([0.0, 0.1]), u1=np.array([{"a": 1}, {"b": 2}], dtype=object))
    with pytest.raises(ValueError) as info:
        load_trajectory(bad)
    assert str(info.value).startswith(f"{bad}: not a trajectory .npz numpy reads (ValueError: ")
    (tmp_path / "z.npz").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(ValueError, match=r"z.npz: not a trajectory .npz numpy reads \(BadZipFile: "):
        load_trajectory(tmp_path / "z.npz")
