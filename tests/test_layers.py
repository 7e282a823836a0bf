"""The package's rooms import only downwards (README, "Reading the code"): a module may import from its own
room's layer or the layers below it, never from above. Every import counts: at module level, inside
functions, and under ``TYPE_CHECKING`` (an annotation that needs an upper room is a dependency on it).

``import bistiff`` (the facade) counts as an import of what ``bistiff/__init__.py`` imports at module level.
"""

import ast
from pathlib import Path

from tests.helpers.paths import SRC

LAYERS = [
    {"params", "errors", "budget", "files"},
    {"model"},
    {"hybrid"},
    {"actuators"},
    {"simulate", "mujoco", "nlp"},  # mujoco: the second opinion, bistiff's robots replayed in MuJoCo; nlp: solvers
    {"ocp"},
    {"analysis", "plotting", "control", "homotopy"},  # homotopy: friction plans, contact-implicit modes
    {"engine"},  # the study engine: cases, workers, output folders, files, provenance
    {"experiments"},  # the experiment file: load, validate, run one
    {"discover", "design", "robustness"},  # the studies, thin users of the engine
    {"paper"},  # Simulations 1-3, describe, reproduce, the report
    {"cli", "commands", "watchdog", "__init__", "__main__"},
]
ROOMS = set().union(*LAYERS)


def layer(part: str) -> int:
    return next(i for i, names in enumerate(LAYERS) if part in names)


def imports(path: Path, *, top_level_only: bool = False):
    """The rooms that ``path`` imports (``"bistiff"`` for the facade)."""
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else ast.walk(tree)
    for node in nodes:
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            parts = node.module.split(".")
            if parts[0] != "bistiff":
                continue
            if len(parts) > 1:
                yield parts[1]
            else:  # from bistiff import budget / from bistiff import BsaSystem
                for a in node.names:
                    yield a.name if a.name in ROOMS else "bistiff"
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == "bistiff":
                    yield parts[1] if len(parts) > 1 else "bistiff"


def facade_layer() -> int:
    """The layer of ``import bistiff``: the highest room its module-level imports reach."""
    return max(layer(t) for t in imports(SRC / "__init__.py", top_level_only=True))


def test_every_module_is_in_a_room():
    rooms = {p.relative_to(SRC).parts[0].removesuffix(".py") for p in SRC.rglob("*.py")}
    assert rooms <= ROOMS, rooms - ROOMS


def test_no_import_runs_upward():
    bad = []
    facade = facade_layer()
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC)
        own = layer(rel.parts[0].removesuffix(".py"))
        for target in imports(path):
            if (facade if target == "bistiff" else layer(target)) > own:
                bad.append(f"{rel} imports bistiff.{target}" if target != "bistiff" else f"{rel} imports bistiff")
    assert not bad, bad


def test_the_layer_test_sees_type_checking_imports(tmp_path):
    """A guarded import is still an import: the test reads it (it skipped them before)."""
    f = tmp_path / "m.py"
    f.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from bistiff.paper.sim1 import run\n")
    assert list(imports(f)) == ["paper"]


def test_no_room_holds_over_15_percent_of_the_lines():
    lines: dict[str, int] = {}
    for path in SRC.rglob("*.py"):
        room = path.relative_to(SRC).parts[0].removesuffix(".py")
        lines[room] = lines.get(room, 0) + len(path.read_text().splitlines())
    total = sum(lines.values())
    big = {room: f"{100 * n / total:.1f} %" for room, n in lines.items() if n > 0.15 * total}
    assert not big, big


def test_no_module_over_400_lines_and_no_function_over_60():
    """The house's size rules (README, "Reading the code"): a module says one thing, a function does one."""
    long_modules = {str(p.relative_to(SRC)): n for p in SRC.rglob("*.py")
                    if (n := len(p.read_text().splitlines())) > 400}
    long_functions = []
    for p in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno + 1 > 60:
                long_functions.append(f"{p.relative_to(SRC)}:{node.name} ({node.end_lineno - node.lineno + 1})")
    assert not long_modules and not long_functions, (long_modules, long_functions)


def test_tests_share_code_only_through_helpers():
    """No test module imports another test module or conftest.py: what they share lives in tests/helpers."""
    tests = Path(__file__).resolve().parent
    bad = []
    for path in tests.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [node.module] if isinstance(node, ast.ImportFrom) and node.module else \
                [a.name for a in node.names] if isinstance(node, ast.Import) else []
            bad += [f"{path.relative_to(tests)} imports {n}" for n in names
                    if n.startswith("tests.") and not n.startswith("tests.helpers")]
    assert not bad, bad
