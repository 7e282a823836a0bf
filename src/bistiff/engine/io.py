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

__all__ = ["staged_dir", "write_json", "write_csv", "atomic", "save_figure", "check_replaceable", "OutputRefused",
           "RESULTS_MARKER", "live_staging"]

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
    resolved = final.resolve()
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


@contextmanager
def staged_dir(final: Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``final`` that becomes ``final`` when complete.

    On success it replaces ``final``, on any error or interruption it is removed and ``final`` is left as it
    was.
    """
    final = Path(final)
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
