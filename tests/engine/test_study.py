"""One test suite run against every study command (discover, design, robustness): they share one engine
(``bistiff.engine.study``), so they behave alike on the same situations.

Each runs on a URDF experiment given by a path relative to another working folder (the file's own URDF path
is relative to the file: workers must read the same robot), resumes, re-solves a damaged case file, refuses
bad worker counts alike and refuses another experiment's folder.
"""

import json
import re
import shutil

import pytest

from bistiff.cli import main
from tests.helpers.paths import URDF_EXAMPLES

EXAMPLES = URDF_EXAMPLES

EXPERIMENT = """
name = "urdf-study"

[robot]
urdf = "arm/paper_arm.urdf"
tcp_frame = "tcp"

[actuator]
kind = "bsa"

[problem]
t_f = 0.2
modes = ["SEA-DEC", "DEC-SEA"]

[method]
intervals = [8, 4]

[limits]
clutch_torque = 30.0

[design]
stiffness = [50.0, 200.0]
horizons = [0.2]
pareto_points = 2

[robustness]
samples = 2
one_factor = false
oracle = false
"""

# command -> (extra arguments, the study's folder under --out)
STUDIES = {
    "discover": (["--max-length", "1", "--intervals", "4"], ""),
    "design": ([], "design"),
    "robustness": ([], "robustness"),
}


@pytest.fixture(scope="module")
def layout(tmp_path_factory):
    """exp/urdf-study.toml with its URDF in exp/arm/, and an unrelated working folder elsewhere."""
    root = tmp_path_factory.mktemp("study")
    (root / "exp" / "arm").mkdir(parents=True)
    shutil.copy(EXAMPLES / "paper_arm.urdf", root / "exp" / "arm" / "paper_arm.urdf")
    (root / "exp" / "urdf-study.toml").write_text(EXPERIMENT)
    (root / "elsewhere").mkdir()
    return root


def _results(summary):
    """A summary without what is measured, not computed: wall times and provenance (at any depth)."""
    if isinstance(summary, dict):
        return {k: _results(v) for k, v in summary.items() if "seconds" not in k and k != "provenance"}
    if isinstance(summary, list):
        return [_results(v) for v in summary]
    return summary


def _to_solve(err: str) -> int:
    """How many cases the study's batches said they would solve."""
    return sum(int(n) for n in re.findall(r" on disk, (\d+) to solve", err))


def _run(capsys, command, *args):
    capsys.readouterr()
    code = main([command, "../exp/urdf-study.toml", *STUDIES[command][0], *args])
    return code, capsys.readouterr()


@pytest.mark.parametrize("command", sorted(STUDIES))
def test_every_study_runs_resumes_and_repairs_alike(command, layout, capsys, monkeypatch):
    monkeypatch.chdir(layout / "elsewhere")
    out = layout / "elsewhere" / f"out-{command}"
    folder = out / STUDIES[command][1]
    code, io = _run(capsys, command, "--out", str(out), "--workers", "2")
    assert code == 0, io.err
    summary = json.loads((folder / "summary.json").read_text())
    cases = sorted((folder / "cases").glob("*.json"))
    assert cases and all(json.loads(c.read_text())["status"] for c in cases)
    # a rerun solves nothing and writes the same summary
    code, io = _run(capsys, command, "--out", str(out), "--workers", "1")
    assert code == 0 and _to_solve(io.err) == 0 and " 0 to solve with 1 processes" in io.err, io.err
    # a damaged case file is counted, solved again, and the result is the same
    cases[0].write_text("{ not json")
    code, io = _run(capsys, command, "--out", str(out), "--workers", "1")
    assert code == 0 and f"{command}: 1 case file(s) in {folder / 'cases'} were unreadable" in io.err, io.err
    assert _to_solve(io.err) == 1
    again = json.loads((folder / "summary.json").read_text())
    assert _results(again) == _results(summary)


@pytest.mark.parametrize("command", sorted(STUDIES))
@pytest.mark.parametrize("workers", ["0", "-3", "257"])
def test_every_study_refuses_a_bad_worker_count_alike(command, workers, layout, capsys, monkeypatch):
    monkeypatch.chdir(layout / "elsewhere")
    code, io = _run(capsys, command, "--out", "never", "--workers", workers)
    assert code == 2 and io.err.strip() == f"bistiff: error: --workers = {workers}: must be an integer in 1..256"
    assert not (layout / "elsewhere" / "never").exists()


@pytest.mark.parametrize("command", sorted(STUDIES))
def test_every_study_refuses_another_experiments_folder(command, layout, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(layout / "elsewhere")
    folder = tmp_path / STUDIES[command][1]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / ".bistiff-results").write_text("written by bistiff\n")
    (folder / f"{command}.json").write_text(json.dumps({"name": "other", "fingerprint": "0" * 16}))
    code, io = _run(capsys, command, "--out", str(tmp_path), "--workers", "1")
    assert code == 2 and f"holds the {command} results of another experiment" in io.err, io.err
    assert not (folder / "cases").exists()
