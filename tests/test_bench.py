"""The benchmark code's own structure (no timing is asserted anywhere): the fatrop row reorders bistiff's NLP."""

import numpy as np
import pytest

import bistiff as b


def test_fatrop_row_solves_bistiffs_own_nlp_reordered():
    """``benchmarks.ocp_bench.fatrop_vsa`` hands fatrop the transcription's NLP with the variables and rows
    permuted stage by stage; fatrop accepts the structure, converges, and its optimum satisfies bistiff's
    (unpermuted) constraints, so the reorder tracks the transcription's layout."""
    import importlib

    from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem

    ob = pytest.importorskip("benchmarks.ocp_bench")
    vsa = b.VsaSystem(b.paper_chain(), b.paper_vsa())
    r = ob.fatrop_vsa(vsa, 8, 1)
    assert r["status"] == "fatrop converged" and r["iterations"] > 0
    assert r["max_violation"] < 1e-6  # bistiff's own rows, in bistiff's order, at fatrop's solution
    S = importlib.import_module("bistiff.ocp.solve")
    pr = OcpProblem(system=vsa, t_f=0.2, objective=MaxTcpSpeed(), modes=(None,))
    ipopt = S.run(S.transcription(pr, Collocation(intervals=8)), b.ocp.IpoptOptions(), pr,
                  S.rollout_guess(S.transcription(pr, Collocation(intervals=8)), pr, (0.2,)))
    # a local optimum of the same problem: not faster than what Ipopt finds by more than the grid's spread
    assert 0.9 * np.sqrt(-ipopt.f) < r["v_tcp"] < 1.1 * np.sqrt(-ipopt.f)
