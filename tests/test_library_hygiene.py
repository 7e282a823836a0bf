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
