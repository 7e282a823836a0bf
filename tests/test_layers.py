"""The package's layers import only downwards (README, "Reading the code"): a module may import from its
own layer or the layers below it, never from above (imports under TYPE_CHECKING aside)."""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "bistiff"
LAYERS = [
    {"params", "errors", "budget"},
    {"model"},
    {"hybrid"},
    {"actuators"},
    {"simulate"},
    {"ocp"},
    {"analysis", "plotting", "control"},
    {"experiments", "discover", "design", "robustness"},
    {"cli", "watchdog", "__init__", "__main__"},
]


def layer(part: str) -> int:
    return next(i for i, names in enumerate(LAYERS) if part in names)


def imports(path: Path):
    tree = ast.parse(path.read_text())
    skip = set()
    for node in ast.walk(tree):  # imports guarded by `if TYPE_CHECKING:` are for annotations only
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING":
            skip |= {id(n) for n in ast.walk(node)}
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("bistiff."):
            yield node.module.split(".")[1]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("bistiff."):
                    yield a.name.split(".")[1]


def test_no_import_runs_upward():
    bad = []
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC)
        own = rel.parts[0].removesuffix(".py")
        for target in imports(path):
            if layer(target) > layer(own):
                bad.append(f"{rel} imports bistiff.{target}")
    assert not bad, bad
