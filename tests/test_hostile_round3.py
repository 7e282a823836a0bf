"""Hostile input, round three (issue 29), by category: every case ends as the README's exit-code contract says
(2 and one line naming the field for bad input, never "internal error"), nothing of a user's is touched.

Categories: concurrent runs on one folder; paths and files that are not what they seem (symlink loops,
devices, folders, truncated files); sizes and magnitudes (Ipopt's integer range, chains too long from URDF,
animations without a bound); messages a person can act on (look-alike characters, byte order marks, control
characters, hints that fit the problem, timing errors beyond the motion).
"""

import json
import subprocess
import sys
import time

import pytest

from bistiff.cli import main
from tests.helpers.files import BASE, cli, sub
from tests.helpers.paths import URDF_EXAMPLES
from tests.helpers.runs import coarse_urdf_run

HOLD = """
import sys, time
from pathlib import Path
from bistiff.engine.io import output_lock
with output_lock(Path(sys.argv[1]), replaceable=False):
    print("held", flush=True)
    time.sleep(60)
"""


def _one_line_exit_2(capsys, argv, *needles):
    capsys.readouterr()
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "internal error" not in err, err
    for n in needles:
        assert n in err, err
    return err


# --- concurrent runs on one folder ------------------------------------------------------------------------
@pytest.fixture
def held(tmp_path):
    """A folder another process holds (as a running bistiff command does); yields (folder, its pid)."""
    procs = []

    def hold(folder):
        p = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], stdout=subprocess.PIPE, text=True)
        assert p.stdout.readline().strip() == "held"
        procs.append(p)
        return p.pid

    yield hold
    for p in procs:
        p.kill()
        p.wait()


@pytest.mark.parametrize("command, where", [
    (["run", "e.toml"], ""), (["simulate", "e.toml"], ""), (["reproduce", "sim1", "--quick"], ""),
    (["discover", "e.toml", "--max-length", "1", "--intervals", "4"], ""), (["design", "design"], "design"),
    (["robustness", "robustness"], "robustness")])
def test_a_second_run_into_a_held_folder_is_refused_at_once(command, where, held, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "e.toml").write_text(BASE)
    out = tmp_path / "out"
    pid = held(out / where if where else out)
    t0 = time.perf_counter()
    err = _one_line_exit_2(capsys, [*command, "--out", str(out)], "another bistiff run", f"pid {pid}")
    assert time.perf_counter() - t0 < 10, err  # refused before any work
    assert not (out / where / "summary.json").exists()


def test_animate_into_a_held_folder_is_refused(held, tmp_path_factory, capsys):
    run, _ = coarse_urdf_run(tmp_path_factory, "held")
    pid = held(run)
    _one_line_exit_2(capsys, ["animate", str(run)], "another bistiff run", f"pid {pid}")


def test_two_runs_started_together_one_wins_one_is_told(tmp_path):
    """Two `bistiff run` of different experiments into one --out: one writes it, the other exits 2 naming it."""
    (tmp_path / "a.toml").write_text(BASE)
    (tmp_path / "b.toml").write_text(sub('name = "t"', 'name = "other"'))
    procs = [subprocess.Popen([sys.executable, "-m", "bistiff.cli", "run", f, "--out", "same"], cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for f in ("a.toml", "b.toml")]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(c for c, _ in results)
    assert codes == [0, 2], results
    loser = next(err for c, err in results if c == 2)
    assert "another bistiff run (pid" in loser and "internal error" not in loser
    winner = next(i for i, (c, _) in enumerate(results) if c == 0)
    assert json.loads((tmp_path / "same" / "summary.json").read_text())["name"] == ("t", "other")[winner]
    assert not list(tmp_path.glob(".*bistiff-lock"))  # released


def test_the_workers_of_one_study_share_its_folder(tmp_path, capsys):
    """Two processes of one discovery write its cases: they are not two runs."""
    (tmp_path / "e.toml").write_text(BASE)
    assert main(["discover", str(tmp_path / "e.toml"), "--max-length", "1", "--intervals", "4", "--workers", "2",
                 "--out", str(tmp_path / "d")]) == 0


# --- paths and files that are not what they seem ----------------------------------------------------------
def test_an_output_folder_that_is_a_symlink_loop(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "e.toml").write_text(BASE)
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    for command in (["run", "e.toml"], ["discover", "e.toml", "--max-length", "1"]):
        _one_line_exit_2(capsys, [*command, "--out", "a"], "--out a:")


@pytest.mark.parametrize("what", ["experiment", "urdf", "controls"])
@pytest.mark.parametrize("thing", ["/dev/zero", "folder", "fifo"])
def test_files_that_are_not_regular_files(what, thing, tmp_path, capsys, monkeypatch):
    """Refused before reading (a device with no end grew to 24 GB), as "not a regular file" / "a folder"."""
    import os

    monkeypatch.chdir(tmp_path)
    path = {"/dev/zero": "/dev/zero", "folder": str(tmp_path / "d"), "fifo": str(tmp_path / "f")}[thing]
    if thing == "folder":
        os.mkdir(path)
    elif thing == "fifo":
        os.mkfifo(path)
    if what == "experiment":
        target = path
    elif what == "urdf":
        (tmp_path / "u.toml").write_text((URDF_EXAMPLES / "paper_arm.toml").read_text().replace(
            'urdf = "paper_arm.urdf"', f'urdf = "{path}"'))
        target = "u.toml"
    else:
        (tmp_path / "c.toml").write_text(BASE.replace('controls = "constant"\nconstant = [2.0, 2.0]\n'
                                                      'switch_times = [0.0, 0.15]\n', f'controls = "{path}"\n'))
        target = "c.toml"
    command = "simulate" if what == "controls" else "check"
    argv = [command, target] + (["--out", "o"] if command == "simulate" else [])
    _one_line_exit_2(capsys, argv, "folder" if thing == "folder" else "not a regular file")


def test_a_truncated_trajectory_npz_as_controls(tmp_path_factory, capsys, monkeypatch):
    run, text = coarse_urdf_run(tmp_path_factory, "npz")
    data = (run / "trajectory.npz").read_bytes()
    d = run.parent
    (d / "cut.npz").write_bytes(data[: len(data) // 2])
    (d / "e.toml").write_text(text + '\n[simulate]\ncontrols = "cut.npz"\n')
    monkeypatch.chdir(d)
    _one_line_exit_2(capsys, ["simulate", "e.toml", "--out", "o"], "simulate.controls:", "cut.npz",
                     "not a trajectory .npz")


def test_a_controls_file_for_another_robot(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "c.csv").write_text("t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC-SEA,1,1\n0.1,0.2,DEC-SEA-SEA,0,0\n")
    (tmp_path / "e.toml").write_text(BASE.replace('controls = "constant"\nconstant = [2.0, 2.0]\n'
                                                  'switch_times = [0.0, 0.15]\n', 'controls = "c.csv"\n'))
    _one_line_exit_2(capsys, ["simulate", "e.toml", "--out", "o"], "mode SEA-DEC-SEA", "3 joints",
                     "the robot has 2")


# --- sizes and magnitudes -------------------------------------------------------------------------------
@pytest.mark.parametrize("value, message", [("3000000000", "solver.max_iter = 3000000000: must be <= 2147483647"),
                                            ("1e20", "solver.max_iter = 1e+20: must be an integer")])
def test_solver_options_outside_ipopts_range(value, message, tmp_path, capsys):
    (tmp_path / "e.toml").write_text(BASE + f"[solver]\nmax_iter = {value}\n")
    _one_line_exit_2(capsys, ["run", str(tmp_path / "e.toml"), "--out", str(tmp_path / "o")], message)


def test_an_option_ipopt_refuses_is_bad_input():
    import bistiff as b
    from bistiff.errors import ConfigError
    from bistiff.ocp import Collocation, IpoptOptions, MaxTcpSpeed, OcpProblem, solve

    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    with pytest.raises(ConfigError, match="solver: Ipopt refused the options .*acceptable_iter = -5"):
        solve(OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA")),
              Collocation(intervals=(4, 2)), IpoptOptions(extra={"acceptable_iter": -5}))


def test_a_urdf_chain_beyond_the_size_limit(tmp_path, capsys):
    n, parts, prev = 40, ['<robot name="big"><link name="base"/>'], "base"
    for i in range(n):
        parts.append(f'<joint name="j{i}" type="revolute"><parent link="{prev}"/><child link="l{i}"/>'
                     f'<origin xyz="0 0 {-0.1 if i else 0}"/><axis xyz="0 1 0"/>'
                     '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
                     f'<link name="l{i}"><inertial>'
                     '<mass value="1"/><origin xyz="0 0 -0.05"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" '
                     'ixz="0" iyz="0"/></inertial></link>')
        prev = f"l{i}"
    parts.append(f'<joint name="t" type="fixed"><parent link="{prev}"/><child link="tcp"/><origin xyz="0 0 -0.1"/>'
                 '</joint><link name="tcp"/></robot>')
    (tmp_path / "big.urdf").write_text("".join(parts))
    (tmp_path / "e.toml").write_text((URDF_EXAMPLES / "paper_arm.toml").read_text().replace(
        'urdf = "paper_arm.urdf"', 'urdf = "big.urdf"'))
    _one_line_exit_2(capsys, ["check", str(tmp_path / "e.toml")], "robot.urdf", "40 links", "at most 32")


def test_animations_are_bounded_and_say_so(tmp_path_factory, capsys):
    """240 frames a second slowed 1000 times would be 48 001 frames: at most MAX_FRAMES are drawn, faster, and
    the manifest and the progress say so; --max-seconds holds while rendering."""
    from PIL import Image

    from bistiff.plotting.animate import MAX_FRAMES, frame_plan

    assert frame_plan(100.0, 50, 10.0) == (MAX_FRAMES, pytest.approx(10.0 * 999 / 50000), 50001)
    run, _ = coarse_urdf_run(tmp_path_factory, "bounded")
    t0 = time.perf_counter()
    assert main(["animate", str(run), "--fps", "240", "--slowdown", "1000"]) == 0
    assert time.perf_counter() - t0 < 120
    err = capsys.readouterr().err
    estimate = err.index(f"animate: animation: {MAX_FRAMES} frames (of 48001 asked: at most {MAX_FRAMES}")
    assert estimate < err.index(f"animate: animation: 100/{MAX_FRAMES} frames")  # the estimate, then the count
    assert f"animate: animation: {MAX_FRAMES}/{MAX_FRAMES} frames" in err
    entry = json.loads((run / "animations.json").read_text())["animations"][0]
    assert entry["frames"] == MAX_FRAMES and entry["requested_frames"] == 48001
    assert entry["slowdown"] == pytest.approx(1000 * 999 / 48000)
    assert Image.open(run / "animation.gif").n_frames <= MAX_FRAMES  # (pillow merges repeated frames)
    assert main(["animate", str(run), "--max-seconds", "0.3"]) == 3  # 1000 frames do not render in 0.3 s
    assert "bistiff: stopped:" in capsys.readouterr().err


# --- messages a person can act on -------------------------------------------------------------------------
def test_a_look_alike_hyphen_is_named(tmp_path, capsys):
    (tmp_path / "e.toml").write_text(BASE.replace('"SEA-DEC", "DEC-SEA"', '"SEA\u2010DEC", "DEC-SEA"'))
    _one_line_exit_2(capsys, ["check", str(tmp_path / "e.toml")], "problem.modes[0]", "character 4 is U+2010 (HYPHEN)")


def test_byte_order_marks_are_accepted(tmp_path, capsys):
    (tmp_path / "e.toml").write_bytes(b"\xef\xbb\xbf" + BASE.encode())
    assert main(["check", str(tmp_path / "e.toml")]) == 0
    (tmp_path / "c.csv").write_bytes(b"\xef\xbb\xbft_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC,2.0,2.0\n"
                                     b"0.1,0.2,DEC-SEA,0,0\n")
    (tmp_path / "s.toml").write_text(BASE.replace('controls = "constant"\nconstant = [2.0, 2.0]\n'
                                                  'switch_times = [0.0, 0.15]\n', 'controls = "c.csv"\n'))
    assert main(["simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")]) == 0


def test_control_characters_from_a_file_are_escaped(tmp_path):
    (tmp_path / "e.toml").write_text(BASE.replace('name = "t"', 'name = "a\\nb\\u001b[31mred\\u0000"'))
    r = cli("check", str(tmp_path / "e.toml"))
    assert r.returncode == 0 and "\x1b" not in r.stdout and "\x00" not in r.stdout
    assert "a\\nb\\x1b[31mred\\x00" in r.stdout and len(r.stdout.strip().splitlines()) == 1


def test_the_hint_of_an_infeasible_problem_fits_it(tmp_path):
    """Fixed durations and a link-speed limit no motion can meet: the hint names those, not a target speed."""
    from bistiff.experiments.config import loads
    from bistiff.experiments.hints import hint

    exp = loads(BASE.replace("[method]", "[limits]\nlink_speed = 0.001\n[method]").replace(
        'modes = ["SEA-DEC", "DEC-SEA"]', 'modes = ["SEA-DEC", "DEC-SEA"]\ndurations = [0.1, 0.1]\n'
        'free_durations = false'))
    h = hint(exp, "Infeasible_Problem_Detected")
    assert "target speed" not in h and "limits" in h and "link_speed" in h and "durations" in h
    assert "target_speed" in hint(loads(BASE.replace('objective = "max_tcp_speed"',
                                                     'objective = "min_effort"\ntarget_speed = 9.0')),
                                  "Infeasible_Problem_Detected")


@pytest.mark.parametrize("key", ["clutch_jitter", "clutch_latency", "delay"])
def test_timing_errors_beyond_the_motion_are_refused(key, tmp_path, capsys):
    (tmp_path / "e.toml").write_text(BASE + f"[robustness]\n{key} = 0.5\n")
    _one_line_exit_2(capsys, ["check", str(tmp_path / "e.toml")], f"robustness.{key} = 0.5 s",
                     "must be < problem.t_f = 0.2 s")
