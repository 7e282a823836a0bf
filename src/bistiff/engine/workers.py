"""Local worker processes that die with their parent and stop with it (discover's cases, reproduce's Sim. 2)."""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import bistiff.budget as budget

__all__ = ["pool", "stop", "run_with_budget"]


def _die_with_parent(parent: int) -> None:
    """Worker initialiser: on Linux, have the kernel kill this worker when its parent dies.

    A ``kill -9`` of ``bistiff discover`` left its workers running. A parent that died before this ran (the
    worker was still starting) is seen by its pid: the worker then exits at once. Elsewhere a no-op.
    """
    import ctypes
    import signal

    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        except OSError:
            pass
        if os.getppid() != parent:  # orphaned already, before the death signal was armed
            os._exit(1)


def pool(workers: int) -> ProcessPoolExecutor:
    """A pool of fresh interpreters (spawn) whose processes die with this one."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_die_with_parent,
                               initargs=(os.getpid(),))


def stop(executor: ProcessPoolExecutor) -> None:
    """End a pool now (Ctrl-C, SIGTERM, a budget or an error): not after every queued task."""
    for proc in list((getattr(executor, "_processes", None) or {}).values()):
        proc.terminate()
    executor.shutdown(wait=False, cancel_futures=True)


def run_with_budget(seconds: float | None, func: Callable[..., Any], *args: Any) -> Any:
    """``func(*args)`` within a wall-clock budget: how a worker inherits what is left of its parent's."""
    with budget.wall_budget(seconds):
        return func(*args)
