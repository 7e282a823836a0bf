"""Files written whole or not at all (the bottom layer: the simulators' exports, the engine's results).

``atomic(path)`` is the one temporary-name-and-rename of the package: every file bistiff writes that another
process may read while it is written (a case row, a summary, a CSV) goes through it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic", "read_limited", "regular_file", "not_a_folder"]


def regular_file(path: Path, what: str) -> Path:
    """``path`` if it names a regular file, else ``FileNotFoundError`` / ``ValueError`` saying what it is.

    A folder, a device such as /dev/zero, a FIFO or a socket is refused before anything is read (reading a
    device with no end grew without bound). ``what`` names the input in the message (``simulate.controls``).
    """
    path = Path(path)
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise FileNotFoundError(f"{what}: {path}: no such file") from None
    except (OSError, RuntimeError) as exc:  # a symlink loop, a name too long, no permission
        raise ValueError(f"{what}: {path}: cannot read ({getattr(exc, 'strerror', None) or exc})") from None
    import stat

    if stat.S_ISDIR(mode):
        raise ValueError(f"{what}: {path}: is a folder, not a file")
    if not stat.S_ISREG(mode):
        raise ValueError(f"{what}: {path}: is not a regular file (a device, a pipe or a socket)")
    return path


def not_a_folder(path: Path) -> str | None:
    """Why ``path`` is not a folder to read (no such folder, or a file), or None if it is one."""
    path = Path(path)
    if path.is_dir():
        return None
    return f"{path}: is a file, not a folder" if path.exists() else f"{path}: no such folder"


def read_limited(path: Path, what: str, limit: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them, else ``ValueError`` naming the size."""
    path = regular_file(path, what)
    with path.open("rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"{what}: {path}: larger than {limit / 1e6:g} MB, the most bistiff reads of such a file")
    return data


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
