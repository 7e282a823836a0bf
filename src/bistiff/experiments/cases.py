"""Cases solved in parallel, resumably: local worker processes by default, a Dask cluster by address.

A case is plain data (picklable) with ``key()`` (the hash of its inputs: its file's name) and
``failed(message)`` (the row of a case whose worker crashed); a solve function maps it to a plain-data row.
``bistiff discover`` (mode sequences) and ``bistiff design`` (design studies) run their cases here. CasADi's
threaded map is not used for this (not safe with MUMPS). Each row is stored as DIR/<key>.json as soon as it
arrives: a rerun computes only what is missing, and a crashed worker loses only its own case.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

import bistiff.budget as budget
from bistiff.experiments.config import ConfigError
from bistiff.experiments.io import write_json
from bistiff.experiments.workers import pool as workers_pool
from bistiff.experiments.workers import stop as stop_pool

__all__ = ["progress_line", "store", "stored", "run_cases", "check_scheduler", "SCHEDULER_TIMEOUT"]


def progress_line(done: int, total: int, solved_now: int, seconds: float, case: str, command: str = "discover") -> str:
    """One progress line: cases done of the total, elapsed time and the ETA from this run's pace."""
    left = total - done
    eta = f"ETA {seconds / solved_now * left:.0f} s" if solved_now and left else ("done" if not left else "ETA ?")
    return f"{command}: {done}/{total} ({100 * done / max(1, total):.0f} %), {seconds:.0f} s, {eta}: {case}"


def store(cases_dir: Path, row: dict) -> None:
    """Write a case's row as ``cases_dir/<key>.json`` (to a temporary name, then renamed)."""
    path = cases_dir / f"{row['key']}.json"
    tmp = path.with_suffix(".json.tmp")
    write_json(tmp, row)
    tmp.replace(path)


def _within_budget(completed, futures):
    """``completed(futures)`` (concurrent.futures' or Dask's as_completed), ended by the run's budget."""
    left = budget.remaining()
    try:
        yield from completed(futures, timeout=None if left is None else max(left, 0.0))
    except TimeoutError:  # concurrent.futures' and Dask's (both the builtin TimeoutError since 3.11)
        pass
    budget.check("waiting for discovery cases")


def _run_local(specs: list, solve: Callable[[Any], dict], workers: int, on_result: Callable[[dict], None]) -> None:
    pool = workers_pool(workers)
    try:
        futures = {pool.submit(solve, s): s for s in specs}
        for f in _within_budget(as_completed, futures):
            try:
                row = f.result()
            except Exception as exc:  # noqa: BLE001 - a crashed worker loses only its own case
                row = futures[f].failed(f"worker crashed: {type(exc).__name__}: {exc}")
            on_result(row)
    except BaseException:  # Ctrl-C, SIGTERM, the budget or an error: stop now, not after every queued case
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)


SCHEDULER_TIMEOUT = 10.0  # s for a Dask scheduler to answer


def check_scheduler(address: str, timeout: float = SCHEDULER_TIMEOUT) -> None:
    """Raise ConfigError unless a Dask scheduler answers at ``address`` within ``timeout`` seconds.

    A plain connection is not enough: a server that accepts and never speaks Dask's protocol made the client
    wait forever. The scheduler must answer an ``identity`` call as a scheduler.
    """
    import asyncio

    try:
        from distributed.comm import parse_address
        from distributed.core import rpc
    except ImportError:
        raise ConfigError("--scheduler needs the 'distributed' package (pip install bistiff[dask])") from None
    try:
        parse_address(address, strict=True)
        if ":" not in address.split("://")[-1]:
            raise ValueError("missing port")
    except ValueError as exc:
        raise ConfigError(f"--scheduler {address}: not an address such as tcp://HOST:PORT ({exc})") from None

    async def identity():
        r = rpc(address, timeout=timeout)
        try:
            return await asyncio.wait_for(r.identity(), timeout)
        finally:
            await r.close_rpc()

    try:
        info = asyncio.run(asyncio.wait_for(identity(), timeout + 1.0))
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"--scheduler {address}: no Dask scheduler answered within {timeout:g} s "
                          f"({type(exc).__name__}{': ' + str(exc) if str(exc) else ''})") from None
    except Exception as exc:  # noqa: BLE001 - whatever the other end did, it is not a Dask scheduler
        raise ConfigError(f"--scheduler {address}: not a Dask scheduler ({type(exc).__name__})") from None
    if not isinstance(info, dict) or info.get("type") != "Scheduler":
        raise ConfigError(f"--scheduler {address}: answered, but not as a Dask scheduler")


def _run_dask(specs: list, solve: Callable[[Any], dict], scheduler: str, on_result: Callable[[dict], None]) -> None:
    from distributed import Client
    from distributed import as_completed as dask_completed

    with Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT:g}s") as client:
        futures = {client.submit(solve, s, key=f"bistiff-{s.key()}", pure=False): s for s in specs}
        for f in _within_budget(dask_completed, list(futures)):
            try:
                row = f.result()
            except Exception as exc:  # noqa: BLE001
                row = futures[f].failed(f"worker failed: {type(exc).__name__}: {exc}")
            on_result(row)


def run_cases(specs: list, solve: Callable[[Any], dict], on_result: Callable[[dict], None], *, workers: int,
              scheduler: str | None = None) -> None:
    """Solve ``specs`` with ``solve`` in ``workers`` local processes, or on the Dask ``scheduler``.

    ``on_result(row)`` is called in this process as each case ends (in completion order).
    """
    if scheduler:
        _run_dask(specs, solve, scheduler, on_result)
    else:
        _run_local(specs, solve, workers, on_result)


def stored(path: Path, spec: Any, check: Callable[[dict], bool] = lambda row: True) -> dict | None:
    """A case's stored row, or None when absent, unreadable (a crash, a full disk, an edit) or not this case's."""
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(row, dict) or row.get("key") != spec.key() or "status" not in row or not check(row):
        return None
    return row


def claim(folder: Path, fingerprint: str, command: str, marker: str, *, name: str = "") -> None:
    """Claim ``folder`` for one experiment's cases before any work; ConfigError if it is not ours to use.

    ``folder`` is new, empty, or this experiment's folder of this command (a rerun resumes, keyed by
    ``fingerprint``, held in ``folder/<command>.json``); a user's folder, or another experiment's, is refused
    (its results would be overwritten).
    """
    from bistiff.experiments.io import RESULTS_MARKER, OutputRefused, check_replaceable

    try:
        check_replaceable(folder)
    except OutputRefused as exc:
        raise ConfigError(str(exc)) from None
    owner = folder / f"{command}.json"
    if owner.exists():
        try:
            held = json.loads(owner.read_text()).get("fingerprint")
        except (OSError, ValueError, AttributeError):
            held = None
        if held != fingerprint:
            raise ConfigError(f"--out {folder}: holds the {command} results of another experiment; "
                              "choose another --out")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / RESULTS_MARKER).write_text(marker)
    write_json(owner, {"name": name, "fingerprint": fingerprint})
