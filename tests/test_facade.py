"""The package facade is what a user's script imports: ``import bistiff as b`` and everything a script needs
(systems, parameters, the optimiser, the simulators, experiment files, MuJoCo's export, the controllers)."""

import ast
import re
import subprocess
import sys

import pytest

import bistiff as b
from tests.helpers.paths import EXAMPLES, ROOT, SRC

NEEDED = ("solve", "OcpProblem", "Collocation", "IpoptOptions", "MaxTcpSpeed", "simulate", "simulate_friction",
          "load_experiment", "shipped_experiment", "SpatialChainParams", "mjcf", "MpcController", "hybrid_lqr",
          "BsaSystem", "paper_chain", "ConfigError")


@pytest.mark.parametrize("name", b.__all__)
def test_every_exported_name_resolves(name):
    assert getattr(b, name) is not None
    assert name in dir(b)


def test_the_facade_offers_what_a_script_needs():
    assert set(NEEDED) <= set(b.__all__)
    assert set(b._LAZY) <= set(b.__all__)


@pytest.mark.parametrize("name", sorted(b._LAZY))
def test_a_lazy_name_is_its_defining_modules_object(name):
    import importlib

    module, attr = b._LAZY[name]
    if name == "simulate":  # the package bistiff.simulate, callable as its function (they share the name)
        assert b.simulate is importlib.import_module("bistiff.simulate") and callable(b.simulate)
        return
    assert getattr(b, name) is getattr(importlib.import_module(module), attr)


def test_simulate_is_callable_from_the_facade_and_the_package_still_imports():
    import bistiff.simulate.ideal as ideal

    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    c = b.Controls([0.0, 0.05], [[1.0, 1.0]])
    s = b.Schedule.of((0.0, "SEA-DEC"))
    assert b.simulate(bsa, [0.0] * 10, c, s).final("v_tcp") == ideal.simulate(bsa, [0.0] * 10, c, s).final("v_tcp")


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'solv'"):
        b.solv  # noqa: B018


def test_importing_the_facade_stays_light():
    """The optimiser, the experiment files, MuJoCo's export and the controllers load on first use only."""
    code = ("import sys, bistiff; heavy = [m for m in ('bistiff.ocp.solve', 'bistiff.experiments.config', "
            "'bistiff.mujoco.model', 'bistiff.control.mpc') if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_no_module_of_the_library_imports_the_facade():
    """Internal modules import from the defining module (``bistiff/__init__.py`` may grow freely)."""
    bad = []
    for path in SRC.rglob("*.py"):
        if path == SRC / "__init__.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import) and any(a.name == "bistiff" for a in node.names):
                bad.append(f"{path.relative_to(SRC)}:{node.lineno} import bistiff")
            elif isinstance(node, ast.ImportFrom) and node.module == "bistiff" and node.level == 0:
                bad += [f"{path.relative_to(SRC)}:{node.lineno} from bistiff import {a.name}" for a in node.names
                        if not ((SRC / f"{a.name}.py").exists() or (SRC / a.name / "__init__.py").exists())]
    assert not bad, bad


def _readme_python() -> str:
    readme = (ROOT / "README.md").read_text()
    return re.search(r"From Python:\n\n```python\n(.*?)```", readme, re.S)[1]


def test_the_readme_example_is_the_snippet_and_needs_one_import():
    block = _readme_python()
    assert [line for line in block.splitlines() if line.startswith(("import ", "from "))] == ["import bistiff as b"]
    snippet = (EXAMPLES / "readme_snippet.py").read_text()
    assert block.strip() in snippet  # the file the next test runs holds the README's lines as they are


def test_the_readme_snippet_runs():
    r = subprocess.run([sys.executable, str(EXAMPLES / "readme_snippet.py")], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    status, v, _ = r.stdout.splitlines()[0].split(" ", 2)
    assert status == "Solve_Succeeded" and abs(float(v) - 3.1255) < 1e-4
