"""The CLI's watchdog: ends the process when its main thread cannot be stopped in time.

Python runs signal handlers (Ctrl-C, the CLI's SIGTERM) and budget checks in the main thread, between
bytecodes; a long call into C++ (CasADi building a large NLP, one Ipopt iteration of a huge problem) defers
them until it returns. The watchdog, a thread of the command-line application only (the library installs
nothing), learns of each signal through ``signal.set_wakeup_fd``. If the main thread has not finished
``grace`` seconds after a signal, or after the wall-clock budget ran out, it removes the results folders
still being written (``bistiff.engine.io.live_staging``), says why on stderr and exits at once with
the CLI's exit code for the case.
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import sys
import threading
import time
from types import TracebackType

__all__ = ["Watchdog", "GRACE"]

GRACE = 3.0  # s the main thread gets to stop by itself


class Watchdog:
    """``with Watchdog(seconds): ...`` in the main thread of the CLI (``seconds`` None: no budget)."""

    def __init__(self, seconds: float | None, *, interrupted_code: int, budget_code: int, grace: float = GRACE):
        self.seconds = seconds
        self.codes = {"signal": interrupted_code, "budget": budget_code}
        self.grace = grace
        self._done = threading.Event()
        self._fds: tuple[int, int] | None = None
        self._previous_fd = -1

    def __enter__(self) -> Watchdog:
        if threading.current_thread() is not threading.main_thread():
            return self  # only the main thread receives signals; nothing to watch
        r, w = os.pipe()
        os.set_blocking(w, False)
        self._fds = (r, w)
        self._previous_fd = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
        deadline = None if self.seconds is None else time.monotonic() + self.seconds
        threading.Thread(target=self._watch, args=(r, deadline), name="bistiff-watchdog", daemon=True).start()
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None) -> None:
        self._done.set()
        if self._fds is not None:
            signal.set_wakeup_fd(self._previous_fd)
            try:
                os.write(self._fds[1], b"\0")  # wake the thread so that it ends
            except OSError:  # it has ended already (and closed the read end)
                pass
            os.close(self._fds[1])  # the read end is closed by the thread

    def _watch(self, r: int, deadline: float | None) -> None:
        try:
            kill_at = None if deadline is None else deadline + self.grace
            reason = "budget"
            while not self._done.is_set():
                timeout = None if kill_at is None else max(0.0, kill_at - time.monotonic())
                ready, _, _ = select.select([r], [], [], timeout)
                if self._done.is_set():
                    return
                if ready:
                    data = os.read(r, 64)
                    if any(b in (signal.SIGINT, signal.SIGTERM) for b in data):
                        reason = "signal"
                        signalled = time.monotonic() + self.grace
                        kill_at = signalled if kill_at is None else min(kill_at, signalled)
                    continue
                break  # kill_at reached
            if self._done.wait(0.0):
                return
            self._hard_stop(reason)
        finally:
            os.close(r)

    def _hard_stop(self, reason: str) -> None:
        from bistiff.budget import current_phase
        from bistiff.engine.io import held_locks, live_staging

        for folder in list(live_staging()):
            shutil.rmtree(folder, ignore_errors=True)
        for lock in held_locks():  # the kernel drops the locks at exit; their files are only clutter
            lock.unlink(missing_ok=True)
        what = current_phase()
        if reason == "signal":
            msg = f"bistiff: interrupted while {what}; it did not stop within {self.grace:g} s, so it was ended"
        else:
            msg = (f"bistiff: stopped: the run exceeded its budget of {self.seconds:g} s (--max-seconds) while "
                   f"{what}, which could not be interrupted; it was ended")
        sys.stderr.write(msg + "; no partial results were kept\n")
        sys.stderr.flush()
        os._exit(self.codes[reason])
