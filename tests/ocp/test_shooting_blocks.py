"""The shooting NLP's blocks (``bistiff.ocp.shooting_blocks``) are the NLP's own derivatives: assembled, the
constraints' Jacobian and the Lagrangian's Hessian of the whole NLP, at random points and multipliers."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bistiff.experiments.config import shipped
from bistiff.ocp.rti import RealTimeIteration
from bistiff.ocp.shooting import Shooting


@pytest.fixture(scope="module")
def small():
    """Simulation 1's problem on 4 + 2 intervals, its iteration and the NLP's dense derivatives."""
    problem = shipped("sim1").problem()
    ms = Shooting(problem, (4, 2), substeps=2)
    rti = RealTimeIteration(ms)
    w, p, f, g = ms.nlp["x"], ms.nlp["p"], ms.nlp["f"], ms.nlp["g"]
    lam = ca.MX.sym("lam", g.numel())
    fn = ca.Function("d", [w, lam, p], [g, ca.jacobian(g, w), ca.hessian(f + ca.dot(lam, g), w)[0]]).expand()
    return problem, ms, rti, fn


def _assembled(rti, blk):
    """The Jacobian's transition blocks and the Hessian, assembled from the blocks in the NLP's variables."""
    nz, nu = rti.nz, rti.ms.nu
    H = np.zeros((rti.nw, rti.nw))
    node = rti.y.reshape(-1, nz)  # each node's variables
    for k, b in enumerate(rti.src):
        idx = np.r_[node[b], rti.v[rti.ucol[k] + np.arange(nu)], [rti.v[rti.tcol[k]]]]
        H[np.ix_(idx, idx)] += blk.H_int[k]
    for s, e in enumerate(rti.ends):
        H[np.ix_(node[e], node[e])] += blk.H_end[s]
    return H, node


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_the_blocks_are_the_nlps_derivatives(small, seed):
    problem, ms, rti, fn = small
    rng = np.random.default_rng(seed)
    U = [rng.uniform(-2, 2, (2, n)) for n in ms.intervals]
    w = ms.rollout(problem.system.rest_state(), rng.uniform(0.03, 0.17, 2), U)
    w[rti.y] += rng.normal(0.0, 0.01, rti.y.size)  # off the dynamics: residuals in every row
    lam = rng.normal(0.0, 1.0, rti.ng)
    g, J, H = (np.asarray(o.full()) for o in fn(w, lam, ms.parameters(w[rti.y[:rti.nz]])))
    g = g.ravel()
    blk = rti.blocks.evaluate(w, lam)
    H_blocks, node = _assembled(rti, blk)
    assert np.abs(H_blocks - H).max() <= 1e-8 * max(1.0, np.abs(H).max())
    nz, nu = rti.nz, ms.nu
    for b in range(rti.blocks.Ny - 1):
        rows = np.arange(nz * (b + 1), nz * (b + 2))  # the row block that gives node b + 1
        assert np.abs(blk.res[b] - g[rows]).max() < 1e-12
        assert np.abs(blk.PhiT[b].T + J[np.ix_(rows, node[b])]).max() < 1e-9  # g = z_{b+1} - F(z_b, ...)
    for k, b in enumerate(rti.src):
        rows = np.arange(nz * (b + 1), nz * (b + 2))
        assert np.abs(blk.BT[k].T + J[np.ix_(rows, rti.v[rti.ucol[k] + np.arange(nu)])]).max() < 1e-9
        assert np.abs(blk.c[k] + J[rows, rti.v[rti.tcol[k]]]).max() < 1e-9
