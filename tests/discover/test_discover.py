"""Mode-sequence discovery: enumeration, pruning of collapsed stages, resumable local runs, the Dask path."""

import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from bistiff.discover import discover, distinct_optima, effective_sequence, sequences
from tests.helpers.files import BASE

DATA = tomllib.loads(BASE)


def test_enumeration_counts():
    assert [len(sequences(2, L)) for L in (1, 2, 3, 4)] == [4, 16, 52, 160]  # 4 + 12 + 36 + 108
    for seq in sequences(2, 4):
        assert all(a != b for a, b in zip(seq, seq[1:], strict=False))
    assert len(sequences(3, 2)) == 8 + 8 * 7


def test_the_figure_has_one_bar_per_sequence():
    """Two local optima of one effective sequence: the figure's bars keep the faster, in rank order."""
    from bistiff.discover.run import best_per_sequence

    optima = [{"effective_sequence": ["SEA-DEC", "DEC-SEA"], "v_tcp": 3.1},
              {"effective_sequence": ["SEA-SEA"], "v_tcp": 2.9},
              {"effective_sequence": ["SEA-DEC", "DEC-SEA"], "v_tcp": 2.5}]
    assert [g["v_tcp"] for g in best_per_sequence(optima)] == [3.1, 2.9]


def test_collapsed_stages_are_pruned():
    seq = ("SEA-DEC", "DEC-DEC", "SEA-DEC", "DEC-SEA")
    assert effective_sequence(seq, (0.1, 0.001, 0.05, 0.049), 0.002) == ("SEA-DEC", "DEC-SEA")
    rows = [
        {"success": True, "effective_sequence": ["SEA-DEC", "DEC-SEA"], "objective": -9.0, "v_tcp": 3.0,
         "effort": 0.1, "durations": [0.15, 0.05], "sequence": ["SEA-DEC", "DEC-SEA"]},
        {"success": True, "effective_sequence": ["SEA-DEC", "DEC-SEA"], "objective": -9.0 + 1e-7, "v_tcp": 3.0,
         "effort": 0.1, "durations": [0.1, 0.001, 0.05, 0.049], "sequence": list(seq)},
        {"success": True, "effective_sequence": ["SEA-SEA"], "objective": -4.0, "v_tcp": 2.0, "effort": 0.1,
         "durations": [0.2], "sequence": ["SEA-SEA"]},
        {"success": False, "status": "Infeasible"},
    ]
    optima = distinct_optima(rows)
    assert [o["count"] for o in optima] == [2, 1] and optima[0]["v_tcp"] == 3.0


def test_local_run_ranks_and_resumes(tmp_path):
    out = tmp_path / "d"
    s = discover(DATA, out, max_length=1, intervals_per_stage=6, workers=2)
    assert s["n_sequences"] == 4 and s["n_solved"] == 4
    best = s["best"]
    assert best["effective_sequence"] == ["SEA-SEA"]  # of the single modes, only both coupled moves both links
    assert (out / "ranking.csv").exists() and (out / "ranking.md").exists() and (out / "fig_sequences.png").exists()
    cases = sorted((out / "cases").glob("*.json"))
    assert len(cases) == 4
    stamp = {p: p.stat().st_mtime_ns for p in cases}
    victim = cases[0]
    victim.unlink()  # as if its worker had crashed
    messages = []
    s2 = discover(DATA, out, max_length=1, intervals_per_stage=6, workers=1, progress=messages.append)
    assert "3 on disk, 1 to solve" in messages[0]
    assert s2["best"]["v_tcp"] == best["v_tcp"]
    for p in cases[1:]:
        assert p.stat().st_mtime_ns == stamp[p]  # untouched


def test_dask_path(tmp_path, dask_cluster):
    out = tmp_path / "d"
    s = discover(DATA, out, max_length=1, intervals_per_stage=6, scheduler=dask_cluster)
    assert s["n_sequences"] == 4 and s["n_solved"] == 4
    local = discover(DATA, tmp_path / "local", max_length=1, intervals_per_stage=6, workers=1)
    assert s["best"]["v_tcp"] == pytest.approx(local["best"]["v_tcp"], rel=1e-9)
    assert json.loads((out / "summary.json").read_text())["n_distinct_optima"] == s["n_distinct_optima"]


def test_contact_implicit_finds_a_binary_sequence_and_polishes_it(bsa):
    from bistiff.homotopy.contact_implicit import contact_implicit
    from bistiff.simulate import simulate

    r = contact_implicit(bsa, 0.2, intervals=12, polish_intervals=6)
    assert r.history[-1]["max_fractional"] <= 2e-4  # the homotopy drove every clutch to 0 or 1
    assert len(r.sequence) >= 1 and sum(r.durations) == pytest.approx(0.2)
    assert all(a != b for a, b in zip(r.sequence, r.sequence[1:], strict=False))
    p = r.polished
    assert p.success and tuple(m.name for m in p.mode_sequence) == tuple(r.sequence)
    tr = simulate(bsa, p.x0, p.controls(), p.schedule())
    assert tr.final("v_tcp") == pytest.approx(p.v_tcp, rel=5e-3)


def _children(pid: int) -> set[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return {int(x) for x in out.split()}


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text()
    except OSError:
        return ""


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.split(")")[-1].split()[0] != "Z"  # a zombie is dead


def test_workers_die_with_a_killed_discover(tmp_path):
    """kill -9 of `bistiff discover` must not leave its worker processes running (they did, at 50 % CPU);
    SIGINT says what was kept (the case files) instead of "no partial results were kept"."""
    exp = tmp_path / "e.toml"
    exp.write_text(BASE)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    p = subprocess.Popen([sys.executable, "-m", "bistiff.cli", "discover", str(exp), "--max-length", "3",
                          "--intervals", "12", "--workers", "2", "--out", str(tmp_path / "d")],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    deadline = time.time() + 60
    workers: set[int] = set()
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = {c for c in _children(p.pid) if "spawn_main" in _cmdline(c)}
    assert len(workers) == 2, "the workers did not start"
    p.kill()  # as soon as they exist: some may still be starting, before their initialiser has run
    p.wait()
    deadline = time.time() + 60  # a worker still importing when its parent dies exits once it has started
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers)


def test_interrupted_discover_says_what_it_kept(tmp_path):
    exp = tmp_path / "e.toml"
    exp.write_text(BASE)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = tmp_path / "d"
    p = subprocess.Popen([sys.executable, "-m", "bistiff.cli", "discover", str(exp), "--max-length", "3",
                          "--intervals", "12", "--workers", "1", "--out", str(out)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.time() + 60
    while time.time() < deadline and not list((out / "cases").glob("*.json")):
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "the cases solved so far are kept in" in err and "no partial results" not in err
    assert list((out / "cases").glob("*.json")) and not (out / "ranking.csv").exists()


def test_a_dask_worker_killed_mid_run_loses_no_case(tmp_path, dask_cluster):
    """The worker process is killed (SIGKILL) while cases run; its nanny starts another, the scheduler
    reruns what was lost, and the ranking holds every case, each solved or marked failed (never missing)."""
    exp = tmp_path / "e.toml"
    exp.write_text(BASE.replace("intervals = [8, 4]", "intervals = [4, 2]"))
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = tmp_path / "d"
    p = subprocess.Popen([sys.executable, "-m", "bistiff.cli", "discover", str(exp), "--max-length", "2",
                          "--intervals", "4", "--scheduler", dask_cluster, "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    for line in p.stderr:
        if "discover: 1/16" in line:
            break
    # the nanny's worker process(es): children of the dask-worker command that the fixture started
    nannies = [c for c in _children(os.getpid()) if "dask_worker" in _cmdline(c)]
    victims = {w for n in nannies for w in _children(n)}
    assert victims, "no worker process found"
    for w in victims:
        os.kill(w, signal.SIGKILL)
    _, err = p.communicate(timeout=240)
    assert p.returncode == 0, err
    rows = json.loads((out / "summary.json").read_text())
    assert rows["n_sequences"] == 16
    ranking = (out / "ranking.csv").read_text().splitlines()
    assert len(ranking) == 1 + 16
    statuses = [json.loads(c.read_text())["status"] for c in (out / "cases").glob("*.json")]
    assert len(statuses) == 16 and all(statuses)
    assert sum(s in ("Solve_Succeeded", "Solved_To_Acceptable_Level") for s in statuses) >= 12


def test_discover_honours_the_limits(tmp_path):
    """With [limits] clutch_torque = 10 every solved sequence holds at most 10 Nm in any clutch."""
    data = tomllib.loads(BASE.replace("intervals = [8, 4]", "intervals = [4, 2]") + "[limits]\nclutch_torque = 10.0\n")
    s = discover(data, tmp_path / "discover-10nm", max_length=1, intervals_per_stage=6, workers=1)
    rows = [json.loads(p.read_text()) for p in (tmp_path / "discover-10nm" / "cases").glob("*.json")]
    solved = [r for r in rows if r["success"]]
    assert s["n_sequences"] == 4 and len(solved) >= 3
    assert all(r["max_clutch_torque"] <= 10.0 + 1e-6 for r in solved), [r["max_clutch_torque"] for r in solved]
    assert max(r["max_clutch_torque"] for r in solved) > 9.9  # the limit binds somewhere
    # the summary says under which problem it was ranked, and the report has the row
    assert s["problem"]["limits"] == {"brake_torque": 10.0, "coupling_torque": 10.0}
    assert s["best"]["max_clutch_torque"] <= 10.0 + 1e-6
    # issue 28, item 2: the best sequence's replayed peaks beside the collocation peak (dense: what the robot sees)
    assert s["best"]["replay_max_clutch_torque"] >= s["best"]["max_clutch_torque"] - 1e-9
    # and every solved sequence holds the limit on its replay (to 1e-3 relative), re-solved where it did not
    for r in solved:
        assert max(max(r["replay_peaks"][k]) for k in ("brake_torque", "coupling_torque")) <= 10.0 * (1 + 1e-3), r
    assert s["best"]["replay_max_clutch_torque"] <= 10.0 * (1 + 1e-3)
    assert set(s["best"]["replay_peaks"]) >= {"link_speed", "spring_energy", "brake_torque", "coupling_torque"}
    from bistiff.paper.report import write_report

    md, _ = write_report(tmp_path)
    table = md.read_text().split("## Mode-sequence discovery")[1]
    row = next(line for line in table.splitlines() if line.startswith("| discover-10nm |"))
    assert f"| {' → '.join(s['best']['effective_sequence'])} | {s['best']['v_tcp']:.4f} |" in row
    assert "| 10.0 |" in row


def test_ranking_md_has_one_row_per_effective_sequence():
    """Issue 34, item 5: three local optima of SEA-SEA and two of SEA-DEC were five rows under "distinct optima";
    now one row each (its best), how many local optima it has and how many sequences reached them, the
    durations of the stages it keeps (a 1 ms stage is not one), and a count line that is true."""
    from bistiff.discover.run import ranking_markdown

    def g(eff, v, seq, durs, count=1):
        return {"effective_sequence": list(eff), "v_tcp": v, "objective": -v, "sequence": list(seq),
                "durations": durs, "count": count}

    optima = [g(["SEA-SEA"], 2.5416, ["SEA-SEA", "SEA-DEC"], [0.199, 0.001], 2),
              g(["SEA-SEA"], 2.5382, ["SEA-SEA"], [0.2]), g(["SEA-DEC"], 2.53, ["SEA-DEC"], [0.2]),
              g(["SEA-SEA"], 2.5297, ["DEC-SEA", "SEA-SEA"], [0.001, 0.199]), g(["SEA-DEC"], 2.5, ["SEA-DEC"], [0.2])]
    ranked = [{"sequence": o["sequence"], "success": True} for o in optima]
    lines = ranking_markdown("t", ranked, optima, None, None, 0.002)
    rows = [ln for ln in lines if ln.startswith("| ") and not ln.startswith("| rank")]
    assert [r.split(" | ")[1] for r in rows] == ["SEA-SEA", "SEA-DEC"]
    assert rows[0] == "| 1 | SEA-SEA | 2.5416 | -2.5416 | 3 | 4 | 0.1990 |"
    assert "5 sequences, 5 solved: 2 effective sequences (stages shorter than 2 ms removed), 5 distinct local " \
           "optima" in lines[2]


def test_the_contact_implicit_summary_says_what_its_clutches_hold():
    """docs/discovery.md quotes the spring energy the polished plan asks of ideal clutches: it is in the summary,
    measured on the polished plan's replay (issue 28, item 5); here against the replay's own energies."""
    from bistiff.discover.run import _contact_implicit
    from bistiff.experiments.config import parse
    from bistiff.homotopy.contact_implicit import contact_implicit

    exp = parse(DATA)
    ci = _contact_implicit(exp, 16, 6, None)
    peaks = ci["polished"]["replay_peaks"]
    assert set(peaks) >= {"spring_energy", "brake_torque", "coupling_torque", "link_speed"}
    system = exp.bsa_system()
    again = contact_implicit(system, exp.t_f, intervals=16, options=exp.ipopt, polish_intervals=6)
    tr = again.polished.replay(system)
    assert again.polished.v_tcp == pytest.approx(ci["polished"]["v_tcp"], rel=1e-9)  # deterministic
    for i in range(system.n):
        assert peaks["spring_energy"][i] == pytest.approx(float(tr[f"E_spring_potential_{i + 1}"].max()), rel=1e-9)
    assert max(peaks["spring_energy"]) > 0.1
