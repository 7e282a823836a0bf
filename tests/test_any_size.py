"""Robots of any size, end to end through the real CLI: the shipped 1-link and 3-link examples (and their
VSA, SEA and rigid variants) through check, run, simulate (ideal and friction) and discover, at smoke size.
Each optimum is replayed in the simulator and must agree with the optimiser."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from bistiff.cli import main
from tests.helpers.paths import EXAMPLES

EXAMPLES = EXAMPLES
FILES = {1: EXAMPLES / "one_link_bsa.toml", 3: EXAMPLES / "three_link_bsa.toml"}


def variant(n: int, kind: str, tmp_path: Path) -> Path:
    text = FILES[n].read_text()
    if kind != "bsa":
        extra = "stiffness = 80.0\n" if kind == "sea" else ""
        text = re.sub(r"\[actuator\].*?\n\n", f'[actuator]\nkind = "{kind}"\n{extra}\n', text, flags=re.S)
        grid = {1: 12, 3: 40}[n]  # the light 3-link arm reaches 12-15 m/s: coarse grids mislead (12 intervals:
        # optimiser 31.4 m/s, replay 9.7 for the VSA), 40 keep the replay within 1.6e-4 of the optimiser
        text = re.sub(r"modes = .*\n", "", text).replace("intervals = [24, 12]", f"intervals = {grid}").replace(
            "intervals = [12, 6]", f"intervals = {grid}")
        text = re.sub(r"\[simulate.friction\].*", "", text, flags=re.S)
    p = tmp_path / f"{n}_{kind}.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("kind", ["bsa", "vsa", "sea", "rigid"])
def test_run_any_size(n, kind, tmp_path):
    f = variant(n, kind, tmp_path)
    assert main(["check", str(f)]) == 0
    out = tmp_path / "run"
    assert main(["run", str(f), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["ipopt_status"] == "Solve_Succeeded"
    # achieved: 1-link BSA 9e-10; 3-link BSA 2.3e-6 on [24, 12], VSA 1.6e-4 and SEA 6e-5 on 40 intervals
    assert s["replay_v_tcp"] == pytest.approx(s["v_tcp"], rel=2e-3)
    assert s["replay_rel_error"] == pytest.approx(abs(s["replay_v_tcp"] - s["v_tcp"]) / s["v_tcp"])
    assert len(s["parameters"]["chain"]["links"]) == n
    header = (out / "states.csv").read_text().splitlines()[0].split(",")
    assert f"q{n}" in header and f"q{n + 1}" not in header
    assert (out / "fig_sketch.png").exists()
    if kind in ("bsa", "vsa"):
        assert (out / "fig_results.png").exists()


@pytest.mark.parametrize("n", [1, 3])
def test_simulate_friction_any_size(n, tmp_path):
    out = tmp_path / "sim"
    assert main(["simulate", str(FILES[n]), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    header = (out / "states.csv").read_text().splitlines()[0].split(",")
    letters = "ABCDEF"[: 2 * n]
    assert all(f"zeta_{c}" in header for c in letters) and f"zeta_{'ABCDEFG'[2 * n]}" not in header
    # the frictional model keeps at most the ideal speed's neighbourhood, and it does dissipate
    assert 0 < s["v_tcp"] <= s["v_tcp_ideal"] * 1.05 and s["friction_loss"] > 0
    assert (out / "fig_friction.png").exists()


@pytest.mark.parametrize("n,length", [(1, 3), (3, 1)])
def test_discover_any_size(n, length, tmp_path):
    out = tmp_path / "disc"
    assert main(["discover", str(FILES[n]), "--max-length", str(length), "--intervals", "6", "--workers", "1",
                 "--out", str(out)]) == 0
    ranking = (out / "ranking.csv").read_text().splitlines()
    expected = {1: 2 + 2 + 2, 3: 8}[n]  # 1 joint: DEC, SEA, and alternations of length 2 and 3
    assert len(ranking) - 1 == expected
    assert (out / "fig_sequences.png").exists()


def test_examples_run():
    for script in sorted(EXAMPLES.glob("*.py")):
        r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, (script.name, r.stderr[-2000:])
