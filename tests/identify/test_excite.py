"""`bistiff excite`: commands a robot can play, inside its limits, visiting every clutch mode, the most
informative candidate chosen; played on a robot and identified, they give what they predicted."""

import json

import numpy as np
import pytest

from bistiff.cli import main
from bistiff.identify.fit import fit
from bistiff.identify.model import ParameterSet
from bistiff.identify.recording import read_recording
from bistiff.identify.synthetic import Noise, play, robot

EXP = ('[robot]\npreset = "paper"\n[actuator]\nkind = "bsa"\nstiffness = 100.0\nspring_inertia = 0.001\n'
       '[problem]\nt_f = 0.2\nmodes = ["SEA-DEC", "DEC-SEA"]\n'
       '[identify]\nrecordings = ["rec.csv"]\nfree = ["mass", "stiffness"]\nnoise = {q = 1e-4, theta = 1e-4}\n')


@pytest.fixture(scope="module")
def excited(tmp_path_factory):
    d = tmp_path_factory.mktemp("excite")
    (d / "exp.toml").write_text(EXP)
    assert main(["excite", str(d / "exp.toml"), "--out", str(d / "out"), "--duration", "1", "--candidates",
                 "3"]) == 0
    return d / "out"


def test_the_commands_a_robot_plays(excited):
    s = json.loads((excited / "excitation.json").read_text())
    header = (excited / "excitation.csv").read_text().splitlines()[0].split(",")
    assert header == ["t", "mode", "u1", "u2"]
    scores = [c["log_det"] for c in s["candidates"]]
    assert len(scores) == 3 and s["log_det"] == max(scores) and s["chosen"] == int(np.argmax(scores))
    assert set(s["predicted_std"]) == {"mass1", "mass2", "stiffness1", "stiffness2"}
    assert (excited / "fig_excitation.png").is_file()


def test_played_and_identified_it_gives_what_it_predicted(excited, tmp_path):
    """The commands on a robot with other masses and stiffnesses, recorded with the planned noise, then fitted:
    within 1 %, and each standard error within a factor 2 of the one predicted at the nominal values."""
    import csv

    with (excited / "excitation.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    u = np.array([[float(r["u1"]), float(r["u2"])] for r in rows])
    assert np.abs(u).max() <= 2.0  # the motor bound
    modes = {r["mode"] for r in rows}
    assert modes == {"SEA-SEA", "SEA-DEC", "DEC-SEA", "DEC-DEC"}  # every mode visited
    # the file as a recording with no measured channel yet: add what the robot measures when it plays it
    lines = (excited / "excitation.csv").read_text().splitlines()
    (tmp_path / "cmd.csv").write_text("\n".join([lines[0] + ",q1,q2", *(line + ",0,0" for line in lines[1:])]) + "\n")
    commands = read_recording(tmp_path / "cmd.csv", 2)
    truth = robot(mass=(1.05, 0.97), stiffness=(0.92, 1.06))
    rec = play(truth, commands, Noise(1e-4, np.random.default_rng(3)))
    ps = ParameterSet(robot(), ["mass1", "mass2", "stiffness1", "stiffness2"], {})
    f = fit(ps, [rec], sigma={"q": 1e-4, "theta": 1e-4}, bounds={q.name: (0.2 * q.nominal, 5 * q.nominal)
                                                               for q in ps.free})
    values = ps.values(f.p)
    predicted = json.loads((excited / "excitation.json").read_text())["predicted_std"]
    want = {"mass1": 5.25, "mass2": 4.462, "stiffness1": 92.0, "stiffness2": 106.0}
    for i, name in enumerate(ps.names):
        assert values[name] == pytest.approx(want[name], rel=1e-2)
        sd = np.sqrt(f.covariance[i, i]) * ps.by_name[name].nominal
        assert 0.5 < sd / predicted[name] < 2.0, (name, sd, predicted[name])
