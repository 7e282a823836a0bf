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
