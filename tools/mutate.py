"""`make mutate`: mutation testing of the physics-critical modules with mutmut, in a copy of the tree.

Copies the committed tree (``git archive HEAD``) to ``build/mutate``, adds mutmut's configuration (the
modules and the tests below), runs ``mutmut run`` (resumable: a rerun continues where it stopped) and
writes ``build/mutate/score.json`` and ``score.md``: per module the mutants killed, survived, timed out
and not reached, and the score = killed / (killed + survived + timed out); beside it mutmut's own, which
counts a timeout as detected (a mutant whose tests use more than 2 x ``timeout_multiplier`` x (their
measured CPU time + ``timeout_constant``) of CPU; mutmut measures only the tests' call phase, not their
fixtures, so a timeout is not proof of a failing test).
``--only GLOB`` narrows the modules (e.g. ``--only 'src/bistiff/hybrid/*'``); ``--survivors`` lists each
surviving mutant's diff.

Not part of CI: a full run takes hours on two cores. The measured scores are in docs/testing.md.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "build" / "mutate"
MODULES = [  # the physics-critical modules (issue 18): the model, actuators, hybrid logic, simulators, power
    "src/bistiff/model/*",  # books, parameters and the experiment loader's validation
    "src/bistiff/actuators/*",
    "src/bistiff/hybrid/*",
    "src/bistiff/simulate/*",
    "src/bistiff/analysis/*",
    "src/bistiff/params.py",
    "src/bistiff/experiments/config.py",
]
# not tests/test_sim3.py: its module fixture runs the quick Simulation 3 (~80 s with the friction plans), and
# mutmut's time estimate counts only the tests' call phase, not their fixtures: every mutant it reached timed out
# whether or not the tests would have failed. The friction paths it covered are in test_simulate.py's cases.
TESTS = ["tests/physics", "tests/test_simulate.py", "tests/test_friction_paths.py", "tests/test_config_keys.py",
         "tests/test_config_fuzz.py", "tests/test_config_inprocess.py"]


def set_work(path: Path) -> None:
    """Where the copy lives (several runs, e.g. of different modules, may go on side by side)."""
    global WORK
    WORK = path


def _config(only: list[str]) -> str:
    q = lambda xs: "[" + ", ".join(json.dumps(x) for x in xs) + "]"  # noqa: E731
    return ("\n[tool.mutmut]\n"
            'source_paths = ["src/bistiff"]\n'
            f"only_mutate = {q(only)}\n"
            f"pytest_add_cli_args_test_selection = {q(TESTS)}\n"
            'pytest_add_cli_args = ["-p", "no:xdist", "-p", "no:cacheprovider", "-q", "-x"]\n'
            "timeout_multiplier = 2.0\n"
            "timeout_constant = 20.0\n")  # s of CPU for fixtures (a Sim. 1 solve), which the estimate leaves out


def prepare(only: list[str]) -> None:
    fresh = not (WORK / "pyproject.toml").exists()
    if fresh:
        WORK.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "archive", "HEAD"], cwd=ROOT, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(WORK)], input=archive, check=True)
    py = WORK / "pyproject.toml"
    text = py.read_text().split("\n[tool.mutmut]\n")[0]
    py.write_text(text + _config(only))


def results() -> dict[str, Counter]:
    out = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=WORK, capture_output=True,
                         text=True).stdout
    per: dict[str, Counter] = defaultdict(Counter)
    for line in out.splitlines():
        if ":" not in line:
            continue
        name, status = (s.strip() for s in line.rsplit(":", 1))
        module = re.split(r"\.x(?:_|ǁ)", name, maxsplit=1)[0]
        per[module][status] += 1
    return per


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", action="append", help="glob of modules to mutate (default: all of MODULES)")
    ap.add_argument("--survivors", action="store_true", help="print the diff of each surviving mutant")
    ap.add_argument("--max-children", type=int, default=2)
    ap.add_argument("--work", type=Path, default=WORK, help="the copy to mutate in (default build/mutate)")
    args = ap.parse_args()
    set_work(args.work.resolve())
    if shutil.which("git") is None:
        sys.exit("make mutate needs git (it copies the committed tree)")
    prepare(args.only or MODULES)
    subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(args.max_children)], cwd=WORK)
    per = results()
    rows, total = [], Counter()
    for module, c in sorted(per.items()):
        total.update(c)
        tested = c["killed"] + c["survived"] + c["timeout"]
        rows.append({"module": module, **c, "score": c["killed"] / tested if tested else None,
                     "with_timeouts": (c["killed"] + c["timeout"]) / tested if tested else None})
    tested = total["killed"] + total["survived"] + total["timeout"]
    summary = {"modules": rows, "total": dict(total), "score": total["killed"] / tested if tested else None,
               "with_timeouts": (total["killed"] + total["timeout"]) / tested if tested else None}
    (WORK / "score.json").write_text(json.dumps(summary, indent=2) + "\n")
    lines = ["| module | killed | survived | timeout | no tests | not checked | score | with timeouts |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        s = "–" if r["score"] is None else f"{100 * r['score']:.1f} %"
        k = "–" if r["with_timeouts"] is None else f"{100 * r['with_timeouts']:.1f} %"
        lines.append(f"| {r['module']} | {r.get('killed', 0)} | {r.get('survived', 0)} | {r.get('timeout', 0)} | "
                     f"{r.get('no tests', 0)} | {r.get('not checked', 0)} | {s} | {k} |")
    (WORK / "score.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"total: {dict(total)}; score {summary['score']}")
    if args.survivors:
        out = subprocess.run([sys.executable, "-m", "mutmut", "results"], cwd=WORK, capture_output=True, text=True)
        for line in out.stdout.splitlines():
            if line.strip().endswith("survived"):
                name = line.split(":")[0].strip()
                print(subprocess.run([sys.executable, "-m", "mutmut", "show", name], cwd=WORK, capture_output=True,
                                     text=True).stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
