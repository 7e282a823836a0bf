"""docs/outputs.md against the folders the commands write: every file a command writes is named there."""

import re
from pathlib import Path

from tests.helpers.paths import ROOT


def documented(command: str) -> set[str]:
    """The file and folder names docs/outputs.md gives in the section of ``bistiff COMMAND`` (``a.png/.pdf``
    counts as both; a section that starts "As `run`" has run's too)."""
    text = (ROOT / "docs" / "outputs.md").read_text()
    section = re.search(rf"^## `bistiff {command}`.*?$(.*?)(?=^## |\Z)", text, re.S | re.M).group(1)
    names = set()
    for token in re.findall(r"`([^`]+)`", section):
        stem, _, rest = token.partition("/.")
        names.add(stem)
        if rest:  # fig.png/.pdf
            names.add(f"{Path(stem).with_suffix('')}.{rest}")
    if section.strip().startswith("As `run`"):
        names |= documented("run")
    return names


def undocumented(folder: Path, command: str) -> list[str]:
    """What ``folder`` holds that the command's section does not name (folders as ``name/``)."""
    names = documented(command)
    return sorted(p.name + ("/" if p.is_dir() else "") for p in Path(folder).iterdir()
                  if (p.name + ("/" if p.is_dir() else "")) not in names and p.name not in names
                  and not p.name.startswith("."))
