"""Where the repository's files are, for tests at any depth of tests/."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "bistiff"
EXAMPLES = ROOT / "examples"
URDF_EXAMPLES = EXAMPLES / "urdf"
CONFIGS = SRC / "experiments" / "configs"
