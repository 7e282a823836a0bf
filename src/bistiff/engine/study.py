"""One resumable study: the engine under ``bistiff discover``, ``design`` and ``robustness``.

A ``Study`` owns one output folder while it is entered (``with Study(...) as study``: held against other
runs and claimed before any work: new, empty, or this experiment's folder of this command) and its cases
(``FOLDER/cases/<key>.json``, each written as soon as it ends). ``Study.solve`` reads back what is on disk,
solves the rest (local processes or a Dask cluster) and returns every row in the cases' order. The policy
is the same for every study:

- a stored row of a solve that ended (converged or not) is a result and kept;
- a row flagged ``error`` (an exception, a crashed worker) and a damaged or foreign file are solved again,
  and the damaged files are counted in the progress;
- ``workers`` is 1..``MAX_WORKERS`` local processes (default: every core); ``scheduler`` a Dask address;
- the summary is the study's to write last (``write_json`` is atomic): without it nothing is a result.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

from bistiff.engine.cases import Case, check_scheduler, claim, progress_line, run_cases, store, stored
from bistiff.engine.io import output_lock
from bistiff.errors import ConfigError

__all__ = ["Study", "MAX_WORKERS", "check_workers"]

MAX_WORKERS = 256
C = TypeVar("C", bound=Case)


def check_workers(workers: int | None) -> int:
    """The number of local processes: ``workers`` (1..MAX_WORKERS) or every core; ConfigError otherwise."""
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ConfigError(f"--workers = {workers}: must be an integer in 1..{MAX_WORKERS}")
    return workers


@dataclass
class Study:
    """A study's folder and how its cases run (module docstring); ``solve`` runs batches of cases.

    ``command`` names the study in messages and in ``FOLDER/<command>.json`` (which holds ``fingerprint``,
    what makes two runs the same study); ``progress`` receives one line per case and per batch.
    """

    command: str
    folder: Path
    fingerprint: str
    name: str = ""
    workers: int | None = None
    scheduler: str | None = None
    progress: Callable[[str], None] | None = None
    _counts: dict[str, int] = field(default_factory=lambda: {"done": 0, "solved": 0, "total": 0}, repr=False)

    def __post_init__(self) -> None:
        self.n_workers = check_workers(self.workers)
        if self.scheduler:
            check_scheduler(self.scheduler)
        self.folder = Path(self.folder)
        self.cases_dir = self.folder / "cases"
        self._held = ExitStack()

    def __enter__(self) -> Study:
        """Hold the folder against other runs (``engine.io.output_lock``) and claim it for this study."""
        self._held.enter_context(output_lock(self.folder))
        try:
            claim(self.folder, self.fingerprint, self.command, f"written by bistiff {self.command}\n",
                  name=self.name)
            self.cases_dir.mkdir(parents=True, exist_ok=True)
        except BaseException:
            self._held.close()
            raise
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self._held.close()

    @property
    def seconds(self) -> float:
        """Wall time since the study started (s)."""
        return time.perf_counter() - self.t0

    def _say(self, msg: str) -> None:
        if self.progress:
            self.progress(msg)

    def solve(self, cases: Sequence[C], run: Callable[[C], dict], describe: Callable[[dict], str], *,
              what: str | None = None) -> list[dict]:
        """Every case's row, in order: read back from the folder, or solved by ``run`` (in workers) and stored.

        ``describe(row)`` names a finished case in its progress line; ``what`` says what the batch is.
        """
        rows: dict[str, dict] = {}
        todo: list[C] = []
        damaged = 0
        for c in cases:
            path = self.cases_dir / f"{c.key()}.json"
            row = stored(path, c)
            if row is None or row.get("error"):
                damaged += row is None and path.exists()
                todo.append(c)
            else:
                rows[c.key()] = row
        counts = self._counts
        counts["total"] += len(cases)
        counts["done"] += len(rows)
        if damaged:
            self._say(f"{self.command}: {damaged} case file(s) in {self.cases_dir} were unreadable or not of their "
                      "case; they are solved again")
        where = f" on {self.scheduler}" if self.scheduler else f" with {self.n_workers} processes"
        self._say(f"{self.command}: {what or f'{len(cases)} cases'}; {len(rows)} on disk, {len(todo)} to solve"
                  + where)

        def on_result(row: dict) -> None:
            store(self.cases_dir, row)
            rows[row["key"]] = row
            counts["done"] += 1
            counts["solved"] += 1
            self._say(progress_line(counts["done"], counts["total"], counts["solved"], self.seconds,
                                    f"{describe(row)}: {row['status']}", command=self.command))

        if todo:
            run_cases(todo, run, on_result, workers=self.n_workers, scheduler=self.scheduler)
        return [rows[c.key()] for c in cases]
