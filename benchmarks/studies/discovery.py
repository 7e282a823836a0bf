"""docs/discovery.md's studies, run and collected (no number of that page is typed).

    .venv/bin/python -m benchmarks.studies.discovery --out build/discovery     # about half an hour on two cores

Runs, through the command line, Simulation 1's robot and objective (the shipped ``sim1``) at t_f = 0.2, 0.4
and 0.6 s: ``discover --max-length 3 --intervals 12 --contact-implicit`` on ideal clutches; the same without
the contact-implicit step under ``[limits] clutch_torque = 30``; at 0.2 s the enumeration again on 40
intervals per stage (does the ranking depend on the grid?); and ``run`` of the four-stage sequence the
contact-implicit step finds, 12 intervals per stage (does the multi-start alone find it?). Each study keeps
its folder (a rerun resumes the enumerations from their cases) and ``discovery.json`` collects the summaries
with the provenance, for ``tools/docs/numbers.py`` (``discovery.*`` tables, ``tools/docs/discovery.py``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

HORIZONS = (0.2, 0.4, 0.6)
FOUR_STAGES = ("DEC-DEC", "SEA-DEC", "SEA-SEA", "DEC-SEA")


def ms(t: float) -> str:
    """A horizon in milliseconds, for names without a dot (docs_numbers' keys are dotted paths)."""
    return f"{round(1000 * t)}"


def studies() -> dict[str, tuple[str, str, str, list[str]]]:
    """Per study (``ideal-200``: ideal clutches, t_f = 0.2 s): the command, the [problem] lines and the tables
    that replace sim1's, the options."""
    out: dict[str, tuple[str, str, str, list[str]]] = {}
    modes = ", ".join(f'"{m}"' for m in FOUR_STAGES)
    for t in HORIZONS:
        out[f"ideal-{ms(t)}"] = ("discover", f"t_f = {t}", "", ["--max-length", "3", "--intervals", "12",
                                                               "--contact-implicit"])
        out[f"30nm-{ms(t)}"] = ("discover", f"t_f = {t}", "[limits]\nclutch_torque = 30.0",
                              ["--max-length", "3", "--intervals", "12"])
        out[f"four-stages-{ms(t)}"] = ("run", f"t_f = {t}\nmodes = [{modes}]", "[method]\nintervals = 12",
                                     ["--no-mujoco"])
    out["grid40-200"] = ("discover", "t_f = 0.2", "", ["--max-length", "3", "--intervals", "40"])
    return out


def experiment(problem: str, tables: str) -> str:
    """The shipped sim1 with its [problem] keys in ``problem`` and its tables in ``tables`` replaced."""
    import tomllib

    from bistiff.experiments.config import shipped_files

    replaced = {ln.split("=")[0].strip() for ln in problem.splitlines()}
    own = set(tomllib.loads(tables)) if tables else set()
    lines, section = [], ""
    for line in shipped_files()["sim1"].read_text().splitlines():
        if line.startswith("["):
            section = line.strip()[1:-1]
        if section in own or (section == "problem" and line.split("=")[0].strip() in replaced):
            continue
        lines.append(line)
        if line.strip() == "[problem]":
            lines += problem.splitlines()
    return "\n".join(lines) + "\n" + (f"\n{tables}\n" if tables else "")


def run(out: Path, only: list[str] | None = None) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    collected = {}
    for name, (command, problem, tables, options) in studies().items():
        if only and name not in only:
            continue
        exp = out / f"{name}.toml"
        exp.write_text(experiment(problem, tables))
        folder = out / name
        t0 = time.perf_counter()
        print(f"{name}: bistiff {command} ...", file=sys.stderr, flush=True)
        argv = [sys.executable, "-m", "bistiff.cli", command, str(exp), "--out", str(folder), *options]
        if command == "run":
            argv.append("--force")
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
        s = json.loads((folder / "summary.json").read_text())
        s.pop("experiment", None)
        collected[name] = {"command": command, "options": options, "wall_seconds": time.perf_counter() - t0,
                           "summary": s}
    return collected


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("build/discovery"))
    ap.add_argument("--only", nargs="*", default=None, help="run only these studies (by name)")
    args = ap.parse_args(argv)
    from bistiff.engine.provenance import provenance

    t0 = time.perf_counter()
    path = args.out / "discovery.json"
    data = json.loads(path.read_text()) if args.only and path.is_file() else {"studies": {}}
    data["studies"].update(run(args.out, args.only))
    data["provenance"] = provenance(time.perf_counter() - t0)
    path.write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
