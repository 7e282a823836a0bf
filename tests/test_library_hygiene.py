"""A library user's process is left as it was: importing bistiff (every module) and solving change no
global state (signal handlers, matplotlib's backend and pyplot, CasADi's global options)."""

import subprocess
import sys

SCRIPT = r"""
import signal, sys
import casadi as ca
before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
mode = ca.GlobalOptions.getNumpyMode() if hasattr(ca.GlobalOptions, "getNumpyMode") else None
import pkgutil, importlib, bistiff
for m in pkgutil.walk_packages(bistiff.__path__, "bistiff."):
    importlib.import_module(m.name)
import bistiff as b
from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem, solve
from bistiff.plotting.figures import fig_sketch
from bistiff.simulate import simulate
bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
res = solve(OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA")),
            Collocation(intervals=(8, 4)))
tr = simulate(bsa, res.x0, res.controls(), res.schedule())
fig_sketch({"BSA": (tr, bsa)})
after = {s: signal.getsignal(s) for s in before}
assert after == before, (before, after)
assert "matplotlib.pyplot" not in sys.modules, "pyplot was imported (it picks a backend)"
import matplotlib
assert matplotlib.rcParams._get_backend_or_none() is None, matplotlib.rcParams._get_backend_or_none()
if mode is not None:
    assert ca.GlobalOptions.getNumpyMode() == mode
b.clear_caches()
print("clean")
"""


def test_import_and_solve_change_no_global_state():
    r = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=300,
                       env={"PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().endswith("clean")


def test_systems_are_freed_with_their_solvers_and_functions():
    """What bistiff builds for a system (its NLP, solvers, numeric functions) lives and dies with it: a
    sweep over many designs must not keep every system (a module-level cache keyed by the system once did,
    4.8 GB per worker after a few hundred designs)."""
    import gc
    import weakref

    import bistiff as b
    from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem, solve
    from bistiff.simulate import simulate

    refs = []
    for k in range(3):
        s = b.BsaSystem(b.paper_chain(), b.BsaParams(stiffness=(60.0 + k, 80.0), spring_inertia=(1e-3, 1e-3)))
        r = solve(OcpProblem(system=s, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA")),
                  Collocation(intervals=(8, 4)))
        simulate(s, r.x0, r.controls(), r.schedule())
        assert s.cache("transcriptions") and s.cache("numeric")  # built, and kept with the system
        refs.append(weakref.ref(s))
        del s, r
    gc.collect()
    assert [x() for x in refs] == [None, None, None]
    kept = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    solve(OcpProblem(system=kept, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA")),
          Collocation(intervals=(8, 4)))
    b.clear_caches()
    assert kept.cache("transcriptions") == {} and kept.cache("numeric") == {}


def test_every_module_is_in_the_api_reference():
    """Issue 34, item 8: the API reference rendered 33 of 62 modules; now every module of the package has its
    ``:::`` entry on one of docs/api's pages (which `make docs` renders, strictly)."""
    from tests.helpers.paths import ROOT, SRC

    listed = {line.split(":::")[1].strip() for page in (ROOT / "docs" / "api").glob("*.md")
              for line in page.read_text().splitlines() if line.startswith(":::")}
    modules = {"bistiff." + ".".join(p.relative_to(SRC).with_suffix("").parts) for p in SRC.rglob("*.py")
               if p.name != "__init__.py" and "configs" not in p.parts}
    assert modules - listed == set()
    assert listed - modules <= {"bistiff"}  # nothing listed that is not a module
