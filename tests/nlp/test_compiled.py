"""Compiled CasADi functions (``bistiff.nlp.compiled``): the VM's values to the last bit, compiled once per
machine (the disk cache, shared by processes), a clear error without a C compiler, and the SQP's steps on a
transcription unchanged by compiling its KKT functions."""

import stat

import casadi as ca
import numpy as np
import pytest

from bistiff.errors import CompilerMissing
from bistiff.nlp.compiled import CACHE_ENV, CC_ENV, compiled, compiler
from bistiff.nlp.kkt import kkt
from bistiff.nlp.sqp import SqpOptions
from bistiff.ocp import Collocation, solve
from bistiff.ocp.attempt import transcription
from bistiff.ocp.warm import resolve
from tests.helpers.control import measured, sim1_shifted

TINY = Collocation(degree=3, scheme="legendre", intervals=(3, 2))  # a KKT function small enough to compile fast


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A fresh cache directory, and a C compiler that logs each compile (``calls``: how many it made)."""
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    real = compiler()  # the machine's (make test installs gcc where there is none)
    log = tmp_path / "calls"
    wrapper = tmp_path / "cc"
    wrapper.write_text(f"#!/bin/sh\n[ \"$1\" = --version ] || echo x >> {log}\nexec {real} \"$@\"\n")
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv(CC_ENV, str(wrapper))
    return tmp_path / "cache", lambda: len(log.read_text().split()) if log.exists() else 0


def _fn() -> ca.Function:
    x, p = ca.SX.sym("x", 6), ca.SX.sym("p", 2)
    f = ca.sin(x[0] * p[0]) * ca.exp(-x[1] ** 2) + ca.sumsqr(x) / (1 + p[1] ** 2) + ca.atan2(x[2], x[3] + 2)
    return ca.Function("probe", [x, p], [ca.gradient(f, x), ca.hessian(f, x)[0], f])


def test_a_compiled_function_gives_the_vms_values_bit_for_bit_and_compiles_once(cache):
    where, calls = cache
    fn = _fn()
    fast = compiled(fn)
    rng = np.random.default_rng(0)
    for _ in range(20):
        x, p = rng.normal(size=6) * 3, rng.normal(size=2)
        for a, c in zip(fn(x, p), fast(x, p), strict=True):
            assert np.array_equal(np.asarray(a), np.asarray(c))  # the same operations in the same order
    assert calls() == 1 and len(list(where.glob("probe-*.so"))) == 1
    again = compiled(fn)  # another process (or call) finds the library: no second compile
    assert calls() == 1 and float(again(np.ones(6), np.ones(2))[2]) == float(fn(np.ones(6), np.ones(2))[2])
    assert not list(where.glob("*.part"))  # never a half-written library left


def test_without_a_c_compiler_the_error_says_what_to_do(monkeypatch, tmp_path):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    monkeypatch.setenv(CC_ENV, "no-such-compiler-bistiff")
    with pytest.raises(CompilerMissing, match="C compiler .*mpc_compiled = false"):
        compiled(_fn())
    assert not list(tmp_path.iterdir())


def test_the_sqp_steps_are_the_same_compiled(cache):
    """A real-time iteration and a converged SQP re-solve from the 5 ms-shifted plan give the same iterate to
    the last bit with the KKT functions compiled."""
    _, r, rest, t = sim1_shifted(TINY)
    plain = {s: resolve(rest, r, TINY, elapsed=t, solver=s) for s in ("rti", "sqp")}
    tr = transcription(rest, TINY)  # the re-solves' NLP
    assert not kkt(tr).compiled
    fast = {s: resolve(rest, r, TINY, elapsed=t, solver=s, sqp=SqpOptions(compiled=True)) for s in ("rti", "sqp")}
    assert kkt(tr).compiled and cache[1]() == 2  # its two functions, compiled once each
    for s in ("rti", "sqp"):
        assert fast[s].iterations == plain[s].iterations and fast[s].status == plain[s].status
        assert fast[s].v_tcp == plain[s].v_tcp
        assert all(np.array_equal(a, c) for a, c in zip(fast[s].multipliers, plain[s].multipliers, strict=True))
    with pytest.raises(ValueError, match="compiled"):
        SqpOptions(compiled=1)


def test_the_mpc_compiled_plays_the_same_motion(cache):
    """``MpcOptions(compiled=True)``: the MPC's transcriptions (both stage counts) are compiled before the
    motion, and a perturbed plant's closed loop is the uncompiled one's to the last bit."""
    from bistiff.control.closed_loop import Loop
    from bistiff.control.lqr import plan_reference
    from bistiff.control.mpc import MpcController, run_mpc
    from bistiff.control.replan import MpcOptions, Replanner
    from bistiff.experiments.config import shipped
    from bistiff.robustness.spec import RELATIVE, Sample, plant_of

    exp = shipped("robustness")
    system = exp.bsa_system()
    problem = exp.problem(system)
    plan = solve(problem, TINY, exp.ipopt)
    ref = plan_reference(system, plan)
    rel = {k: ((-0.1 if k == "stiffness" else 0.0),) * system.n for k in RELATIVE}
    plant = plant_of(exp.chain, exp.actuator, Sample(0, rel, (0.0,) * system.nx, (0.0,)))
    a, c = (run_mpc(Replanner(problem, TINY, exp.ipopt, MpcOptions(compiled=f, solver="rti")), plan, ref,
                    Loop(plant=plant)) for f in (False, True))
    ctrl = MpcController(Replanner(problem, TINY, exp.ipopt, MpcOptions(compiled=True, solver="rti")), plan, ref)
    assert all(kkt(ctrl.replanner.transcription(k)).compiled for k in range(problem.n_stages)) and cache[1]() == 4
    assert a.final("v_tcp") == c.final("v_tcp") and a.meta["switched_at"] == c.meta["switched_at"]
    assert [s["iterations"] for s in a.meta["mpc"]] == [s["iterations"] for s in c.meta["mpc"]]
    assert np.array_equal(a.t, c.t) and all(np.array_equal(a[n], c[n]) for n in a.names)
    with pytest.raises(ValueError, match="compiled"):
        MpcOptions(compiled="yes")


def test_the_estimator_compiled_gives_the_same_estimates(cache):
    """``ErrorEstimator(compiled=True)``: its mapped one-step predictions compiled when built (one per mode), its
    Gauss-Newton steps on a perturbed plant's measured motion the uncompiled estimator's to the last bit."""
    import bistiff as b
    from bistiff.control.estimate import ErrorEstimator
    from bistiff.ocp import MaxTcpSpeed, OcpProblem
    from bistiff.robustness.spec import RELATIVE, Sample, plant_of

    system = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    plan = solve(OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA")), TINY)
    rel = {k: ((0.08, -0.05) if k in ("stiffness", "mass") else (0.0, 0.0)) for k in RELATIVE}
    t, X, modes = measured(system, plan, plant_of(system.chain_params, system.params,
                                                   Sample(0, rel, (0.0,) * system.nx, (0.0,))))
    unc = b.BsaSystem(system.chain_params, system.params, uncertain=True)
    a, c = (ErrorEstimator(unc, 1e-3, np.full(10, 0.05), compiled=f) for f in (False, True))
    c.build([st.mode for st in plan.stages])
    assert cache[1]() == 2
    for k in range(1, len(t)):
        if modes[k] == modes[k - 1]:
            for est in (a, c):
                est.add(X[k - 1], X[k], modes[k])
        if k % 40 == 0:
            assert np.array_equal(a.update(), c.update())
    assert np.abs(a.e).max() > 0.01 and cache[1]() == 2
