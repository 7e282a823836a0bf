"""Where the repository's files are, for tests at any depth of tests/."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "bistiff"
EXAMPLES = ROOT / "examples"
URDF_EXAMPLES = EXAMPLES / "urdf"
CONFIGS = SRC / "experiments" / "configs"
TOOLS = ROOT / "tools"


def docs_numbers():
    """tools/docs/numbers.py (it writes and checks every measured number of docs/ and the README)."""
    import tools.docs.numbers

    return tools.docs.numbers
