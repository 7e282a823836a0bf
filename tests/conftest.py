"""Shared fixtures: systems are built once per test session (building is the expensive part)."""

import os
import socket
import subprocess
import sys
import time

import pytest
from hypothesis import HealthCheck, settings

import bistiff as b

os.environ.setdefault("MPLBACKEND", "Agg")
settings.register_profile("ci", max_examples=25, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=60, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session", autouse=True)
def _figures_are_read():
    """Every figure saved in the session is checked as a reader would (tests/helpers/figures.py)."""
    from tests.helpers import figures

    undo = figures.install()
    yield
    undo()


@pytest.fixture(autouse=True)
def _figures_read_well():
    from tests.helpers import figures

    found = figures.take()  # written by a fixture this test uses
    if found:
        pytest.fail("figures that do not read well:\n" + "\n".join(found[:12]))
    yield
    found = figures.take()
    if found:
        pytest.fail("figures that do not read well:\n" + "\n".join(found[:12]))


@pytest.fixture(scope="session")
def bsa():
    return b.BsaSystem(b.paper_chain(), b.paper_bsa())


@pytest.fixture(scope="session")
def vsa():
    return b.VsaSystem(b.paper_chain(), b.paper_vsa())


@pytest.fixture(scope="session")
def sea():
    return b.SeaSystem(b.paper_chain(), b.paper_sea())


@pytest.fixture(scope="session")
def rigid():
    return b.RigidSystem(b.paper_chain())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster():
    """A Dask scheduler and one worker process on localhost, as a user would start them."""
    pytest.importorskip("distributed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                              "--port", str(port), "--no-dashboard"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
                               "--nthreads", "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        from distributed import Client

        deadline = time.time() + 60
        while True:
            try:
                with Client(address, timeout="5s") as c:
                    if c.scheduler_info()["workers"]:
                        break
            except OSError:
                pass
            if time.time() > deadline:
                raise RuntimeError("the Dask cluster did not come up")
            time.sleep(0.5)
        yield address
    finally:
        for p in (worker, sched):
            p.terminate()
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


# --- the suite's own summary (docs/testing.md's size and time are written from it by tools/docs/numbers.py) ---

_STARTED = pytest.StashKey[float]()


def pytest_addoption(parser):
    parser.addoption("--summary-json", default=None, help="write the suite's size, outcomes and wall time here")


def pytest_sessionstart(session):
    session.config.stash[_STARTED] = time.perf_counter()


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    path = config.getoption("--summary-json")
    if not path or hasattr(config, "workerinput"):  # the controller writes it, not each xdist worker
        return
    import json
    from pathlib import Path

    from bistiff.engine.provenance import provenance

    kinds = ("passed", "failed", "error", "skipped", "xfailed", "xpassed")
    outcomes = {k: len([r for r in terminalreporter.stats.get(k, []) if getattr(r, "when", "call") != "teardown"])
                for k in kinds}
    wall = time.perf_counter() - config.stash[_STARTED]
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"tests": sum(outcomes.values()), "outcomes": outcomes, "exit_status": int(exitstatus),
                               "workers": getattr(config.option, "numprocesses", None), "wall_seconds": wall,
                               "provenance": provenance(wall)}, indent=2) + "\n")

