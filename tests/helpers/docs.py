"""A page's numbers against a fresh computation of the file they were written from (``tools/docs/numbers.py``)."""

from pathlib import Path

from tests.helpers.paths import ROOT, docs_numbers


def drift(page: str, source: str, fresh: Path) -> tuple[int, list[str]]:
    """(how many numbers were compared, the ones that drifted) of ``page``'s markers of ``source``, each rendered
    from ``fresh`` (the same kind of file, computed now) instead; ``check=no`` markers are skipped."""
    dn = docs_numbers()
    text = (ROOT / page).read_text()
    count, moved = 0, []
    for mo in dn.BLOCK.finditer(text):
        m = dn.Marker.parse(mo["args"], inline=False)
        if m.source == source and m.check:
            c, d = dn.compare(mo["body"], dn.GENERATORS[m.what](fresh), m)
            count, moved = count + c, moved + d
    for mo in dn.INLINE.finditer(dn.BLOCK.sub("", text)):
        m = dn.Marker.parse(mo["args"], inline=True)
        if m.source == source and m.check:
            value = dn._lookup(fresh, m.what)
            c, d = dn.compare(mo["body"], format(value, m.fmt) if m.fmt else str(value), m)
            count, moved = count + c, moved + d
    return count, moved
