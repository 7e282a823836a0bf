"""The package's rooms import only downwards (README, "Reading the code"): a module may import from its own
room's layer or the layers below it, never from above. Every import counts: at module level, inside
functions, and under ``TYPE_CHECKING`` (an annotation that needs an upper room is a dependency on it).

``import bistiff`` (the facade) counts as an import of what ``bistiff/__init__.py`` imports at module level.
"""

import ast
from pathlib import Path

from tests.helpers.paths import ROOT, SRC

LAYERS = [
    {"params", "errors", "budget", "files", "version"},
    {"model"},
    {"hybrid"},
    {"actuators"},
    {"simulate", "mujoco", "nlp", "shooting"},  # mujoco: the second opinion, MuJoCo replays; nlp: solvers;
    # shooting: the interval maps with exact sensitivities (identification, real-time MPC)
    {"ocp"},
    {"analysis", "plotting", "control", "homotopy"},  # homotopy: friction plans, contact-implicit modes
    {"engine"},  # the study engine: cases, workers, output folders, files, provenance
    {"experiments"},  # the experiment file: load, validate, run one
    {"discover", "design", "robustness", "identify"},  # the studies, thin users of the engine; identification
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


# The rules below read the library, tools/ and benchmarks/ alike: every file that ships or measures.
CODE_ROOTS = {"bistiff": SRC, "tools": ROOT / "tools", "benchmarks": ROOT / "benchmarks"}


def module_name(path: Path) -> str:
    """``bistiff.simulate.friction`` of src/bistiff/simulate/friction.py (``tools.x`` of tools/x.py)."""
    for top, root in CODE_ROOTS.items():
        if path.is_relative_to(root):
            parts = [top, *path.relative_to(root).with_suffix("").parts]
            return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    raise ValueError(path)


def code_files() -> list[Path]:
    return sorted(p for root in CODE_ROOTS.values() for p in root.rglob("*.py"))


def module_imports(path: Path, known: set[str]):
    """(line, imported module, imported name or None) of every import of ``path`` at any depth, relative ones
    resolved; a name that is itself a module counts as that module."""
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                mod = ".".join([*base, *([mod] if mod else [])])
            for a in node.names:
                full = f"{mod}.{a.name}"
                yield (node.lineno, full, None) if full in known else (node.lineno, mod, a.name)
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name, None


def module_graph() -> dict[str, set[str]]:
    files = {module_name(p): p for p in code_files()}
    known = set(files)
    graph: dict[str, set[str]] = {}
    for me, path in files.items():
        graph[me] = {mod for _, mod, _ in module_imports(path, known) if mod in known and mod != me}
    return graph


def import_circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_no_import_circle_between_files():
    """No two modules import each other, directly or round a longer circle (a split by size, not by concept)."""
    assert not import_circles(module_graph())


def test_the_circle_rule_sees_a_circle():
    assert import_circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert import_circles({"a": {"b"}, "b": set()}) == []


def private_uses(path: Path, known: set[str]) -> list[str]:
    """``from m import _name`` and ``m._name`` of another module ``m`` of the library, tools/ or benchmarks/."""
    me = module_name(path)
    ours = tuple(f"{top}." for top in CODE_ROOTS) + tuple(CODE_ROOTS)
    where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    bad = []
    aliases: dict[str, str] = {}  # a local name bound to one of our modules
    for line, mod, name in module_imports(path, known):
        if not mod.startswith(ours) or mod == me:
            continue
        if name is not None and name.startswith("_") and not name.startswith("__"):
            bad.append(f"{where}:{line} imports {name} from {mod}")
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            for a in node.names:
                if f"{node.module}.{a.name}" in known:
                    aliases[a.asname or a.name] = f"{node.module}.{a.name}"
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.asname and a.name in known:
                    aliases[a.asname] = a.name
    for node in ast.walk(ast.parse(path.read_text())):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                and node.attr.startswith("_") and not node.attr.startswith("__") and aliases[node.value.id] != me):
            bad.append(f"{where}:{node.lineno} uses {aliases[node.value.id]}.{node.attr}")
    return bad


def test_no_private_name_crosses_a_module():
    """Nothing outside a module uses its ``_private`` names (a tool that needs one makes it public API)."""
    known = set(module_graph())
    assert not [b for p in code_files() for b in private_uses(p, known)]


def test_the_private_rule_sees_both_ways(tmp_path, monkeypatch):
    monkeypatch.setitem(CODE_ROOTS, "tools", tmp_path)
    f = tmp_path / "probe.py"
    f.write_text("from bistiff.robustness.run import _label\nfrom bistiff.design import studies as S\n"
                 "S._pareto(1)\nfrom bistiff.robustness.run import robustness\n")
    known = set(module_graph()) | {"bistiff.design.studies"}
    found = private_uses(f, known)
    assert len(found) == 2 and "_label" in found[0] and "bistiff.design.studies._pareto" in found[1], found


def test_no_assert_guards_anything_in_the_library():
    """``assert`` is gone under ``python -O``: input is checked with ``ConfigError`` (or ``expect``'s TypeError),
    an internal invariant with an explicit ``raise AssertionError``."""
    bad = [f"{p.relative_to(SRC)}:{node.lineno}" for p in SRC.rglob("*.py")
           for node in ast.walk(ast.parse(p.read_text())) if isinstance(node, ast.Assert)]
    assert not bad, bad


def test_no_history_in_the_library():
    """Issue numbers and commit hashes are history: the CHANGELOG keeps it, not the docstrings and comments."""
    import re

    issue = re.compile(r"\b[Ii]ssues? \d+")
    commit = re.compile(r"\b(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}\b")
    bad = [f"{p.relative_to(SRC)}:{k}: {line.strip()[:80]}" for p in SRC.rglob("*.py")
           for k, line in enumerate(p.read_text().splitlines(), 1)
           if issue.search(line) or commit.search(line.replace("0x", ""))]
    assert not bad, bad


def parameter_count(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """How many parameters a caller can pass (``self`` and ``cls`` not counted; ``*args``, ``**kw`` one each)."""
    a = node.args
    named = [x.arg for x in (*a.posonlyargs, *a.args)]
    n = len(named) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)
    return n - (1 if named and named[0] in ("self", "cls") else 0)


def many_parameter_functions() -> list[str]:
    return [f"{module_name(p)}.{node.name} ({parameter_count(node)})" for p in code_files()
            for node in ast.walk(ast.parse(p.read_text()))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and parameter_count(node) >= 10]


def test_fewer_than_8_functions_take_10_or_more_parameters():
    """A function of ten parameters wants a record (``Loop``, ``Replanner``, ``Outcome``): fewer than 8 of them in
    the library, tools and benchmarks."""
    many = many_parameter_functions()
    assert len(many) < 8, many


def test_the_parameter_count_counts_what_a_caller_passes():
    tree = ast.parse("class C:\n    def m(self, a, /, b, *c, d, **e): pass\ndef f(a, b=1, *, c): pass\n")
    counts = {n.name: parameter_count(n) for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    assert counts == {"m": 5, "f": 3}
