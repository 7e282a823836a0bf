"""No stale number in the docs (issue 28, item 5): every measured number of docs/ and the README stands between
markers naming the summary it was written from (``tools/docs/numbers.py``), and the numbers that the quick runs
reproduce are checked against a fresh run here (Simulation 3's in tests/paper/test_sim3.py, on its run)."""

import re

import pytest

from tests.helpers.paths import ROOT, docs_numbers
from tests.helpers.runs import reproduce_quick


@pytest.fixture(scope="module")
def dn():
    return docs_numbers()


@pytest.fixture(scope="module")
def sim1_runs(tmp_path_factory):
    d, _ = reproduce_quick("sim1", tmp_path_factory)
    return d.parent  # reproduce writes report.md beside the simulation's folder


def test_every_marker_is_well_formed(dn):
    """Each marker parses, names a known generator, and was written (no empty block, no placeholder)."""
    count = 0
    for path in dn.documents([]):
        text = path.read_text()
        for mo in dn.BLOCK.finditer(text):
            m = dn.Marker.parse(mo["args"], inline=False)
            assert m.source.startswith(("runs/", "build/")), (path, m.source)
            assert "Written by `tools/docs/numbers.py`" in mo["body"], (path, mo["args"])
            count += 1
        for mo in dn.INLINE.finditer(text):
            dn.Marker.parse(mo["args"], inline=True)
            assert mo["body"].strip(), (path, mo["args"])
            count += 1
        # a marker opened and not closed would hide its numbers from the check
        assert text.count("<!-- numbers ") == text.count("<!-- /numbers -->"), path
        assert len(re.findall(r"<!-- n ", text)) == text.count("<!-- /n -->"), path
    assert count >= 20


def test_quick_simulation_1_reproduces_the_docs(dn, sim1_runs):
    total = 0
    for name in ("docs/results.md", "README.md"):
        n, drift = dn.check((ROOT / name).read_text(), sim1_runs, name)
        assert not drift, drift
        total += n
    assert total >= 20  # the headline table of Simulation 1 at least: not a check of nothing


def test_a_drifted_number_fails_the_check(dn, sim1_runs):
    """The check is not vacuous: Simulation 1's BSA speed moved by 1e-3 in the docs is reported."""
    text = (ROOT / "docs/results.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| BSA v_TCP(t_f) [m/s] |"))
    value = row.split("|")[3].strip()
    moved = text.replace(row, row.replace(f"| {value} |", f"| {float(value) + 1e-3:.4f} |"))
    _, drift = dn.check(moved, sim1_runs, "results.md")
    assert len(drift) == 1 and value in drift[0] or f"{float(value) + 1e-3:.4f}" in drift[0], drift


def test_update_writes_what_check_accepts(dn, sim1_runs):
    """Writing the markers from a run and checking against that run agree; the provenance line names its commit."""
    text = (ROOT / "docs/results.md").read_text()
    new = dn.update(text, sim1_runs)
    n, drift = dn.check(new, sim1_runs, "results.md")
    assert not drift and n >= 20
    assert "(measured at git " in new.split("## Simulation 1")[1].split("<!-- /numbers -->")[0]


def test_a_table_whose_header_holds_numbers_is_compared(dn):
    """docs/ocp.md's homotopy table has the smoothing widths as its header: its rows were keyed by that header,
    so when the homotopy took other steps no row matched and nothing was compared (the table stayed stale and
    the check passed). Now the header is compared as numbers and the rows by their first cell."""
    m = dn.Marker.parse("runs/sim3/summary.json sim3.homotopy", inline=False)
    doc = ("| eps [rad/s] | 0.1 | 0.05 (failed) | 0.07 |\n|---|---|---|---|\n| Ipopt iterations | 65 | 300 | 10 |\n"
           "| v_TCP planned [m/s] | 2.7213 | 0.5451 | 2.7313 |\n")
    same = doc.replace(" (failed)", "")
    assert dn.compare(doc, doc, m) == (6, [])  # the same header: the rows, keyed by it
    count, drift = dn.compare(doc, same.replace("| 65 |", "| 63 |"), m)
    assert count == 9 and drift == ["Ipopt iterations: 65 in the docs, 63 from the run"]
    _, drift = dn.compare(doc, "| eps [rad/s] | 0.1 |\n|---|---|\n| Ipopt iterations | 65 |\n"
                               "| v_TCP planned [m/s] | 2.7213 |\n", m)
    assert [d.split(":")[0] for d in drift] == ["header", "Ipopt iterations", "v_TCP planned [m/s]"]
