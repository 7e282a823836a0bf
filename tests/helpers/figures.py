"""Every figure the project writes during the tests is read as a reader would (issue 34, item 7).

``Figure.savefig`` is wrapped for the whole session: the first time a figure is saved,
``bistiff.plotting.style.figure_problems`` looks at it (title, axis labels with units, integer ticks on
counts, legend entries against the data, legends over data), and what it finds fails the test during which
the figure was written (or whose fixture wrote it). ``SAVED`` keeps the file names seen, for the test that
checks that every kind of figure was looked at.
"""

from pathlib import Path

from matplotlib.figure import Figure

PROBLEMS: list[str] = []
SAVED: set[str] = set()
_SEEN: set[int] = set()


def install():
    """Wrap Figure.savefig; returns the function that undoes it."""
    from bistiff.plotting.style import figure_problems

    original = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        name = Path(str(fname)).name.removesuffix(".tmp")
        if id(self) not in _SEEN:
            _SEEN.add(id(self))
            PROBLEMS.extend(f"{name}: {p}" for p in figure_problems(self))
        SAVED.add(name)
        return original(self, fname, *args, **kwargs)

    Figure.savefig = savefig

    def undo():
        Figure.savefig = original

    return undo


def take() -> list[str]:
    """The problems found since the last call."""
    out = list(PROBLEMS)
    PROBLEMS.clear()
    return out
