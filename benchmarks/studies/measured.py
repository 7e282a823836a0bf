"""The command line every measuring tool shares: compute, stamp with provenance, write one JSON file.

    sys.exit(measured.main(__doc__, "build/limits", "limits.json", lambda: {"rows": rows()}))

Each study module has ``main(argv)``; ``make bench ONLY=NAME`` (``benchmarks.run --only NAME``) calls it with its
defaults.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path


def main(doc: str | None, default_out: str, name: str, compute: Callable[..., dict],
         options: dict[str, int] | None = None, argv: list[str] | None = None) -> int:
    """``--out DIR`` (default ``default_out``): ``compute()`` with its provenance and wall time into DIR/name.

    ``options``: integer flags (name -> default, ``--name N``) passed to ``compute`` as keywords.
    """
    ap = argparse.ArgumentParser(description=(doc or "").splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(default_out))
    for flag, default in (options or {}).items():
        ap.add_argument(f"--{flag}", type=int, default=default)
    args = ap.parse_args(argv)
    from bistiff.engine.provenance import provenance

    t0 = time.perf_counter()
    data = compute(**{flag: getattr(args, flag) for flag in options or {}})
    data["provenance"] = provenance(time.perf_counter() - t0)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / name).write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {args.out / name}")
    return 0
