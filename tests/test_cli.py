"""The command-line entry point, run as a user runs it (in a subprocess)."""

import json
import subprocess
import sys

import bistiff


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "bistiff.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_version_and_help():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"bistiff {bistiff.__version__}"
    r = run("--help")
    assert r.returncode == 0 and "reproduce" in r.stdout


def test_describe_writes_table_one(tmp_path):
    r = run("describe", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    info = json.loads((tmp_path / "model.json").read_text())
    assert info["modes"]["SEA-DEC"] == [[1, 0, -1, 0], [0, 1, 0, 0]]
    assert info["chain"]["links"][1]["mass"] == 4.6


def test_run_puts_its_results_on_stdout(tmp_path, capsys):
    """Issue 34, item 2: the headline result (and MuJoCo's) on stdout, progress on stderr, the summary's path."""
    import json

    from bistiff.cli import main
    from tests.helpers.files import paper_experiment

    out = tmp_path / "o"
    assert main(["run", str(paper_experiment(tmp_path)), "--out", str(out)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    s = json.loads((out / "summary.json").read_text())
    assert lines == [f"m: v_TCP(t_f) = {s['v_tcp']:.4f} m/s (optimiser), {s['replay_v_tcp']:.4f} replayed",
                     f"MuJoCo: v_TCP(t_f) = {s['mujoco']['v_tcp_mujoco']:.4f} m/s "
                     f"({s['mujoco']['rel_diff']:+.1e} from bistiff's)",
                     f"summary: {out / 'summary.json'}"]


def test_experiments_list_gives_whole_first_sentences(capsys):
    """Issue 34, item 3: the descriptions were cut at the end of the first comment line, mid-sentence."""
    from bistiff.cli import main

    assert main(["experiments", "list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert {ln.split()[0] for ln in lines} >= {"sim1", "sim1-vsa", "sim2", "sim3", "design", "robustness"}
    for line in lines:
        assert line.rstrip().endswith((".", ")")), line  # a whole sentence
    design = next(ln for ln in lines if ln.startswith("design "))
    assert design.endswith("on clutches that transmit at most 30 Nm (Simulation 3's M_max).")


def test_every_command_ends_with_the_path_of_its_summary(tmp_path, capsys):
    """Issue 34, item 4: each command that writes a summary says where it is, last, on stdout."""
    from bistiff.cli import main
    from tests.helpers.files import paper_experiment

    exp = paper_experiment(tmp_path, extra='[simulate]\ncontrols = "constant"\nconstant = [1.0, 1.0]\n'
                                           "switch_times = [0.0, 0.1]\n")
    runs = {"run": (["run", str(exp), "--out", str(tmp_path / "r")], tmp_path / "r" / "summary.json"),
            "simulate": (["simulate", str(exp), "--out", str(tmp_path / "s")], tmp_path / "s" / "summary.json"),
            "mujoco": (["mujoco", str(tmp_path / "s"), "--out", str(tmp_path / "m")],
                       tmp_path / "m" / "mujoco" / "summary.json"),
            "discover": (["discover", str(exp), "--max-length", "1", "--intervals", "4", "--workers", "1", "--out",
                          str(tmp_path / "d")], tmp_path / "d" / "summary.json"),
            "describe": (["describe", "--out", str(tmp_path / "x")], tmp_path / "x" / "model.json")}
    for name, (argv, summary) in runs.items():
        capsys.readouterr()
        assert main(argv) == 0, name
        out = capsys.readouterr().out.strip().splitlines()
        assert out[-1] == f"summary: {summary}", (name, out)
        assert summary.is_file(), name
    from tests.helpers.outputs import undocumented

    for name in ("run", "simulate", "discover"):  # docs/outputs.md names every file they wrote
        assert undocumented(runs[name][1].parent, name) == [], name


def test_a_simulate_table_does_not_stop_run(tmp_path, capsys):
    """Issue 34, item 3: ``run`` never reads [simulate]; only the commands that do (and check) validate it."""
    from bistiff.cli import main
    from tests.helpers.files import paper_experiment

    exp = paper_experiment(tmp_path, extra='[simulate]\ncontrols = "constant"\nconstant = [1.0, 1.0]\n'
                                           "switch_times = [0.0, 0.25]\n")  # beyond t_f = 0.2 s
    assert main(["run", str(exp), "--out", str(tmp_path / "r"), "--no-mujoco"]) == 0
    for command in (["check", str(exp)], ["simulate", str(exp), "--out", str(tmp_path / "s")]):
        capsys.readouterr()
        assert main(command) == 2
        assert capsys.readouterr().err.strip() == "bistiff: error: simulate.switch_times[1] = 0.25: must be <= 0.2 s"
    assert not (tmp_path / "s").exists()


def test_a_closed_pipe_stops_quietly(tmp_path):
    """``bistiff experiments list | head -1`` once gave "error" and exit 2: now no word, SIGPIPE's exit code (141).

    The reader is gone before bistiff writes (the read end of its stdout pipe closed at the start), so the
    first write fails every time, as it does when ``head`` has read its line.
    """
    import os

    r, w = os.pipe()
    os.close(r)
    try:
        p = subprocess.run([sys.executable, "-m", "bistiff.cli", "experiments", "list"], stdout=w,
                           stderr=subprocess.PIPE, text=True)
    finally:
        os.close(w)
    assert p.returncode == 141 and p.stderr == "", (p.returncode, p.stderr)


def test_progress_lines_name_the_strategy_step(tmp_path, capsys):
    """Issue 34, item 2: two "Ipopt iteration 1" lines read as a restart; each names its step now."""
    from bistiff.experiments.runner import _IpoptProgress
    from bistiff.ocp.progress import STEP

    said = []
    listen = _IpoptProgress("m", said.append, every=0.0)
    for step in ("scan 1/9", "fixed durations", "free durations, window 1"):
        token = STEP.set(step)
        listen(1, -1.5, 0.1)
        STEP.reset(token)
    listen(1, -1.5, 0.1)
    assert [s.split(": Ipopt")[0] for s in said] == ["m: scan 1/9", "m: fixed durations", "m: free durations, window 1",
                                                      "m"]


def test_the_robustness_headline_says_it_in_words():
    from bistiff.commands import robustness_headline

    row = {"samples": 48, "v_tcp_nominal": 3.1255, "v_tcp_p5": 2.968, "success_rate": 0.75}
    s = {"open_loop": row, "oracle": {"v_tcp_p5": 3.05, "versus": {"open_loop": {
        "ratio_p5": 0.915, "ratio_p50": 0.97, "success_rate": 0.6}}}}
    assert robustness_headline("rob", s, ["open_loop"]) == [
        "rob: 48 samples; the nominal plan reaches 3.1255 m/s",
        "  open loop: 95 % of the samples reach 2.968 m/s or more (p5); 75 % of them reach 95 % of the nominal "
        "speed; against each sample's bound (re-planned on its true plant): p5 91.5 %, median 97.0 %, 60 % of "
        "samples within 5 %",
        "  the bound itself: p5 3.050 m/s (no controller can beat it)"]


def test_run_of_the_vsa_tries_simulation_ones_two_starts(tmp_path, capsys):
    """`bistiff run sim1-vsa` solves from the rollout and from a longer horizon's optimum warm-started down, as
    `bistiff reproduce`'s Simulation 1 does, and keeps the better: both rooms report the same optimum."""
    from bistiff.cli import main
    from bistiff.experiments.config import shipped
    from bistiff.paper.sim1 import solve_actuator

    assert main(["run", "sim1-vsa", "--out", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    starts = s["history"][0]["starts"]
    assert [x["start"] for x in starts] == ["rollout", "down from t_f = 0.3 s"]
    assert sum(x["chosen"] for x in starts) == 1
    assert s["v_tcp"] == max(x["v_tcp"] for x in starts if x["ipopt_status"] == "Solve_Succeeded")
    assert s["v_tcp"] == solve_actuator(shipped("sim1-vsa")).result.v_tcp
