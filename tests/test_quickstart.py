"""The README's quick start, played as written in a fresh shell from a fresh clone (issue 34).

The clone is the repository's files as a checkout has them (tracked, plus new files not yet ignored, so that
the test also sees an edit before its commit); the shell starts with an empty environment but for HOME, a
PATH without any virtual environment, and the locale. ``make`` there builds the clone's own ``.venv`` from
the lock (pip's cache in HOME makes it a minute rather than two).
"""

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.helpers.paths import ROOT


def quick_start(readme: str) -> list[str]:
    """The commands of the README's quick start: its first ``sh`` block, comments stripped."""
    section = readme.split("## Quick start", 1)[1]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    return [line.split("#", 1)[0].strip() for line in block.splitlines() if line.split("#", 1)[0].strip()]


def fresh_clone(dest: Path) -> Path:
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        src = ROOT / name
        if src.is_file():  # a file deleted in the working tree is not in a checkout either
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def fresh_path() -> str:
    """The PATH of a new shell: this one's, less every virtual environment's bin folder."""
    venvs = {str(Path(p).resolve()) for p in (os.environ.get("VIRTUAL_ENV"), ROOT / ".venv") if p}
    keep = [d for d in os.environ.get("PATH", "/usr/bin:/bin").split(os.pathsep)
            if d and not any(str(Path(d).resolve()).startswith(v) for v in venvs)]
    return os.pathsep.join(keep)


def test_the_quick_start_is_three_lines_that_need_no_activated_environment():
    lines = quick_start((ROOT / "README.md").read_text())
    assert lines[0] == "make"
    assert lines[1] == "source .venv/bin/activate"
    assert lines[2].startswith("bistiff run sim1 --out ")


@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="needs the git checkout to make a clone of")
def test_the_quick_start_works_as_typed_in_a_fresh_shell(tmp_path):
    clone = fresh_clone(tmp_path / "bistiff")
    lines = quick_start((clone / "README.md").read_text())
    env = {"HOME": os.environ.get("HOME", str(tmp_path)), "PATH": fresh_path(), "LANG": "C.UTF-8"}
    assert shutil.which("bistiff", path=env["PATH"]) is None  # nothing from an activated environment
    script = "set -euo pipefail\n" + "\n".join(lines) + "\n"
    r = subprocess.run(["bash", "--noprofile", "--norc", "-c", script], cwd=clone, env=env, capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    out = Path(clone, lines[2].split("--out ", 1)[1].split()[0])
    summary = json.loads((out / "summary.json").read_text())
    stdout = r.stdout.splitlines()
    headline = f"sim1: v_TCP(t_f) = {summary['v_tcp']:.4f} m/s (optimiser), {summary['replay_v_tcp']:.4f} replayed"
    assert headline in stdout
    assert abs(summary["v_tcp"] - 3.1255234) < 1e-6  # the paper's Simulation 1, as the README says
    assert stdout[-1] == f"summary: {out.relative_to(clone)}/summary.json"
    assert any(line.startswith("MuJoCo: v_TCP(t_f) = ") for line in stdout)
    for name in ("fig_results.png", "fig_power.png", "fig_sketch.png", "fig_results.pdf", "animation.gif",
                 "states.csv", "controls.csv"):
        assert (out / name).is_file(), name
    readme = (clone / "README.md").read_text()
    assert f"`{headline}`" in readme  # the line the README promises is the one printed
