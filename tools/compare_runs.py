"""Compare every summary.json of two run folders number by number (the reproduced numbers must not move).

    python -m tools.compare_runs BEFORE AFTER [--rtol 1e-9]

Keys that are timings or provenance (wall / solve seconds, iterations of timing, versions, paths) are
skipped; every other number must agree to ``rtol`` (relative, with an absolute floor of rtol), every string,
bool and list length exactly. Prints each difference and exits 1 if there is any.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

SKIP = ("seconds", "provenance", "wall", "controls_csv", "git", "time_s", "elapsed", "path")


def _skip(key: str) -> bool:
    return any(s in key for s in SKIP)


def diff(a, b, where: str, rtol: float, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if _skip(k):
                continue
            if k not in a or k not in b:
                out.append(f"{where}.{k}: only in {'after' if k not in a else 'before'}")
                continue
            diff(a[k], b[k], f"{where}.{k}", rtol, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: {len(a)} -> {len(b)} entries")
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            diff(x, y, f"{where}[{i}]", rtol, out)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if not math.isclose(a, b, rel_tol=rtol, abs_tol=rtol):
            out.append(f"{where}: {a!r} -> {b!r}")
    elif a != b:
        out.append(f"{where}: {a!r} -> {b!r}")


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("before", type=Path)
    p.add_argument("after", type=Path)
    p.add_argument("--rtol", type=float, default=1e-9)
    a = p.parse_args()
    out: list[str] = []
    files = sorted(f.relative_to(a.before) for f in a.before.rglob("summary.json") if "cases" not in f.parts)
    for rel in files:
        if not (a.after / rel).exists():
            out.append(f"{rel}: missing after")
            continue
        diff(json.loads((a.before / rel).read_text()), json.loads((a.after / rel).read_text()), str(rel), a.rtol,
             out)
    print(f"{len(files)} summaries compared at rtol {a.rtol:g}: {len(out)} differences")
    print("\n".join(out[:200]))
    return 1 if out else 0


if __name__ == "__main__":
    sys.exit(main())
