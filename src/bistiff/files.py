"""Files written whole or not at all (the bottom layer: the simulators' exports, the engine's results).

``atomic(path)`` is the one temporary-name-and-rename of the package: every file bistiff writes that another
process may read while it is written (a case row, a summary, a CSV) goes through it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic"]


@contextmanager
def atomic(path: Path, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary name beside ``path`` that replaces it once the block ends without error.

    A reader sees the old file or the whole new one, never half of it; on an error the temporary file is
    removed. ``suffix`` ends the temporary name (writers that insist on an extension, such as numpy's ``.npz``).
    """
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp{suffix}")
    try:
        yield tmp
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
