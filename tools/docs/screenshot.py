"""The docs' pictures from a reproduction: the top of report.html in headless Chromium (docs/report_top.png)
and Simulation 1's launch frame (docs/sim1_launch.png).

    .venv/bin/bistiff reproduce --out runs && .venv/bin/python -m tools.docs.screenshot runs
"""

from __future__ import annotations

import io
import shutil
import sys
from pathlib import Path

from PIL import Image
from tests.helpers.browser import Browser

ROOT = Path(__file__).resolve().parents[2]


def main(runs: Path) -> None:
    html = runs / "report.html"
    if not html.is_file():
        raise SystemExit(f"{html}: missing; run `bistiff reproduce --out {runs}` first")
    with Browser(width=1280, height=1000) as b:
        b.load(html)
        if b.errors():
            raise SystemExit(f"{html}: {b.errors()[0]}")
        shot = Image.open(io.BytesIO(b.screenshot())).convert("RGB")
    shot.save(ROOT / "docs" / "report_top.png", optimize=True)
    launch = runs / "sim1" / "bsa_animation_launch.png"
    if launch.is_file():
        shutil.copyfile(launch, ROOT / "docs" / "sim1_launch.png")
    print(f"wrote {ROOT / 'docs' / 'report_top.png'}" + (" and docs/sim1_launch.png" if launch.is_file() else ""))


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "runs"))
