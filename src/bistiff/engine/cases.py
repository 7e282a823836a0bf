"""Cases solved in parallel: local worker processes by default, a Dask cluster by address.

A case is plain data (a frozen dataclass, picklable) deriving from ``Case``: its ``inputs()`` hash to its
``key()`` (``key_of``, the one key function: its file's name), its ``label()`` names it in its row, and
``failed(message)`` is the row of a case whose worker crashed. A solve function maps a case to a plain-data
row; ``guarded`` turns any exception of it into the row's status (flagged ``error``, so a rerun solves it
again). Per worker process, what a case derives from its inputs (a parsed experiment, a plan) is kept in
``worker_cache`` (cleared by ``bistiff.clear_caches``). ``bistiff.engine.study`` runs studies of cases
resumably; CasADi's threaded map is not used for this (not safe with MUMPS).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Callable
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

import bistiff.budget as budget
from bistiff.engine.io import write_json
from bistiff.engine.workers import pool as workers_pool
from bistiff.engine.workers import stop as stop_pool
from bistiff.errors import ConfigError

__all__ = ["Case", "key_of", "guarded", "worker_cache", "clear_worker_cache", "progress_line", "store", "stored",
           "run_cases", "check_scheduler", "SCHEDULER_TIMEOUT"]


def key_of(data: Any, length: int = 20) -> str:
    """The hash of plain data (sorted JSON): a case's key, an experiment's fingerprint, a cache's key."""
    blob = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:length]


class Case:
    """The base of a study's cases (frozen dataclasses of plain data): key, label and the failed row.

    ``inputs()`` is what the key hashes (by default every field); ``label()`` the fields that name the case
    in its row (they are checked when a stored row is read back).
    """

    def inputs(self) -> dict:
        """What makes this case this case (plain data); its key hashes it."""
        return dataclasses.asdict(self)  # type: ignore[call-overload]

    def label(self) -> dict:
        """The fields that name this case in its row (plain data)."""
        return {}

    def key(self) -> str:
        """The hash of the inputs: the case file's name."""
        return key_of(self.inputs())

    def failed(self, message: str) -> dict:
        """The row of a case whose worker failed (flagged ``error``: a rerun solves it again)."""
        return {"key": self.key(), **self.label(), "status": message, "success": False, "error": True}


def guarded(case: Case, body: Callable[[dict[str, Any]], None], **start: Any) -> dict:
    """The row of ``case``, filled by ``body(row)``; timed, and never raising.

    ``body`` sets the row's ``status`` and ``success`` (``"done"`` / True when it sets neither); an
    exception becomes the status ``error: ...`` with ``error`` set (a crash is solved again on a rerun, a
    solver's failure is a result and kept).
    """
    row: dict[str, Any] = {"key": case.key(), **case.label(), **start}
    t0 = time.perf_counter()
    try:
        body(row)
        row.setdefault("status", "done")
        row.setdefault("success", True)
    except Exception as exc:  # noqa: BLE001 - a worker reports any failure as the case's status
        row.update({"status": f"error: {type(exc).__name__}: {exc}", "success": False, "error": True})
    row["wall_seconds"] = time.perf_counter() - t0
    return row


_WORKER_CACHE: dict[tuple[str, str], Any] = {}  # per process: (what, key of its inputs) -> value


def worker_cache(what: str, data: Any, build: Callable[[], Any]) -> Any:
    """``build()``, once per process for ``what`` of these inputs (a parsed experiment, a solved plan)."""
    k = (what, key_of(data, 64))
    if k not in _WORKER_CACHE:
        _WORKER_CACHE[k] = build()
    return _WORKER_CACHE[k]


def clear_worker_cache() -> None:
    """Forget what the worker cache holds (``bistiff.clear_caches``)."""
    _WORKER_CACHE.clear()


def progress_line(done: int, total: int, solved_now: int, seconds: float, case: str, command: str = "discover") -> str:
    """One progress line: cases done of the total, elapsed time and the ETA from this run's pace."""
    left = total - done
    eta = f"ETA {seconds / solved_now * left:.0f} s" if solved_now and left else ("done" if not left else "ETA ?")
    return f"{command}: {done}/{total} ({100 * done / max(1, total):.0f} %), {seconds:.0f} s, {eta}: {case}"


def store(cases_dir: Path, row: dict) -> None:
    """Write a case's row as ``cases_dir/<key>.json`` (atomically)."""
    write_json(cases_dir / f"{row['key']}.json", row)


def _within_budget(completed, futures):
    """``completed(futures)`` (concurrent.futures' or Dask's as_completed), ended by the run's budget."""
    left = budget.remaining()
    try:
        yield from completed(futures, timeout=None if left is None else max(left, 0.0))
    except TimeoutError:  # concurrent.futures' and Dask's (both the builtin TimeoutError since 3.11)
        pass
    budget.check("waiting for a study's cases")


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


def stored(path: Path, case: Case) -> dict | None:
    """A case's stored row, or None when absent, unreadable (a crash, a full disk, an edit) or not this case's.

    Its key and its label's fields must be the case's (a file renamed to another case's key is not its row).
    """
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    label = json.loads(json.dumps(case.label(), default=str))  # as JSON stores it (tuples as lists)
    if (not isinstance(row, dict) or row.get("key") != case.key() or "status" not in row
            or any(row.get(k) != v for k, v in label.items())):
        return None
    return row


def claim(folder: Path, fingerprint: str, command: str, marker: str, *, name: str = "") -> None:
    """Claim ``folder`` for one experiment's cases before any work; ConfigError if it is not ours to use.

    ``folder`` is new, empty, or this experiment's folder of this command (a rerun resumes, keyed by
    ``fingerprint``, held in ``folder/<command>.json``); a user's folder, or another experiment's, is refused
    (its results would be overwritten).
    """
    from bistiff.engine.io import RESULTS_MARKER, OutputRefused, check_replaceable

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
