"""The docs room (``tools/docs``) and the studies (``benchmarks/studies``) are library-grade code: every module
imports, every generator of a docs number runs on a small fixture and prints the fixture's numbers, and what
``update`` writes ``check`` accepts."""

import importlib
import re

import pytest

from tests.helpers.docs_fixtures import FIXTURES, fixture_for
from tests.helpers.paths import ROOT, docs_numbers

MODULES = sorted(".".join(p.relative_to(ROOT).with_suffix("").parts)
                 for folder in ("tools", "benchmarks") for p in (ROOT / folder).rglob("*.py")
                 if p.name != "__init__.py")


@pytest.mark.parametrize("module", MODULES)
def test_every_tool_and_study_imports(module):
    """A tool that imports a module which moved or went away fails here, not when someone runs it."""
    importlib.import_module(module)


def test_every_generator_has_a_fixture():
    dn = docs_numbers()
    lacking = [g for g in dn.GENERATORS if not any(g == k or (k.endswith(".") and g.startswith(k)) for k in FIXTURES)]
    assert not lacking, lacking


@pytest.mark.parametrize("generator", sorted(docs_numbers().GENERATORS))
def test_every_generator_renders_its_fixture(generator, tmp_path):
    dn = docs_numbers()
    text = dn.GENERATORS[generator](fixture_for(generator, tmp_path))
    body = text.split("|---", 1)[1] if "|---" in text else text  # a table's body, or a sentence (design.sea_beats)
    assert re.search(r"\d", body), text  # with the fixture's numbers in it


def test_update_writes_what_check_accepts_for_every_generator(tmp_path, monkeypatch):
    """A page with one block of every generator, written from the fixtures and checked against them."""
    dn = docs_numbers()
    monkeypatch.setattr(dn, "ROOT", tmp_path)
    doc, sources = [], {}
    for g in sorted(dn.GENERATORS):
        (tmp_path / "fx").mkdir(exist_ok=True)
        path = fixture_for(g, tmp_path / "fx")
        rel = f"build/{g}/{path.name}"
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes(path.read_bytes())
        sources[g] = rel
        doc.append(f"<!-- numbers {rel} {g} -->\nstale\n<!-- /numbers -->\n")
    written = dn.update("\n".join(doc), None)
    assert "stale" not in written
    count, drift = dn.check(written, None, "fixture.md")
    assert not drift and count >= len(dn.GENERATORS)
    moved = written.replace("3.1255", "3.1355", 1)
    assert moved != written and dn.check(moved, None, "fixture.md")[1]  # the check can fail
