"""Writing results safely: everything goes to a temporary folder that is renamed into place when complete."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from bistiff.files import atomic

__all__ = ["output_lock", "held_locks", "staged_dir", "write_json", "write_csv", "atomic", "save_figure",
           "check_replaceable", "OutputRefused", "RESULTS_MARKER", "live_staging"]

_LIVE: set[Path] = set()  # the temporary folders of staged_dir calls still running


def live_staging() -> frozenset[Path]:
    """The temporary results folders being written now (the CLI's watchdog removes them on a hard stop)."""
    return frozenset(_LIVE)

RESULTS_MARKER = ".bistiff-results"  # in every folder bistiff writes: only such folders are ever replaced


class OutputRefused(ValueError):
    """An output folder that bistiff will not write to or replace (bad input: exit code 2)."""


def _written_by_bistiff(folder: Path) -> bool:
    if (folder / RESULTS_MARKER).exists():
        return True
    try:  # results of versions before the marker: a summary.json with bistiff's provenance
        return "bistiff" in json.loads((folder / "summary.json").read_text()).get("provenance", {})
    except (OSError, ValueError, AttributeError):
        return False


def check_replaceable(final: Path) -> None:
    """Raise OutputRefused unless ``final`` may become a results folder.

    Absent, empty, or written by bistiff; never the working folder, one of its parents, or a file.
    """
    final = Path(final)
    try:
        resolved = final.resolve(strict=False)
    except (RuntimeError, OSError) as exc:  # a symlink loop (RuntimeError in Python 3.11), a name too long
        raise OutputRefused(f"--out {final}: cannot be resolved ({getattr(exc, 'strerror', None) or exc}); "
                            "name another folder") from None
    if final.is_symlink() and not final.exists():
        raise OutputRefused(f"--out {final}: is a symbolic link to nothing (or a loop of links); name a real folder")
    if resolved == Path.cwd().resolve() or resolved in Path.cwd().resolve().parents:
        raise OutputRefused(f"--out {final}: is the working folder or one of its parents; name a new folder")
    if final.exists() and not final.is_dir():
        raise OutputRefused(f"--out {final}: exists and is not a folder")
    ancestor = resolved.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputRefused(f"--out {final}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputRefused(f"--out {final}: {ancestor} is not writable")
    if final.is_dir() and any(final.iterdir()) and not _written_by_bistiff(final):
        raise OutputRefused(f"--out {final}: holds files that bistiff did not write; they are never replaced "
                            "(choose another --out)")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _clean(o):
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, np.ndarray):
        return _clean(o.tolist())
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, float) and not np.isfinite(o):
        return None
    return o


def write_json(path: Path, data: object) -> None:
    """Write JSON atomically (NaN and infinities as null, numpy values as plain numbers)."""
    text = json.dumps(_clean(data), indent=2, allow_nan=False) + "\n"
    with atomic(path) as tmp:
        tmp.write_text(text)


def write_csv(path: Path, rows: list[dict], names: list[str] | None = None) -> None:
    """Write dict rows as CSV atomically; the columns are ``names`` or every key in order of appearance."""
    import csv

    if names is None:
        names = []
        for r in rows:
            names += [k for k in r if k not in names]
    with atomic(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=names)
        w.writeheader()
        w.writerows(rows)


def save_figure(fig: Figure, stem: Path) -> list[Path]:
    """Write a Figure as STEM.png and STEM.pdf."""
    paths = []
    for ext in ("png", "pdf"):
        p = Path(f"{stem}.{ext}")
        fig.savefig(p, dpi=150)
        paths.append(p)
    return paths


_HELD: dict[Path, list[int]] = {}  # lock file -> [fd, depth] of the output locks this process holds


def held_locks() -> frozenset[Path]:
    """The lock files of the output folders this process holds (the watchdog removes them on a hard stop)."""
    return frozenset(_HELD)


def _lock_path(final: Path) -> Path:
    return final.parent / f".{final.name}.bistiff-lock"


@contextmanager
def output_lock(final: Path, *, replaceable: bool = True) -> Iterator[None]:
    """Hold ``final`` for this run from the check to the rename; OutputRefused if another run holds it.

    An advisory lock (``flock``) on ``.NAME.bistiff-lock`` beside the folder, with the holder's pid in it: a
    second ``bistiff`` command writing the same folder is refused at once, naming that process; the kernel
    drops the lock when its process ends, however it ends. Re-entrant within a process (a run that stages
    the folder it holds); the workers of one study write its cases and take no lock. ``replaceable``: check
    first that the folder may be replaced (``check_replaceable``; not for a folder of several results,
    ``reproduce``'s, whose parts are checked one by one).
    """
    final = Path(final)
    if replaceable:
        check_replaceable(final)
    lock = _lock_path(final.resolve())
    if lock in _HELD:
        _HELD[lock][1] += 1
        try:
            yield
        finally:
            _HELD[lock][1] -= 1
        return
    lock.parent.mkdir(parents=True, exist_ok=True)
    fd = _acquire(lock, final)
    _HELD[lock] = [fd, 1]
    try:
        yield
    finally:
        del _HELD[lock]
        lock.unlink(missing_ok=True)
        os.close(fd)


def _acquire(lock: Path, final: Path) -> int:
    import fcntl

    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 32).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise OutputRefused(f"--out {final}: another bistiff run (pid {holder}) is writing it; wait for it to "
                                "end or choose another --out") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino  # not a file its last holder removed meanwhile
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            return fd
        os.close(fd)


@contextmanager
def staged_dir(final: Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``final`` that becomes ``final`` when complete.

    On success it replaces ``final``, on any error or interruption it is removed and ``final`` is left as it
    was.
    """
    final = Path(final)
    with output_lock(final):
        yield from _staged(final)


def _staged(final: Path) -> Iterator[Path]:
    check_replaceable(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.partial-", dir=final.parent))
    tmp.chmod(0o777 & ~_umask())  # mkdtemp makes it 0700; results are for people to read
    _LIVE.add(tmp)
    try:
        (tmp / RESULTS_MARKER).write_text("written by bistiff; this folder may be replaced by a rerun\n")
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        _LIVE.discard(tmp)
    old = None
    if final.exists():
        old = final.with_name(f".{final.name}.old-{tmp.name[-8:]}")
        final.rename(old)
    tmp.rename(final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
