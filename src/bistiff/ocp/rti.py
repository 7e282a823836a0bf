"""The real-time iteration on the multiple-shooting NLP: a convex QP per step, prepared before the measurement.

One step of a Newton-type method on ``bistiff.ocp.shooting``'s NLP (variables w = durations, nodes, commands;
parameters x0, t_f), split as the real-time iteration splits it:

- ``prepare(w, lam, t_f)``, before the measurement: the Lagrangian's exact Hessian, the constraints' Jacobian and
  the gradient at the linearisation point (one CasADi function, built once); the nodes y condensed out of the QP
  through the sparse LU of the node rows' Jacobian J_y (``scipy.sparse.linalg.splu``): delta y = M delta v + m0 +
  m_x delta x0, with v = durations and commands (what the robot is given); the condensed Hessian convexified
  (its eigenvalues floored at ``floor`` times the largest magnitude: the exact Hessian of -v_TCP^2 and of the
  dynamics is indefinite) and the QP's gradient written as g0 + G_x delta x0;
- ``feedback(x_measured)``, after it: delta x0 = x_measured - z0, the gradient and the state rows' bounds moved
  by it, one dense QP solve (``solver``: CasADi's ``conic`` plugin, daqp by default; built once in the
  constructor, nothing rebuilt per step), the command: ``Step`` (the new iterate and multipliers computed when
  asked for, after the command is out).

The QP's v-block Hessian correction C (the convexification) is the full QP's: the condensed QP is exactly the
sparse QP with Hessian H + diag(0, C) (tested against a dense KKT solve of that QP).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from bistiff.ocp.shooting import Shooting

__all__ = ["RealTimeIteration", "Prepared", "Step"]


@dataclass(frozen=True)
class Prepared:
    """A step's preparation: the linearisation point and the condensed QP (module docstring)."""

    w: np.ndarray
    lam: np.ndarray
    t_f: float
    H: np.ndarray  # (nv, nv) convexified condensed Hessian
    C: np.ndarray  # (nv, nv) its correction (what the convexification added)
    g0: np.ndarray  # (nv,) the gradient at delta x0 = 0
    G_x: np.ndarray  # (nv, nz) its change per delta x0
    M: np.ndarray  # (ny, nv) the nodes' change per delta v
    m0: np.ndarray  # (ny,)
    m_x: np.ndarray  # (ny, nz)
    a_sum: np.ndarray  # (nv,) the horizon row (sum of durations)
    r_sum: float  # its right-hand side in delta v
    lo: np.ndarray  # (nv,) bounds of delta v
    hi: np.ndarray
    rhs: tuple  # what the multipliers' update needs: (lu, grad_y, H_yy, H_yv)
    H_dm: ca.DM  # H and the horizon row as CasADi's matrices (converted here, not in the feedback phase)
    a_dm: ca.DM


class Step:
    """A step's result: the command to apply now and the QP's status.

    The new iterate ``w`` and multipliers ``lam`` are computed when first asked for (after the command is out: not
    in the feedback phase).
    """

    def __init__(self, prep: Prepared, rti: RealTimeIteration, dv: np.ndarray, dx0: np.ndarray, lam_sum: float,
                 status: str):
        self.prep, self._rti, self.dv, self.dx0, self.lam_sum, self.status = prep, rti, dv, dx0, lam_sum, status
        self.command = prep.w[rti.v][rti.u0] + dv[rti.u0]

    @cached_property
    def dy(self) -> np.ndarray:
        """The nodes' step."""
        return self.prep.M @ self.dv + self.prep.m0 + self.prep.m_x @ self.dx0

    @cached_property
    def w(self) -> np.ndarray:
        """The new iterate."""
        w = self.prep.w.copy()
        w[self._rti.v] += self.dv
        w[self._rti.y] += self.dy
        return w

    @cached_property
    def lam(self) -> np.ndarray:
        """The new multipliers of the constraints (the full QP's, from its stationarity in the nodes)."""
        lu, g_y, H_yy, H_yv = self.prep.rhs
        lam = np.empty(self._rti.ng)
        lam[self._rti.rows_y] = -lu.solve(g_y + H_yy @ self.dy + H_yv @ self.dv, trans="T")
        lam[self._rti.ng - 1] = self.lam_sum
        return lam


def _csc(dm: ca.DM) -> sp.csc_matrix:
    """A CasADi matrix as scipy's, from its nonzeros (CasADi's own dense conversion is the slow part)."""
    colind, row = dm.sparsity().get_ccs()
    return sp.csc_matrix((np.array(dm.nonzeros()), np.array(row), np.array(colind)), shape=dm.shape)


class RealTimeIteration:
    """The real-time iteration on ``shooting``'s NLP (module docstring).

    ``floor``: the convexified Hessian's smallest eigenvalue, relative to its largest magnitude; ``solver``: the
    conic plugin of the dense QP (``qpoases``, ``daqp``, ...); ``duration_step``: a trust region on the stage
    durations (s per step; a re-plan moves a switch by at most this).
    """

    def __init__(self, shooting: Shooting, *, floor: float = 1e-6, solver: str = "daqp",
                 duration_step: float = 0.005):
        self.ms, self.floor, self.duration_step = shooting, float(floor), float(duration_step)
        nlp = shooting.nlp
        w, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        y, v = shooting.y, shooting.v
        lam = ca.MX.sym("lam", g.numel())
        lag = f + ca.dot(lam, g)
        gy, gv = ca.gradient(lag, y), ca.gradient(lag, v)
        rows = ca.Slice(0, int(g.numel()) - 1)
        # the blocks the condensing needs, each as its own output: no sparse indexing in Python
        self.data = ca.Function("rti_data", [w, lam, p], [
            ca.jacobian(gy, y), ca.jacobian(gy, v), ca.jacobian(gv, v), ca.gradient(f, y), ca.gradient(f, v),
            ca.jacobian(g[rows], y), ca.jacobian(g[rows], v), ca.jacobian(g[-1], v), g]).expand()
        S = shooting.problem.n_stages
        self.nw, self.nz, self.ng = int(w.numel()), shooting.nz, int(g.numel())
        ny = shooting.nz * sum(n + 1 for n in shooting.intervals)
        self.y = np.arange(S, S + ny)  # the nodes, after the durations
        self.v = np.concatenate([np.arange(S), np.arange(S + ny, self.nw)])  # durations, then commands
        self.rows_y = np.arange(self.ng - 1)  # every row but the horizon's: square in the nodes
        self.u0 = np.arange(S, S + shooting.nu)  # the first commands in v (after the durations)
        nv = self.v.size
        self.lo_w, self.hi_w = shooting.bounds()
        self.qp = ca.conic("rti_qp", solver, {"h": ca.Sparsity.dense(nv, nv), "a": ca.Sparsity.dense(1, nv)},
                           {"printLevel": "none"} if solver == "qpoases" else {})

    def prepare(self, w: np.ndarray, lam: np.ndarray, t_f: float) -> Prepared:
        """The condensed, convexified QP at ``(w, lam)`` for the horizon ``t_f`` (module docstring)."""
        ms, v = self.ms, self.v
        z0 = w[self.y[:self.nz]]
        out = self.data(w, lam, ms.parameters(z0, t_f))
        H_yy, Jy = (_csc(out[k]) for k in (0, 5))
        H_yv, H_vv, Jv, a_sum = (_csc(out[k]).toarray() for k in (1, 2, 6, 7))
        g_y, g_v, g = (out[k].full().ravel() for k in (3, 4, 8))
        lu = splu(Jy, permc_spec="NATURAL")  # block bidiagonal in this order: no fill-in
        M = -lu.solve(Jv)
        m0 = -lu.solve(g[self.rows_y])
        E = np.zeros((self.rows_y.size, self.nz))
        E[:self.nz] = np.eye(self.nz)  # the start rows z0 - x0: d g / d x0 = -I
        m_x = lu.solve(E)
        HyyM = H_yy @ M
        Hc = M.T @ HyyM + M.T @ H_yv + H_yv.T @ M + H_vv
        Hc = 0.5 * (Hc + Hc.T)
        eig, vec = np.linalg.eigh(Hc)
        low = self.floor * max(float(np.abs(eig).max()), 1e-12)
        C = (vec * (np.maximum(eig, low) - eig)) @ vec.T
        lo, hi = self.lo_w[v] - w[v], self.hi_w[v] - w[v]
        S = ms.problem.n_stages  # a trust region on the durations: a step moves a switch by duration_step at most
        lo[:S], hi[:S] = np.maximum(lo[:S], -self.duration_step), np.minimum(hi[:S], self.duration_step)
        g0 = M.T @ (g_y + H_yy @ m0) + g_v + H_yv.T @ m0
        G_x = M.T @ (H_yy @ m_x) + H_yv.T @ m_x
        return Prepared(w=w, lam=lam, t_f=t_f, H=Hc + C, C=C, g0=g0, G_x=G_x, M=M, m0=m0, m_x=m_x,
                        a_sum=a_sum.ravel(),
                        r_sum=-float(g[self.ng - 1]), lo=lo, hi=hi,
                        rhs=(lu, g_y, H_yy, H_yv), H_dm=ca.DM(Hc + C), a_dm=ca.DM(a_sum.reshape(1, -1)))

    def feedback(self, prep: Prepared, x_measured: np.ndarray) -> Step:
        """The QP of ``prep`` at the measured state: the step, the command to apply now (module docstring)."""
        dx0 = np.asarray(x_measured, float) - prep.w[self.y[:self.nz]]
        sol = self.qp(h=prep.H_dm, g=prep.g0 + prep.G_x @ dx0, a=prep.a_dm, lba=prep.r_sum, uba=prep.r_sum,
                      lbx=prep.lo, ubx=prep.hi)
        status = str(self.qp.stats().get("return_status", "solved"))
        return Step(prep, self, sol["x"].full().ravel(), dx0, float(sol["lam_a"]), status)
