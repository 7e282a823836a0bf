"""Every measured number in docs/ and the README, written from a run's summary files and checked against them.

A measured number stands between markers that say where it comes from; nothing between them is typed:

    <!-- numbers runs/sim3/summary.json sim3.plans [rtol=1e-6] [skip=Ipopt [s]|seconds] -->
    ...the table the generator prints, and the commit it was measured on...
    <!-- /numbers -->

    the BSA reaches <!-- n runs/sim1/summary.json bsa.v_tcp .4f -->3.1255<!-- /n --> m/s

A block's generator is one of ``GENERATORS`` (the tables of ``tools/docs/`` and the sections of the
report); an inline number is a dotted key into a JSON file (list items by index) or ``tests`` / ``time`` of a
JUnit XML file, formatted with a format spec. ``check=no`` marks what a rerun cannot reproduce (wall times).

    python -m tools.docs.numbers update [--runs DIR] [FILE ...]   # rewrite every marker whose source exists
    python -m tools.docs.numbers check  [--runs DIR] [FILE ...]   # exit 1 listing each number that drifted

``--runs DIR`` reads ``runs/...`` sources from DIR instead (the quick runs of the test suite). ``check`` compares
numbers, not text: a block's tables row by row (rows keyed by their table's header and their first cell, a
row the run lacks is not compared; the ``skip`` columns and rows, named by their header or first cell: wall
times, round-off, never); a block without a table and an
inline number number by number; a number agrees when it is within ``rtol`` (relative; default 1e-6) or one
unit of its last printed digit.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

BLOCK = re.compile(r"<!-- numbers (?P<args>.*?) -->\n(?P<body>.*?)<!-- /numbers -->", re.S)
INLINE = re.compile(r"<!-- n (?P<args>[^>]*?) -->(?P<body>.*?)<!-- /n -->")
NUMBER = re.compile(r"(?<![\w.])[-+−]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])")
DOCS = ("README.md", "docs/*.md")


def _report_section(heading: str) -> Callable[[Path], str]:
    """The section of a report.md whose ``## `` heading starts with ``heading`` (up to the next one)."""
    def gen(path: Path) -> str:
        text = path.read_text()
        if f"\n## {heading}" not in text:
            raise LookupError(f"{path}: no section {heading!r}")
        start = text.index(f"\n## {heading}")
        end = text.find("\n## ", start + 1)
        return text[start + 1:None if end < 0 else end].rstrip()
    return gen


def _json_gen(fn: Callable[[dict], str | list[str]]) -> Callable[[Path], str]:
    def gen(path: Path) -> str:
        out = fn(json.loads(path.read_text()))
        return "\n".join(out) if isinstance(out, list) else out
    return gen


def _generators() -> dict[str, Callable[[Path], str]]:
    from benchmarks.studies import identify as identify_study
    from benchmarks.studies import limits as limits_table
    from benchmarks.studies import lqr as lqr_table
    from benchmarks.studies import mpc as mpc_study
    from benchmarks.studies import mujoco_convergence, shooting_hpipm, switch_timing
    from benchmarks.studies import shooting as shooting_study
    from benchmarks.studies import spatial as spatial_study
    from benchmarks.studies import strategy as strategy_evidence
    from benchmarks.studies import sysid as sysid_study

    from tools import mutate
    from tools.docs import bench as bench_tables
    from tools.docs import control as control_tables
    from tools.docs import design as design_tables
    from tools.docs import discovery as discovery_tables
    from tools.docs import sim3 as sim3_tables

    gens: dict[str, Callable[[Path], str]] = {
        "sim3.plans": _json_gen(sim3_tables.plans_table), "sim3.homotopy": _json_gen(sim3_tables.homotopy_table),
        "sim3.plan_sweeps": _json_gen(sim3_tables.plan_sweeps_table),
        "design.tables": _json_gen(design_tables.tables),
        "design.sea_beats": _json_gen(design_tables.sea_beats),
        "design.starts": _json_gen(design_tables.starts), "control.tables": _json_gen(control_tables.tables),
        "control.mpc_bench": _json_gen(control_tables.mpc_bench),
        "bench.ocp": _json_gen(lambda d: bench_tables.ocp_table(d["ocp"])),
        "bench.simulator": _json_gen(lambda d: bench_tables.simulator_table(d["simulator"])),
        "bench.scaling": _json_gen(lambda d: bench_tables.scaling_table(d["scaling"])),
        "bench.jobs": _json_gen(lambda d: bench_tables.jobs_table(d["jobs"])),
        "bench.goals": _json_gen(bench_tables.goals_table),
        "bench.anatomy": _json_gen(lambda d: bench_tables.anatomy_table(d["sqp"])),
        "bench.structured": _json_gen(lambda d: bench_tables.structured_table(d["structured"])),
        "mujoco.timesteps": _json_gen(mujoco_convergence.table),
        "limits.table": _json_gen(limits_table.table), "control.lqr": _json_gen(lqr_table.table),
        "control.lqr_versus": _json_gen(lqr_table.versus_table),
        "identify.table": _json_gen(identify_study.table),
        "shooting.table": _json_gen(shooting_study.table),
        "shooting.rti": _json_gen(shooting_study.rti_table),
        "shooting.hpipm": _json_gen(shooting_hpipm.table),
        "sysid.table": _json_gen(sysid_study.table),
        "identify.replan": _json_gen(identify_study.replan_table),
        "identify.mujoco": _json_gen(identify_study.mujoco_table),
        "identify.replan_sentence": _json_gen(identify_study.replan_sentence),
        "identify.sweep": _json_gen(identify_study.sweep_table),
        "ocp.scan": _json_gen(strategy_evidence.scan_table),
        "mujoco.solref": _json_gen(lambda d: mujoco_convergence.table(d, tc=10.0)),
        "mujoco.no_noslip": _json_gen(lambda d: mujoco_convergence.table(d, noslip=0)),
        "mujoco.wall": _json_gen(mujoco_convergence.wall_table),
        "spatial.accuracy": _json_gen(spatial_study.accuracy_table),
        "spatial.functions": _json_gen(spatial_study.functions_table),
        "spatial.throw": _json_gen(spatial_study.throw_table),
        "spatial.sim1": _json_gen(spatial_study.sim1_table),
        "mpc.versus": _json_gen(mpc_study.versus_table), "mpc.steps": _json_gen(mpc_study.steps_table),
        "switch.curves": _json_gen(switch_timing.table), "switch.known": _json_gen(switch_timing.known_table),
        "switch.sensitivity": _json_gen(switch_timing.sensitivity_table),
        "mutate.scores": _json_gen(mutate.score_table), "mutate.classes": _json_gen(mutate.classes_table),
        **{f"discovery.{k}": _json_gen(fn) for k, fn in discovery_tables.TABLES.items()},
    }
    for key, heading in (("sim1", "Simulation 1"), ("sim1_energy", "Equal energy"), ("sim2", "Simulation 2"),
                         ("sim3", "Simulation 3"),
                         ("design", "Design"), ("assumptions", "Assumptions")):
        gens[f"report.{key}"] = _report_section(heading)
    return gens


GENERATORS = _generators()


@dataclass(frozen=True)
class Marker:
    """One marker of a document: where its numbers come from and how they are compared."""

    source: str  # a path from the project root, e.g. runs/sim1/summary.json
    what: str  # a generator (block) or a key (inline)
    fmt: str = ""
    rtol: float = 1e-6
    skip: tuple[str, ...] = ()
    check: bool = True
    key: int = 2  # the leading cells that name a table row (the others are compared)

    @classmethod
    def parse(cls, args: str, inline: bool) -> Marker:
        opts = dict(re.findall(r"(\w+)=(\"[^\"]*\"|\S+)", args))
        words = re.sub(r"\w+=(\"[^\"]*\"|\S+)", "", args).split()
        if len(words) != (3 if inline else 2) and not (inline and len(words) == 2):
            raise ValueError(f"marker {args!r}: expected SOURCE {'KEY [FORMAT]' if inline else 'GENERATOR'}")
        if not inline and words[1] not in GENERATORS:
            raise ValueError(f"marker {args!r}: no generator {words[1]!r}; known: {', '.join(GENERATORS)}")
        skip = tuple(s for s in opts.get("skip", "").strip('"').split("|") if s)
        return cls(words[0], words[1], words[2] if len(words) > 2 else "", float(opts.get("rtol", 1e-6)), skip,
                   opts.get("check", "yes") != "no", int(opts.get("key", 2)))

    def path(self, runs: Path | None) -> Path:
        if runs is not None and self.source.startswith("runs/"):
            return runs / self.source.removeprefix("runs/")
        return ROOT / self.source


def _lookup(path: Path, key: str) -> object:
    if path.suffix == ".xml":
        root = ET.parse(path).getroot()
        suite = root if root.tag == "testsuite" else root.find("testsuite")
        assert suite is not None, f"{path}: no testsuite"
        return float(suite.get(key, "nan"))
    value: object = json.loads(path.read_text())
    for part in key.split("."):
        value = value[int(part)] if isinstance(value, list) else value[part]  # type: ignore[index]
    return value


def _commit(path: Path, group: str | None = None) -> str:
    """The commit a summary (its provenance) or a report (its first line) was measured at.

    ``group``: a bench.json group (``bench.ocp`` -> ``ocp``), whose own provenance a partial ``make bench``
    run keeps (``provenance_of``).
    """
    if path.suffix == ".md":
        mo = re.search(r"at git `([0-9a-f]+(?:\+dirty)?|unknown)`", path.read_text())
        return (mo[1][:7] + ("+dirty" if mo[1].endswith("+dirty") else "")) if mo else "unknown"
    try:
        data = json.loads(path.read_text())
        own = (data.get("provenance_of") or {}).get(group) if group else None
        rev = (own or data.get("provenance") or {}).get("git_revision") or "unknown"
    except (ValueError, AttributeError):
        rev = "unknown"
    return rev[:7] + ("+dirty" if rev.endswith("+dirty") else "")  # measured on uncommitted changes: say so


def render_inline(m: Marker, runs: Path | None) -> str:
    path = m.path(runs)
    if m.what == "commit":
        return _commit(path)
    value = _lookup(path, m.what)
    return format(value, m.fmt) if m.fmt else str(value)


def render_block(m: Marker, runs: Path | None) -> str:
    path = m.path(runs)
    body = GENERATORS[m.what](path)
    own = path.parent / m.what.removeprefix("report.") / "summary.json"  # a report section's own simulation
    group = m.what.removeprefix("bench.") if m.what.startswith("bench.") else m.what.rsplit(".", 1)[-1]
    # a block's own provenance (``provenance_of``) where its file has one
    group = {"goals": "jobs", "anatomy": "sqp"}.get(group, group)
    commit = _commit(own if m.what.startswith("report.") and own.is_file() else path, group)
    return f"{body}\n\n<sub>Written by `tools/docs/numbers.py` from `{m.source}` (measured at git {commit}).</sub>\n"


def update(text: str, runs: Path | None) -> str:
    def block(mo: re.Match) -> str:
        m = Marker.parse(mo["args"], inline=False)
        if not m.path(runs).exists():
            return mo[0]
        try:
            body = render_block(m, runs)
        except LookupError:
            return mo[0]
        return f"<!-- numbers {mo['args']} -->\n{body}<!-- /numbers -->"

    def inline(mo: re.Match) -> str:
        m = Marker.parse(mo["args"], inline=True)
        try:
            return f"<!-- n {mo['args']} -->{render_inline(m, runs)}<!-- /n -->" if m.path(runs).exists() else mo[0]
        except LookupError:
            return mo[0]

    return INLINE.sub(inline, BLOCK.sub(block, text))


def _numbers(text: str) -> list[str]:
    return NUMBER.findall(re.sub(r"<sub>.*?</sub>", "", text))


def _close(doc: str, new: str, rtol: float) -> bool:
    a, b = float(doc.replace("−", "-")), float(new.replace("−", "-"))
    mantissa, _, exponent = doc.lower().partition("e")
    digits = len(mantissa.split(".")[1]) if "." in mantissa else 0
    ulp = 10.0 ** (int(exponent or 0) - digits)  # one unit of the last printed digit
    return abs(a - b) <= max(rtol * abs(b), ulp * 1.000001)


def _tables(text: str, key: int = 2) -> dict[tuple[str, str], dict[str, str]]:
    """Per table row, keyed by (the table's header, the row's first ``key`` cells): its cells by column.

    A key that repeats in a table gets its occurrence appended (``#2``, ...).
    """
    out: dict[tuple[str, str], dict[str, str]] = {}
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("|") and i + 1 < len(lines) and re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", lines[i + 1]):
            head = [c.strip() for c in line.strip("|").split("|")]
            for row in lines[i + 2:]:
                if not row.startswith("|"):
                    break
                cells = [c.strip() for c in row.strip("|").split("|")]
                name, k = " | ".join(cells[:key]), 1
                while (line, name if k == 1 else f"{name} #{k}") in out:
                    k += 1
                out[(line, name if k == 1 else f"{name} #{k}")] = dict(zip(head, cells, strict=False))
    return out


def _numeric_header(line: str) -> bool:
    """A header whose columns are values (each after the first starts with a number): a transposed table."""
    cells = [c.strip() for c in line.strip("|").split("|")][1:]
    return bool(cells) and all(re.match(r"[-+]?\d", c) for c in cells)


def compare(doc: str, new: str, m: Marker) -> tuple[int, list[str]]:
    """(how many numbers were compared, what drifted) between a block or an inline number and the run's."""
    drift: list[str] = []
    count = 0

    def pair(where: str, a: str, b: str) -> None:
        nonlocal count
        pa, pb = re.split(r"\s+[/·]\s+", a), re.split(r"\s+[/·]\s+", b)
        if len(pa) > 1 and len(pa) == len(pb):  # a cell of several values: part by part, "–" not reproduced
            for x, y in zip(pa, pb, strict=True):
                if y.strip() != "–":
                    pair(where, x, y)
            return
        na, nb = _numbers(a), _numbers(b)
        if len(na) != len(nb):
            drift.append(f"{where}: {a!r} has {len(na)} numbers, the run gives {b!r}")
            return
        for x, y in zip(na, nb, strict=True):
            count += 1
            if not _close(x, y, m.rtol):
                drift.append(f"{where}: {x} in the docs, {y} from the run")

    td, tn = _tables(doc, m.key), _tables(new, m.key)
    tabled = bool(td)
    heads_d, heads_n = list(dict.fromkeys(h for h, _ in td)), list(dict.fromkeys(h for h, _ in tn))
    lone_d, lone_n = ([h for h in a if h not in b and _numeric_header(h)] for a, b in ((heads_d, heads_n),
                                                                                        (heads_n, heads_d)))
    if len(lone_d) == 1 and len(lone_n) == 1:  # a table whose header holds numbers (the homotopy's eps): the
        hd, hn = lone_d[0], lone_n[0]  # header is a row of numbers too; rows by their first cell, cells in order
        pair("header", hd, hn)
        rows_n = {r.split(" | ")[0]: list(cells.values()) for (h, r), cells in tn.items() if h == hn}
        for (h, r), cells in list(td.items()):
            if h == hd:
                del td[(h, r)]
                first = r.split(" | ")[0]
                if first in rows_n and first not in m.skip:
                    pair(first, " | ".join(list(cells.values())[1:]), " | ".join(rows_n[first][1:]))
    for header in {h for h, _ in td} & {h for h, _ in tn}:  # a table the run has, none of whose rows it has
        if not any((h, r) in tn for h, r in td if h == header):
            drift.append(f"{header[:60]}...: no row of the docs' table is in the run's (its key columns moved)")
    for key, cells in td.items():
        if key not in tn or key[1].split(" | ")[0] in m.skip:
            continue
        for col, value in cells.items():
            if col not in m.skip and col in tn[key]:
                pair(f"{key[1]} / {col}", value, tn[key][col])
    if not tabled:
        pair(m.what, doc, new)
    return count, drift


def check(text: str, runs: Path | None, name: str) -> tuple[int, list[str]]:
    count, drift = 0, list[str]()
    for mo in BLOCK.finditer(text):
        m = Marker.parse(mo["args"], inline=False)
        if m.check and m.path(runs).exists():
            try:
                fresh = render_block(m, runs)
            except LookupError:  # the run has not got what the block shows (a quick run of one simulation)
                continue
            c, d = compare(mo["body"], fresh, m)
            count, drift = count + c, drift + [f"{name}: {m.what}: {x}" for x in d]
    for mo in INLINE.finditer(BLOCK.sub("", text)):
        m = Marker.parse(mo["args"], inline=True)
        if m.check and m.what != "commit" and m.path(runs).exists():
            try:
                fresh = render_inline(m, runs)
            except LookupError:  # a key the run lacks (the quick runs plan for 30 Nm only)
                continue
            c, d = compare(mo["body"], fresh, m)
            count, drift = count + c, drift + [f"{name}: {m.what}: {x}" for x in d]
    return count, drift


def documents(files: list[str]) -> list[Path]:
    if files:
        return [Path(f).resolve() for f in files]
    return sorted({p for pattern in DOCS for p in ROOT.glob(pattern)})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=("update", "check"))
    ap.add_argument("files", nargs="*")
    ap.add_argument("--runs", type=Path, default=None, help="read runs/... sources from this folder")
    args = ap.parse_intermixed_args(argv)
    total, drift = 0, list[str]()
    for path in documents(args.files):
        text = path.read_text()
        if args.command == "update":
            new = update(text, args.runs)
            if new != text:
                path.write_text(new)
                print(f"updated {path.relative_to(ROOT)}")
        else:
            c, d = check(text, args.runs, str(path.relative_to(ROOT)))
            total, drift = total + c, drift + d
    if args.command == "check":
        print("\n".join(drift) if drift else f"{total} numbers agree with their runs")
        return 1 if drift else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
