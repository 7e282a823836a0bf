"""Provenance records written beside every result: code revision, library versions, date, wall time."""

from __future__ import annotations

import datetime as _dt
import platform
import subprocess
from pathlib import Path

import casadi
import numpy
import scipy

from bistiff.version import __version__

__all__ = ["provenance", "ipopt_version"]


def ipopt_version() -> str:
    """The Ipopt version bundled with CasADi's wheel (from its pkg-config file)."""
    pc = Path(casadi.__file__).parent / "pkgconfig" / "ipopt.pc"
    try:
        for line in pc.read_text().splitlines():
            if line.lower().startswith("version:"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def git_revision() -> str:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        rev = out.stdout.strip()
        if out.returncode != 0 or not rev:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance(wall_seconds: float | None = None) -> dict:
    """Versions, git revision, machine and date of a run, for summary.json."""
    return {
        "bistiff": __version__,
        "git_revision": git_revision(),
        "casadi": casadi.__version__,
        "ipopt": ipopt_version(),
        "linear_solver": "mumps",
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "wall_seconds": wall_seconds,
    }
