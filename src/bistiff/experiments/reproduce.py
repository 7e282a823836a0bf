"""`bistiff reproduce`: the paper's experiments, one command."""

from __future__ import annotations

import json
from pathlib import Path

from bistiff.experiments.describe import describe_paper_model


def reproduce(what: str, out: Path, *, quick: bool = False) -> int:
    out.mkdir(parents=True, exist_ok=True)
    path = out / "model.json"
    path.write_text(json.dumps(describe_paper_model(), indent=2))
    print(f"wrote {path}")
    return 0
