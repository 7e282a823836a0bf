"""Where the repository's files are, for tests at any depth of tests/."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "bistiff"
EXAMPLES = ROOT / "examples"
URDF_EXAMPLES = EXAMPLES / "urdf"
CONFIGS = SRC / "experiments" / "configs"
TOOLS = ROOT / "tools"


def docs_numbers():
    """tools/docs_numbers.py as a module (it writes and checks every measured number of docs/ and the README)."""
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location("docs_numbers", TOOLS / "docs_numbers.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["docs_numbers"] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod
