"""Hostile input through the real CLI, by category (issue 17): every case ends in a one-line message and its
exit code, within its budget, with no traceback, no lost file, no half-written result and no process left.

Categories: output paths, file encodings and sizes, magnitudes and degenerate robots, sizes that cannot be
built, controls files, sweep stores, scheduler addresses, signals and budgets at every phase. (More cases
of the same kinds live in test_config_cli.py.)
"""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests.helpers.files import BASE, CONTROLS_CASES, cli, sub

CONTROLS = BASE.replace('controls = "constant"\nconstant = [2.0, 2.0]\nswitch_times = [0.0, 0.15]\n',
                        'controls = "c.csv"\n')
GOOD_ROWS = "t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC,2.0,2.0\n0.1,0.2,DEC-SEA,0,0\n"
LINK = "[[links]]\nmass = 1.0\nlength = 0.2\ninertia = 0.005\n"


def chain_file(n: int, intervals: str = "[8, 4]") -> str:
    head, tail = BASE.split("[[links]]")[0], "[actuator]" + BASE.split("[actuator]")[1]
    modes = f'["{"-".join(["SEA"] * n)}", "{"-".join(["DEC"] + ["SEA"] * (n - 1))}"]'
    return (head + LINK * n + tail).replace('["SEA-DEC", "DEC-SEA"]', modes).replace(
        "intervals = [8, 4]", f"intervals = {intervals}").replace("constant = [2.0, 2.0]", f"constant = {[2.0] * n}")


def no_traceback(r):
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()[-1]) < 400


def only(tmp_path, *names):
    """Nothing but ``names`` in tmp_path (no .partial-* or .old-* folder left behind)."""
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)


# --- output paths -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("out, message", [
    ("afile", "exists and is not a folder"),
    ("afile/sub", "afile"),
    (".", "working folder"),
    ("..", "working folder"),
])
def test_output_paths(out, message, tmp_path):
    (tmp_path / "e.toml").write_text(BASE)
    (tmp_path / "afile").write_text("mine")
    r = cli("simulate", "e.toml", "--out", out, cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    no_traceback(r)
    only(tmp_path, "e.toml", "afile")
    assert (tmp_path / "afile").read_text() == "mine"


def test_result_folders_are_readable_by_others(tmp_path):
    """Results are created with the user's umask (they were 0700, from mkdtemp)."""
    (tmp_path / "e.toml").write_text(BASE)
    r = cli("simulate", "e.toml", "--out", "o", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "o").stat().st_mode & 0o777 == 0o777 & ~mask


# --- file encodings and sizes ------------------------------------------------------------------------------
@pytest.mark.parametrize("content, message", [
    (BASE.encode("utf-16"), "is not UTF-8 text"),
    (bytes(range(256)) * 8, "is not UTF-8 text"),
    (b"", "is empty"),
    (b"  \n# only a comment\n", "is empty"),
    (b'name = "x"\n' + b"#" * 2_000_000 + b"\n", "at most 1 MB"),
    (b"[[links]\nmass = 1", "e.toml"),
])
def test_file_encodings_and_sizes(content, message, tmp_path):
    (tmp_path / "e.toml").write_bytes(content)
    r = cli("check", "e.toml", cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    no_traceback(r)


# --- magnitudes and degenerate robots (beyond test_config_cli's) -----------------------------------------
@pytest.mark.parametrize("old, new, message", [
    ("mass = 5.0", "mass = nan", "links[0].mass = nan: must be finite"),
    ("length = 0.34", "length = inf", "links[0].length = inf: must be finite"),
    ("mass = 5.0", 'mass = "heavy"', "links[0].mass = 'heavy': must be a number"),
    ("stiffness = 100.0", "stiffness = 0.0", "actuator.stiffness[0] = 0: must be > 0"),
    ("inertia = 0.0453", "inertia = 0.0453\ncom = 0.5", "links[0].com = 0.5: must be <= 0.34 m"),
    ("spring_inertia = 0.001", "spring_inertia = -0.001", "actuator.spring_inertia[0] = -0.001: must be > 0"),
    ("motor_velocity_max = 2.0", "motor_velocity_max = 1e9", "actuator.motor_velocity_max = 1e+09"),
])
def test_magnitudes(old, new, message, tmp_path):
    (tmp_path / "e.toml").write_text(sub(old, new))
    r = cli("check", "e.toml", cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    no_traceback(r)


# --- sizes that cannot be built: refused before any work ---------------------------------------------------
@pytest.mark.parametrize("text, command, message", [
    (chain_file(33), "check", "33 links; bistiff models chains of at most 32"),
    (chain_file(200), "check", "200 links"),
    (sub("intervals = [8, 4]", "intervals = [2001, 4]"), "check", "method.intervals[0] = 2001: must be <= 2000"),
    (chain_file(32, "[1000, 1000]"), "run", "the NLP would have 1.35e+06 variables"),
])
def test_sizes_that_cannot_be_built(text, command, message, tmp_path):
    (tmp_path / "e.toml").write_text(text)
    t = time.perf_counter()
    r = cli(command, "e.toml", *(["--out", "o"] if command == "run" else []), cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert time.perf_counter() - t < 30  # refused from an estimate, not after trying (measured: < 3 s)
    no_traceback(r)
    only(tmp_path, "e.toml")


@pytest.mark.parametrize("args, message", [
    (["--intervals", "100000"], "--intervals = 100000: must be an integer in 1..2000"),
    (["--intervals", "0"], "--intervals = 0"),
    (["--max-length", "7"], "--max-length = 7: must be in 1..6"),
])
def test_discover_sizes_refused_before_work(args, message, tmp_path):
    (tmp_path / "e.toml").write_text(BASE)
    argv = ["discover", "e.toml", "--out", "d", *args]
    if "--max-length" not in args:
        argv += ["--max-length", "2"]
    r = cli(*argv, cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    no_traceback(r)
    only(tmp_path, "e.toml")


def test_twelve_stages_stay_within_the_budget(tmp_path):
    """A 12-stage mode list once hung enumerating 13^11 scan candidates; now it has 78 + 32, and the
    wall-clock budget ends the run."""
    modes = ", ".join(['"SEA-DEC", "DEC-SEA"'] * 6)
    times = ", ".join(f"{0.2 * i / 12:.4f}" for i in range(12))
    text = sub('modes = ["SEA-DEC", "DEC-SEA"]', f"modes = [{modes}]").replace(
        "intervals = [8, 4]", "intervals = 4").replace("switch_times = [0.0, 0.15]", f"switch_times = [{times}]")
    (tmp_path / "e.toml").write_text(text)
    t = time.perf_counter()
    r = cli("run", "e.toml", "--out", "o", "--max-seconds", "4", cwd=tmp_path)
    assert r.returncode == 3 and "exceeded its budget of 4 s" in r.stderr, r.stderr
    assert time.perf_counter() - t < 4 + 3 + 10  # budget + watchdog grace + start-up (measured: 5.4 s)
    only(tmp_path, "e.toml")


def test_scan_candidates_are_few_for_many_stages():
    from bistiff.ocp.solve import scan_candidates

    assert len(scan_candidates(1.0, 12, 1e-3)) == 78  # C(13, 2): compositions of 14 into 12 positive parts
    for n in (3, 4, 5):
        for c in scan_candidates(1.0, n, 1e-3):
            assert len(c) == n and abs(sum(c) - 1.0) < 1e-12 and min(c) > 0


# --- controls files ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("rows, message", CONTROLS_CASES)
def test_controls_files(rows, message, tmp_path):
    (tmp_path / "e.toml").write_text(CONTROLS)
    if rows is not None:
        (tmp_path / "c.csv").write_text(rows)
    r = cli("simulate", "e.toml", "--out", "o", cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    no_traceback(r)
    assert not (tmp_path / "o").exists()


def test_controls_file_in_utf16_and_the_good_one(tmp_path):
    (tmp_path / "e.toml").write_text(CONTROLS)
    (tmp_path / "c.csv").write_bytes(GOOD_ROWS.encode("utf-16"))
    r = cli("simulate", "e.toml", "--out", "o", cwd=tmp_path)
    assert r.returncode == 2 and "is not UTF-8 text" in r.stderr, r.stderr
    (tmp_path / "c.csv").write_text(GOOD_ROWS)
    r = cli("simulate", "e.toml", "--out", "o", cwd=tmp_path)
    assert r.returncode == 0, r.stderr


# --- sweep stores (discover's case files) ------------------------------------------------------------------
def test_damaged_case_files_are_solved_again(tmp_path):
    """Case files cut short by a crash, emptied, replaced by another case's, or by a JSON list, and a
    leftover temporary file: a rerun solves exactly those cases again and ranks everything."""
    (tmp_path / "e.toml").write_text(sub("intervals = [8, 4]", "intervals = [4, 2]"))
    argv = ["discover", "e.toml", "--max-length", "1", "--intervals", "4", "--workers", "1", "--out", "d"]
    assert cli(*argv, cwd=tmp_path).returncode == 0
    cases = sorted((tmp_path / "d" / "cases").glob("*.json"))
    assert len(cases) == 4
    good = {p.name: json.loads(p.read_text()) for p in cases}
    cases[0].write_text(cases[0].read_text()[:50])  # cut short
    cases[1].write_text("")
    cases[2].write_text(cases[3].read_text())  # another case's row
    (tmp_path / "d" / "cases" / "stray.json.tmp").write_text("{")
    r = cli(*argv, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "3 case file(s)" in r.stderr and "solved again" in r.stderr
    for p in cases[:3]:
        row = json.loads(p.read_text())
        assert row["key"] == good[p.name]["key"] and row["v_tcp"] == pytest.approx(good[p.name]["v_tcp"], rel=1e-9)
    cases[0].write_text("[1, 2]")
    r = cli(*argv, cwd=tmp_path)
    assert r.returncode == 0 and "1 case file(s)" in r.stderr, r.stderr
    assert len(list(csv_rows(tmp_path / "d" / "ranking.csv"))) == 4


def csv_rows(path: Path):
    import csv

    with path.open() as fh:
        yield from csv.DictReader(fh)


def test_damaged_discovery_claim_is_refused(tmp_path):
    (tmp_path / "e.toml").write_text(sub("intervals = [8, 4]", "intervals = [4, 2]"))
    d = tmp_path / "d"
    d.mkdir()
    (d / ".bistiff-results").write_text("")
    (d / "discover.json").write_text("{not json")
    r = cli("discover", "e.toml", "--max-length", "1", "--out", "d", cwd=tmp_path)
    assert r.returncode == 2 and "another experiment" in r.stderr, r.stderr
    assert sorted(p.name for p in d.iterdir()) == [".bistiff-results", "discover.json"]


# --- scheduler addresses: refused before any work, within a bounded time ----------------------------------
class SilentServer:
    """Accepts TCP connections and never says a word (a port that is not a Dask scheduler)."""

    def __enter__(self):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.conns = []
        threading.Thread(target=self._accept, daemon=True).start()
        return f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"

    def _accept(self):
        try:
            while True:
                self.conns.append(self.sock.accept()[0])
        except OSError:
            pass

    def __exit__(self, *exc):
        self.sock.close()
        for c in self.conns:
            c.close()


@pytest.mark.parametrize("address, message", [
    ("not-an-address", "not an address such as tcp://HOST:PORT"),
    ("tcp://127.0.0.1", "missing port"),
    ("silent", "no Dask scheduler answered within 10 s"),
])
def test_scheduler_addresses(address, message, tmp_path):
    (tmp_path / "e.toml").write_text(BASE)
    with SilentServer() as silent:
        t = time.perf_counter()
        r = cli("discover", "e.toml", "--max-length", "1", "--out", "d", "--scheduler",
                silent if address == "silent" else address, cwd=tmp_path, timeout=60)
        assert time.perf_counter() - t < 40  # it hung before (measured: 12 s, most of it the 10 s timeout)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    no_traceback(r)
    only(tmp_path, "e.toml")


# --- signals and budgets at every phase --------------------------------------------------------------------
def start(args, cwd):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.Popen([sys.executable, "-m", "bistiff.cli", *args], stderr=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=env, cwd=cwd)


def wait_for(p, marker: str) -> str:
    seen = ""
    for line in p.stderr:
        seen += line
        if marker in line:
            return seen
    raise AssertionError(f"the command ended before {marker!r}: {seen}")


@pytest.mark.parametrize("marker, sig", [
    ("solving", signal.SIGINT),  # building the guess, the scan, the NLP
    ("Ipopt iteration 1,", signal.SIGTERM),  # inside Ipopt
])
def test_signals_during_a_run(marker, sig, tmp_path):
    p = start(["run", "sim1-vsa", "--out", "o"], tmp_path)
    wait_for(p, marker)
    t = time.perf_counter()
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130 and "interrupted" in err, err
    assert time.perf_counter() - t < 3 + 2  # the watchdog's grace bounds it (measured: < 1.2 s)
    only(tmp_path)


def test_signal_during_friction_simulation(tmp_path):
    (tmp_path / "e.toml").write_text(BASE + "[simulate.friction]\ntorque_max = 30.0\n")
    p = start(["simulate", "e.toml", "--out", "o"], tmp_path)
    wait_for(p, "friction")
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode in (0, 130), err  # the friction run may end first; either way nothing partial
    if p.returncode == 130:
        assert "interrupted" in err
        only(tmp_path, "e.toml")


@pytest.mark.parametrize("command, kept", [
    (["run", "sim1", "--out", "o", "--max-seconds", "1"], "no partial results were kept"),
    (["reproduce", "sim3", "--quick", "--out", "r", "--max-seconds", "2"], "nothing partial"),
    (["discover", "e.toml", "--max-length", "2", "--intervals", "4", "--workers", "1", "--out", "d",
      "--max-seconds", "3"], "the cases solved so far are kept in d/cases"),
])
def test_budget_covers_every_phase(command, kept, tmp_path):
    """--max-seconds bounds the whole command (before: only each Ipopt call), and says what was kept."""
    (tmp_path / "e.toml").write_text(BASE)
    t = time.perf_counter()
    r = cli(*command, cwd=tmp_path)
    took = time.perf_counter() - t
    seconds = float(command[-1])
    assert r.returncode == 3 and f"exceeded its budget of {seconds:g} s" in r.stderr and kept in r.stderr, r.stderr
    assert took < seconds + 3 + 10  # budget + grace + start-up
    no_traceback(r)
    if command[0] == "run":
        only(tmp_path, "e.toml")
    if command[0] == "reproduce":
        assert not [q for q in (tmp_path / "r").iterdir() if "partial" in q.name]
    if command[0] == "discover":
        assert not (tmp_path / "d" / "ranking.csv").exists()
    time.sleep(0.5)
    assert not _children_of_tests(tmp_path)


def _children_of_tests(tmp_path) -> list[str]:
    """bistiff processes still running in tmp_path (workers that outlived their parent)."""
    out = subprocess.run(["ps", "-eo", "pid,args"], capture_output=True, text=True).stdout
    mine = []
    for line in out.splitlines()[1:]:
        pid = line.split()[0]
        try:
            cwd = os.readlink(f"/proc/{pid}/cwd")
        except OSError:
            continue
        if cwd == str(tmp_path) and "python" in line:
            mine.append(line)
    return mine


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_bad_budget(value, tmp_path):
    r = cli("run", "sim1", "--out", "o", "--max-seconds", value, cwd=tmp_path)
    assert r.returncode == 2 and "--max-seconds" in r.stderr, r.stderr
    only(tmp_path)


WATCHED = """
import hashlib, sys
from pathlib import Path
import signal
from bistiff.cli import _sigterm
from bistiff.engine.io import staged_dir
from bistiff.watchdog import Watchdog
signal.signal(signal.SIGTERM, _sigterm)  # as the CLI does
budget = None if sys.argv[2] == "none" else float(sys.argv[2])
with Watchdog(budget, interrupted_code=130, budget_code=3):
    with staged_dir(Path(sys.argv[1]) / "res") as tmp:
        (tmp / "half").write_text("written")
        print("inside", flush=True)
        hashlib.pbkdf2_hmac("sha256", b"x", b"y", 10 ** 9)  # C code: no Python signal handler runs for minutes
"""


@pytest.mark.parametrize("budget, sig, code, message", [
    ("none", signal.SIGINT, 130, "did not stop within 3 s"),
    ("none", signal.SIGTERM, 130, "did not stop within 3 s"),
    ("1", None, 3, "exceeded its budget of 1 s"),
])
def test_watchdog_ends_what_cannot_be_interrupted(budget, sig, code, message, tmp_path):
    """A long call into C (as CasADi building a large NLP) defers Python's signal handlers; the watchdog
    ends the process after its grace, removes the half-written results and says why."""
    script = tmp_path / "w.py"
    script.write_text(WATCHED)
    p = subprocess.Popen([sys.executable, str(script), str(tmp_path), budget], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "inside"
    assert [q.name for q in tmp_path.iterdir() if "partial" in q.name]
    time.sleep(0.5)  # into the C call (a signal during the print ends it the ordinary way)
    t = time.perf_counter()
    if sig is not None:
        p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    took = time.perf_counter() - t
    assert p.returncode == code and message in err and "no partial results were kept" in err, err[-2000:]
    assert took < (3 if sig else 1 + 3 - 0.5) + 3  # the grace (3 s), plus the budget when that is the reason
    assert sorted(q.name for q in tmp_path.iterdir()) == ["w.py"]


def test_an_interrupt_that_a_c_extension_wraps_is_an_interrupt(tmp_path, monkeypatch, capsys):
    """A signal's KeyboardInterrupt raised while a C extension returns reaches Python as a SystemError whose cause
    is the interrupt ("returned a result with an exception set"): exit 130 and "interrupted", not an internal
    error; a SystemError of its own is still a bug."""
    import bistiff.commands as cmd
    from bistiff.cli import main

    def wrapped(_args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as k:
            raise SystemError("<method 'get' of 'dict' objects> returned a result with an exception set") from k

    monkeypatch.setattr(cmd, "describe", wrapped)
    assert main(["describe", "--out", str(tmp_path / "d")]) == 130
    assert "interrupted" in capsys.readouterr().err

    def broken(_args):
        raise SystemError("a bug")

    monkeypatch.setattr(cmd, "describe", broken)
    assert main(["describe", "--out", str(tmp_path / "d")]) == 1
    assert "internal error" in capsys.readouterr().err
