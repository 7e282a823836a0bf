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
