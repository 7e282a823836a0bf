"""Where the repository's files are, for tests at any depth of tests/."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "bistiff"
EXAMPLES = ROOT / "examples"
URDF_EXAMPLES = EXAMPLES / "urdf"
CONFIGS = SRC / "experiments" / "configs"
TOOLS = ROOT / "tools"


def tools_module(name: str):
    """tools/<name>.py as a module (the tools import each other by name: tools/ goes on sys.path)."""
    import importlib.util
    import sys

    if str(TOOLS) not in sys.path:
        sys.path.insert(0, str(TOOLS))
    spec = importlib.util.spec_from_file_location(name, TOOLS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def docs_numbers():
    """tools/docs_numbers.py (it writes and checks every measured number of docs/ and the README)."""
    return tools_module("docs_numbers")
