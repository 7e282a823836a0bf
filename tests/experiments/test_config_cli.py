"""Experiment files through the real CLI (subprocesses): bad input gets one clear line and exit code 2,
solver failures exit 3, results are never half-written or silently replaced, interrupts leave nothing."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from tests.helpers.files import BAD, BASE, cli, sub
from tests.helpers.paths import EXAMPLES


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_input(case, tmp_path):
    _, text, command, message, code = case
    path = tmp_path / "exp.toml"
    if text is not None:
        path.write_text(text)
    r = cli(command, str(path))
    assert r.returncode == code, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr  # one line, no traceback
    assert message in lines[0]
    assert "Traceback" not in r.stderr


def test_enough_distinct_bad_inputs():
    assert len({c[0] for c in BAD}) >= 25


def test_good_file_checks(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text(BASE)
    r = cli("check", str(path))
    assert r.returncode == 0 and r.stdout.startswith("ok: t: bsa, 2 links")


def test_unwritable_output(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text(BASE)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = cli("simulate", str(path), "--out", str(blocker / "sub"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "is a file, not a folder" in r.stderr


def test_infeasible_target_is_a_solver_failure(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text(sub('objective = "max_tcp_speed"', 'objective = "min_effort"\ntarget_speed = 40.0')
                    .replace("[method]", "[solver]\nmax_iter = 200\n[method]"))
    out = tmp_path / "out"
    r = cli("run", str(path), "--out", str(out))
    assert r.returncode == 3, r.stderr
    assert "Ipopt status" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_debug_shows_traceback(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text(sub("mass = 4.6", "mass = -4.6"))
    r = cli("--debug", "check", str(path))
    assert r.returncode != 0 and "Traceback" in r.stderr


def test_run_then_refuse_other_experiment_then_force(tmp_path):
    a, c = tmp_path / "a.toml", tmp_path / "c.toml"
    a.write_text(BASE)
    c.write_text(sub("stiffness = 100.0", "stiffness = 90.0"))
    out = tmp_path / "out"
    r = cli("simulate", str(a), "--out", str(out))
    assert r.returncode == 0, r.stderr
    first = json.loads((out / "summary.json").read_text())
    assert first["v_tcp"] > 0 and (out / "states.csv").exists()
    r = cli("simulate", str(a), "--out", str(out))  # the same experiment again: fine
    assert r.returncode == 0
    r = cli("simulate", str(c), "--out", str(out))
    assert r.returncode == 2 and "holds results of another experiment" in r.stderr
    assert json.loads((out / "summary.json").read_text())["v_tcp"] == first["v_tcp"]
    r = cli("simulate", str(c), "--out", str(out), "--force")
    assert r.returncode == 0
    assert json.loads((out / "summary.json").read_text())["v_tcp"] != first["v_tcp"]


def test_determinism(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text(BASE)
    outs = []
    for k in range(2):
        r = cli("run", str(path), "--out", str(tmp_path / f"o{k}"))
        assert r.returncode == 0, r.stderr
        s = json.loads((tmp_path / f"o{k}" / "summary.json").read_text())
        outs.append((s["v_tcp"], s["switch_times"], s["energy_injected"], s["iterations"]))
    assert outs[0] == outs[1]


def test_interrupt_leaves_no_partial_files(tmp_path):
    """SIGINT while the solver runs: exit 130, a message, and no result or temporary folder left."""
    out = tmp_path / "out"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    p = subprocess.Popen([sys.executable, "-m", "bistiff.cli", "run", "sim1-vsa", "--out", str(out)],
                         stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    line = p.stderr.readline()  # "sim1-vsa: solving ..." is printed before the NLP is built and solved
    assert "solving" in line
    line = p.stderr.readline()  # printed at Ipopt's first iteration: the solve runs now (106 iterations)
    assert "Ipopt iteration 1," in line, line
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted; no partial results were kept" in err
    assert not out.exists()
    assert not [q for q in tmp_path.iterdir() if q.name.startswith(".out")]


def test_shipped_experiments_check_and_show():
    r = cli("experiments", "list")
    assert r.returncode == 0 and {"sim1", "sim1-vsa", "sim2", "sim3"} <= {ln.split()[0] for ln in r.stdout.splitlines()}
    r = cli("experiments", "show", "sim1")
    assert r.returncode == 0 and 'modes = ["SEA-DEC", "DEC-SEA"]' in r.stdout
    for name in ("sim1", "sim1-vsa", "sim2", "sim3"):
        assert cli("check", name).returncode == 0
    r = cli("experiments", "show", "nope")
    assert r.returncode == 2 and "not shipped" in r.stderr


def test_user_folder_is_never_replaced(tmp_path):
    """A folder with the user's own files is never replaced, not even with --force, and nothing is left
    beside it; the check comes before any work."""
    exp = tmp_path / "e.toml"
    exp.write_text(BASE)
    mine = tmp_path / "mydata"
    mine.mkdir()
    (mine / "thesis.tex").write_text("years of work")
    for cmd in (["run", str(exp)], ["simulate", str(exp)], ["run", str(exp), "--force"]):
        r = cli(*cmd, "--out", str(mine))
        assert r.returncode == 2 and "did not write" in r.stderr and "Traceback" not in r.stderr, r.stderr
    r = cli("reproduce", "sim1", "--quick", "--out", str(tmp_path))  # runs into tmp_path/sim1: fine
    said = r.stdout.strip().splitlines()  # issue 34, item 4: the report and the summary, on stdout, last
    assert r.returncode == 0 and said[-2:] == [f"report: {tmp_path / 'report.md'} and {tmp_path / 'report.html'}",
                                               f"summary: {tmp_path / 'sim1' / 'summary.json'}"], said
    (tmp_path / "sim2").mkdir()
    (tmp_path / "sim2" / "notes.txt").write_text("mine")
    r = cli("reproduce", "--quick", "--out", str(tmp_path))
    assert r.returncode == 2 and "sim2" in r.stderr and "did not write" in r.stderr
    r = cli("discover", str(exp), "--max-length", "1", "--out", str(mine))
    assert r.returncode == 2 and "did not write" in r.stderr
    assert sorted(p.name for p in mine.iterdir()) == ["thesis.tex"]
    assert (mine / "thesis.tex").read_text() == "years of work"
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_out_dot_refused_before_any_work(tmp_path):
    exp = tmp_path / "e.toml"
    exp.write_text(BASE)
    t = time.perf_counter()
    r = cli("run", str(exp), "--out", ".", cwd=tmp_path)
    assert r.returncode == 2 and "working folder" in r.stderr
    assert time.perf_counter() - t < 60  # no solve happened (it would also leave no .partial-* folder)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.toml"]


def test_discover_refuses_another_experiments_folder(tmp_path):
    a, b2 = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(BASE.replace("intervals = [8, 4]", "intervals = [4, 2]"))
    b2.write_text(BASE.replace("intervals = [8, 4]", "intervals = [4, 2]").replace("mass = 4.6", "mass = 3.0"))
    out = tmp_path / "disc"
    r = cli("discover", str(a), "--max-length", "1", "--intervals", "4", "--workers", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    ranking = (out / "ranking.csv").read_text()
    r = cli("discover", str(b2), "--max-length", "1", "--intervals", "4", "--workers", "1", "--out", str(out))
    assert r.returncode == 2 and "another experiment" in r.stderr
    assert (out / "ranking.csv").read_text() == ranking


def test_engage_reading_from_a_toml(tmp_path):
    """Both ramp readings run from an experiment file; starting the engaging ramp after the release leaves
    both clutches of the switching joint open for t_separate, so the commanded capacities differ."""
    speeds = {}
    for engage in ("with_release", "after_release"):
        f = tmp_path / f"{engage}.toml"
        f.write_text(BASE + f'[simulate.friction]\ntorque_max = 30.0\nengage = "{engage}"\n')
        out = tmp_path / engage
        r = cli("simulate", str(f), "--out", str(out))
        assert r.returncode == 0, r.stderr
        s = json.loads((out / "summary.json").read_text())
        speeds[engage] = s["v_tcp"]
        assert s["experiment"]["simulate"]["friction"]["engage"] == engage
    assert speeds["with_release"] != speeds["after_release"]
    bad = tmp_path / "bad.toml"
    bad.write_text(BASE + '[simulate.friction]\nengage = "later"\n')
    r = cli("check", str(bad))
    assert r.returncode == 2 and "simulate.friction.engage" in r.stderr and "with_release" in r.stderr


@pytest.mark.parametrize("case, text, message", [
    ("absurd mass", sub("mass = 5.0", "mass = 1e308"), "links[0].mass = 1e+308: must be <= 10000 kg"),
    ("singular link", sub("inertia = 0.0453", "inertia = 0.0\ncom = 0.0"), "links[0].inertia = 0 with com = 0"),
    ("absurd horizon", sub("t_f = 0.2", "t_f = 1e6"), "problem.t_f = 1e+06: must be <= 100 s"),
    ("absurd stiffness", sub("stiffness = 100.0", "stiffness = 1e12"),
     "actuator.stiffness[0] = 1e+12: must be <= 1e+07"),
    ("absurd gravity", sub("gravity = 9.81", "gravity = 1e9"), "gravity = 1e+09: must be <= 100"),
])
def test_magnitudes_and_degenerate_robots(case, text, message, tmp_path):
    """Values no robot has, and a robot whose mass matrix is singular, are refused with a message naming the
    key (before: a mass of 1e308 passed `check` and crashed the integrator)."""
    f = tmp_path / "e.toml"
    f.write_text(text)
    r = cli("check", str(f))
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_controls_file_gap_and_short_end(tmp_path):
    """A controls file with a gap in time is refused (it was bridged silently), one that ends before t_f too
    (it stopped the simulation early without a word)."""
    rows = "t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC,2.0,2.0\n{a},{b},DEC-SEA,0.0,0.0\n"
    for a, b2, message in ((0.12, 0.2, "must be contiguous"), (0.1, 0.15, "ends at t = 0.15 s")):
        (tmp_path / "c.csv").write_text(rows.format(a=a, b=b2))
        f = tmp_path / "e.toml"
        f.write_text(BASE.replace('controls = "constant"\nconstant = [2.0, 2.0]\nswitch_times = [0.0, 0.15]\n',
                                  'controls = "c.csv"\n'))
        r = cli("simulate", str(f), "--out", str(tmp_path / "out"))
        assert r.returncode == 2 and message in r.stderr, r.stderr
        assert not (tmp_path / "out").exists()


def test_a_folder_does_not_shadow_a_shipped_experiment(tmp_path):
    (tmp_path / "sim1").mkdir()
    r = cli("check", "sim1", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith("ok: sim1: bsa, 2 links"), r.stderr


def test_state_bounds_keep_the_experiment_name(tmp_path):
    """A loop variable once shadowed the experiment's name: state_bounds = {q1 = ...} renamed it "q1"."""
    f = tmp_path / "e.toml"
    f.write_text(sub("[method]", "state_bounds = { q1 = [-1.0, 1.0] }\n[method]"))
    r = cli("check", str(f))
    assert r.returncode == 0 and r.stdout.startswith("ok: t: "), r.stdout + r.stderr


def test_one_link_is_said_in_the_singular(tmp_path):
    f = tmp_path / "one.toml"
    f.write_text((EXAMPLES / "one_link_bsa.toml").read_text())
    r = cli("check", str(f))
    assert r.returncode == 0 and ", 1 link," in r.stdout, r.stdout
