"""A dense convex QP whose gradient moves with a parameter known only later: solved ahead for a predicted active set.

The real-time iteration's QP, after condensing (``bistiff.ocp.rti``):

    min_x  1/2 x^T H x + (g0 + G d)^T x    s.t.  a^T x = r,  lo <= x <= hi,

with H positive definite and d the measured state's offset, known only in the feedback phase. ``prepare`` (before
d is known) guesses the active set (the bounds the linearisation point sits on: a plan's commands on their limits
stay there when it is shifted) and solves the equality-constrained QP on the free variables for every d at once:
x(d) = X0 + X_d d, the equality's multiplier nu(d) and the active bounds' multipliers mu(d), each affine in d
(one Cholesky factorisation of the free block). ``solve(d)`` evaluates them and checks the KKT conditions that
remain (the free variables within their bounds, the active bounds' multipliers of the right sign, both to
``tol``): when they hold, x(d) is the QP's solution (the QP is convex; nothing is approximated) and the feedback
is two matrix-vector products. When they do not, the QP goes to ``solver`` (CasADi's ``conic`` plugin, daqp by
default, built once and called through CasADi's function buffer on numpy's memory: no conversion). ``Solution``
says which path gave it (``predicted`` or ``solver``; ``failed`` when the solver failed: then no step, the
solver's status kept, never an exception in a controller's loop).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sla

__all__ = ["ParametricQp", "QpData", "Affine", "Solution"]


@dataclass(frozen=True)
class Solution:
    """A QP's solution: x, the equality's multiplier, the path that gave it and the solver's status."""

    x: np.ndarray
    nu: float
    path: str  # "predicted" (the active set guessed in the preparation held), "solver" or "failed" (no step)
    status: str


@dataclass(frozen=True)
class QpData:
    """One prepared QP (module docstring): its data and, when the guess allowed it, its affine solution in d.

    With its own work arrays, allocated here (``solve_into`` allocates none on the predicted path).
    """

    H: np.ndarray  # column-major (symmetric) memory as the solver reads it
    g0: np.ndarray
    G: np.ndarray
    r: np.ndarray  # (1,) the equality's right-hand side
    lo: np.ndarray
    hi: np.ndarray
    affine: Affine | None
    g: np.ndarray  # (nv,) the gradient at the last d (the solver's input, written by ``solve_into``)


@dataclass(frozen=True)
class Affine:
    """The solution on the guessed active set, affine in d, and its KKT check as bounds (module docstring).

    x(d) = X0 + X_d d must lie within ``x_lo`` .. ``x_hi`` (the free variables' bounds widened by the tolerance;
    infinite for the active ones); the active bounds' multipliers, signed so that they must be >= -tol,
    s(d) = S0 + S_d d.
    """

    X0: np.ndarray
    X_d: np.ndarray
    nu0: float
    nu_d: np.ndarray  # (nd,)
    S0: np.ndarray
    S_d: np.ndarray
    x_lo: np.ndarray
    x_hi: np.ndarray
    s: np.ndarray  # (n_active,) the signed multipliers at the last d
    work: np.ndarray  # (nv,) bool, scratch of the check
    work_s: np.ndarray  # (n_active,) bool
    s_floor: np.ndarray  # (n_active,) -tol


class ParametricQp:
    """The QP of ``nv`` variables with one equality row ``a`` (module docstring); ``tol``: the KKT check's."""

    def __init__(self, a: np.ndarray, *, solver: str = "daqp", tol: float = 1e-9):
        self.a, self.nv, self.tol = np.ascontiguousarray(a, float), int(np.size(a)), float(tol)
        self.solver = solver
        # a failed solve is a status, not an exception (a controller's loop must go on: ``solve``)
        opts = {"printLevel": "none"} if solver == "qpoases" else {}
        self.qp = ca.conic("rti_qp", solver, {"h": ca.Sparsity.dense(self.nv, self.nv),
                                              "a": ca.Sparsity.dense(1, self.nv)}, {**opts, "error_on_fail": False})
        self._buf, self._run = self.qp.buffer()
        self._in = {n: i for i, n in enumerate(self.qp.name_in())}
        # every input and output on numpy's memory (an interface may read or write any of them)
        self._fixed = {"a": self.a, "x0": np.zeros(self.nv), "lam_x0": np.zeros(self.nv), "lam_a0": np.zeros(1)}
        for name, arr in self._fixed.items():
            self._buf.set_arg(self._in[name], arr.data)
        self._out = {"x": np.empty(self.nv), "cost": np.empty(1), "lam_a": np.empty(1), "lam_x": np.empty(self.nv)}
        for i, n in enumerate(self.qp.name_out()):
            self._buf.set_res(i, self._out[n].data)
        self._bound: QpData | None = None  # the QP whose arrays the solver's inputs point at

    def prepare(self, H: np.ndarray, g0: np.ndarray, G: np.ndarray, r: float, lo: np.ndarray, hi: np.ndarray,
                lower: np.ndarray, upper: np.ndarray) -> QpData:
        """The QP's data and its solution for every d on the guessed active set (``lower``, ``upper``: masks)."""
        return QpData(H=np.asfortranarray(H).ravel(order="F"), g0=np.ascontiguousarray(g0), G=np.ascontiguousarray(G),
                      r=np.array([float(r)]), lo=np.ascontiguousarray(lo), hi=np.ascontiguousarray(hi),
                      affine=self._affine(H, g0, G, r, lo, hi, lower & ~upper, upper),
                      g=np.empty(self.nv))

    def _affine(self, H, g0, G, r, lo, hi, lower, upper) -> Affine | None:
        free = ~(lower | upper)
        a = self.a
        if not np.any(a[free]):
            return None  # the equality would bind the fixed variables alone: no guess
        xA = np.where(lower, lo, hi)[~free]
        H_FF, H_FA = H[np.ix_(free, free)], H[np.ix_(free, ~free)]
        fac = sla.cho_factor(H_FF)
        rhs = np.column_stack([-(g0[free] + H_FA @ xA), -G[free], a[free]])
        Y = sla.cho_solve(fac, rhs)  # H_FF^-1 [c, C_d, a_F]
        u = Y[:, -1]
        au = float(a[free] @ u)
        nu0 = (float(a[free] @ Y[:, 0]) - (r - float(a[~free] @ xA))) / au
        nu_d = (a[free] @ Y[:, 1:-1]) / au
        X0, X_d = np.zeros(self.nv), np.zeros((self.nv, G.shape[1]))
        X0[free], X0[~free] = Y[:, 0] - u * nu0, xA
        X_d[free] = Y[:, 1:-1] - np.outer(u, nu_d)
        # the active rows' stationarity residual H_A x + g_A + a_A nu, affine in d: >= 0 on a lower bound, <= 0 on
        # an upper one (signed: >= 0 both)
        sign = np.where(lower[~free], 1.0, -1.0)
        R0 = H[~free] @ X0 + g0[~free] + a[~free] * nu0
        R_d = H[~free] @ X_d + G[~free] + np.outer(a[~free], nu_d)
        tol = self.tol
        n_active = int((~free).sum())
        return Affine(X0=X0, X_d=np.ascontiguousarray(X_d), nu0=float(nu0), nu_d=np.ascontiguousarray(nu_d),
                      S0=sign * R0, S_d=np.ascontiguousarray(sign[:, None] * R_d),
                      x_lo=np.where(free, lo - tol, -np.inf), x_hi=np.where(free, hi + tol, np.inf),
                      s=np.empty(n_active), work=np.empty(self.nv, bool), work_s=np.empty(n_active, bool),
                      s_floor=np.full(n_active, -tol))

    def solve(self, data: QpData, d: np.ndarray, *, predicted: bool = True) -> Solution:
        """The QP at the parameter ``d`` (module docstring): the predicted solution if its KKT check holds.

        ``predicted = False``: the solver's, the guess not tried (to compare the two). The solution is a copy
        (``solve_into`` leaves it in ``data``'s arrays).
        """
        x, nu = np.empty(self.nv), np.empty(1)
        path, status = self.solve_into(data, d, x, nu, predicted=predicted)
        return Solution(x, float(nu[0]), path, status)

    def solve_into(self, data: QpData, d: np.ndarray, x: np.ndarray, nu: np.ndarray, *,
                   predicted: bool = True) -> tuple[str, str]:
        """``solve`` into ``x`` (nv,) and ``nu`` (1,): (path, status); no array allocated on the predicted path."""
        aff = data.affine
        if predicted and aff is not None:  # np.dot and the ufuncs into given arrays: nothing allocated
            np.add(np.dot(aff.X_d, d, out=x), aff.X0, out=x)
            np.add(np.dot(aff.S_d, d, out=aff.s), aff.S0, out=aff.s)
            if not (np.count_nonzero(np.less(x, aff.x_lo, out=aff.work)) or
                    np.count_nonzero(np.greater(x, aff.x_hi, out=aff.work)) or
                    np.count_nonzero(np.less(aff.s, aff.s_floor, out=aff.work_s))):
                nu[0] = aff.nu0 + np.dot(aff.nu_d, d)  # (a broadcast or a (1, n) product would allocate)
                return "predicted", "solved (predicted active set)"
        np.add(np.dot(data.G, d, out=data.g), data.g0, out=data.g)
        if self._bound is not data:  # the solver reads this QP's arrays in place (set once per prepared QP)
            for name, arr in (("h", data.H), ("g", data.g), ("lba", data.r), ("uba", data.r), ("lbx", data.lo),
                              ("ubx", data.hi)):
                self._buf.set_arg(self._in[name], arr.data)
            self._bound = data
        self._run()
        stats = self._buf.stats()
        status = stats.get("return_status", "solved" if stats.get("success", True) else "failed")
        if not stats.get("success", True) or not np.all(np.isfinite(self._out["x"])):
            # no step (the linearisation point, the plan shifted, stays the plan), the solver's status said
            x[:] = 0.0
            nu[:] = 0.0
            return "failed", f"{self.solver}: {status}"
        np.copyto(x, self._out["x"])
        np.copyto(nu, self._out["lam_a"])
        return "solver", f"{self.solver}: {status}"
