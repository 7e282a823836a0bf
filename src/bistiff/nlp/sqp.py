"""A structure-keeping SQP for warm re-solves: Newton steps on one factorised KKT pattern.

An Ipopt call analyses the structure of its KKT matrix anew every time (MUMPS' symbolic factorisation: half of a
warm re-solve, docs/benchmarks.md), though a model-predictive step or a sweep's next point never changes it.
``solve_sqp`` keeps it: exact-Hessian SQP steps on a transcription's NLP, each the Newton step of the KKT
conditions, with the active set of the variable bounds and of the inequality rows found by a primal-dual
active-set loop, all on one fixed sparsity pattern (QDLDL: its ordering and symbolic factorisation made once
per transcription, a numeric refactorisation per active set, kept with the transcription).

Notation: w the decision vector (n), g(w) its rows (m), lam_g, lam_x CasADi's multipliers (positive at an upper
bound, negative at a lower one), H the Hessian of f + lam_g' g, J = dg/dw. A step solves

    [H + d_w I   J'     ] [dw ]   [-grad f]      with the active bounds' dw_i = bound - w_i (their rows and
    [J          -d_c I  ] [lam] = [ rhs   ]      columns replaced by the identity) and the inactive rows'
                                                  lam_i = 0 (likewise), so the pattern never changes.

The regularisations d_w (``DELTA_W``, raised while the inertia is wrong, as Ipopt does: the factor must have m
negative pivots; a call starts from the last one that worked, one level lower when it was above 1e-6) and
d_c = ``DELTA_C`` keep it factorisable where the NLP is degenerate (e.g. a decoupled motor's command, which
moves nothing); iterative refinement against the unregularised matrix (until its residual is ``REFINED`` of the
right-hand side; the best of its steps) removes their effect on the step and QDLDL's error (it does not
pivot). Steps are full (no line search): the start is a neighbouring solution, which the MPC's and the sweeps'
problems have; ``bistiff.ocp.warm.resolve`` falls back to a warm Ipopt call where the SQP fails. It stops
when the rows are met to ``tol`` and the Lagrangian's gradient (scaled as Ipopt scales it, by the multipliers'
mean over 100) is below ``tol``; statuses as Ipopt names them
(``Solve_Succeeded``, ``Maximum_Iterations_Exceeded``), or ``Diverging_Iterates`` / ``Factorization_Failed`` /
``Active_Set_Not_Settled`` (the QP's active sets cycled or stayed dependent); with ``real_time``, the iterate
after its steps is ``Real_Time_Iteration``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import bistiff.budget as budget
from bistiff.nlp.attempt import Attempt
from bistiff.nlp.kkt import DELTA_W, HasNlp, Kkt, kkt, prepare

__all__ = ["SqpOptions", "QpStep", "QpFailed", "HasNlp", "solve_sqp", "prepare", "SQP_STATUSES", "REAL_TIME", "CAPPED",
           "DELTA_C"]

REFINED = 1e-11  # iterative refinement stops at this residual, relative to the right-hand side's largest entry
DEPENDENT = 1e-6  # a KKT system left with this residual (relative) has a dependent active set
DELTA_C = 1e-9  # the rows' regularisation (a degenerate row, e.g. one of pinned variables only, stays solvable)
REAL_TIME = "Real_Time_Iteration"  # the iterate after a real-time iteration's steps (``SqpOptions.real_time``)
CAPPED = "Maximum_Iterations_Exceeded"  # stopped by ``max_iter`` (not converged, not failed otherwise)
SQP_STATUSES = ("Solve_Succeeded", CAPPED, "Diverging_Iterates", "Factorization_Failed", "Active_Set_Not_Settled",
                REAL_TIME)


@dataclass(frozen=True, kw_only=True)
class SqpOptions:
    """How the SQP steps.

    ``max_iter`` SQP steps at most; ``tol`` on the rows and the scaled stationarity (Ipopt's ``tol``);
    ``real_time``: the iterate after ``max_iter`` steps is reported as ``REAL_TIME`` (not converged, but what a
    real-time iteration scheme applies); ``max_active``: active-set changes per step at most; ``refine``:
    iterative-refinement steps per solve at most (QDLDL does not pivot: its solves of an ill-conditioned KKT
    matrix need them); ``compiled``: the KKT functions compiled to machine code (``bistiff.nlp.compiled``: the
    same steps, faster; the first solve on a transcription compiles them, once per machine).
    """

    max_iter: int = 20
    real_time: bool = False  # a real-time iteration: after max_iter steps the iterate is ``REAL_TIME``, not a failure
    tol: float = 1e-8
    max_active: int = 25
    refine: int = 30
    compiled: bool = False

    def __post_init__(self) -> None:
        for name in ("max_iter", "max_active"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"sqp {name} = {v!r}: must be an integer >= 1")
        for name in ("real_time", "compiled"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"sqp {name} = {getattr(self, name)!r}: must be true or false")
        if isinstance(self.refine, bool) or not isinstance(self.refine, int) or self.refine < 0:
            raise ValueError(f"sqp refine = {self.refine!r}: must be an integer >= 0")
        if not (isinstance(self.tol, (int, float)) and self.tol > 0):
            raise ValueError(f"sqp tol = {self.tol!r}: must be > 0")


@dataclass(frozen=True)
class QpStep:
    """One SQP step's QP solved: the primal step, the multipliers, the active sets it settled on, the d_w used."""

    step: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    var: np.ndarray
    row: np.ndarray
    dw: float


class QpFailed(Exception):
    """No step from this QP: ``status`` says why (``Factorization_Failed``, ``Active_Set_Not_Settled``)."""

    def __init__(self, status: str):
        super().__init__(status)
        self.status = status


class _Qp:
    """One SQP step's QP, solved by primal-dual active sets on the fixed pattern."""

    def __init__(self, kkt: Kkt, data: np.ndarray, grad: np.ndarray, w: np.ndarray, g: np.ndarray,
                 bounds: tuple[np.ndarray, ...], opts: SqpOptions):
        self.k, self.data, self.grad, self.w, self.g, self.opts = kkt, data, grad, w, g, opts
        self.lbw, self.ubw, self.lbg, self.ubg = bounds
        self.K = kkt.sym_k.set(data)

    def solve(self, var: np.ndarray, row: np.ndarray, dw0: float) -> QpStep:
        """The QP's step from active sets ``var`` / ``row``; ``QpFailed`` with the status when there is none.

        -1 at the lower bound, +1 at the upper, 0 inactive; 2 a pinned variable or an equality row. All the
        changes at once (primal-dual active sets); once a set repeats or is dependent (its KKT system cannot be
        met: more active rows than a direction allows), one change at a time: an addition that makes the set
        dependent stays while the weakest multiplier's bound or row leaves, and if that does not help it is
        undone and not tried again. ``Factorization_Failed`` or ``Active_Set_Not_Settled`` when no step is found.
        """
        seen: set[bytes] = set()
        single, last, lam_last = False, None, np.zeros(self.k.n + self.k.m)
        blocked, swapped = np.zeros(self.k.n + self.k.m, bool), np.zeros(self.k.n + self.k.m, bool)
        for _ in range(self.opts.max_active):
            out = self._newton(var, row, dw0)
            if out is None:
                raise QpFailed("Factorization_Failed")
            step, lam_x, lam_g, dw0, met = out
            if not met and last is not None:  # a dependent active set
                added = np.r_[(var != 0) & (last[0] == 0), (row != 0) & (last[1] == 0)]
                before = np.r_[last[0], last[1]]
                weak = np.where(np.isin(before, (-1, 1)), np.abs(lam_last), np.inf)
                if single and not (added & swapped).any() and np.isfinite(weak).any():
                    # one addition made it dependent: it stays, the last set's weakest bound or row leaves
                    state = np.r_[var, row]
                    state[int(np.argmin(weak))] = 0
                    swapped |= added
                    var, row = state[:self.k.n], state[self.k.n:]
                    continue
                if single:  # swapped already: undone, and not tried again
                    blocked |= added
                var, row, last, single = last[0], last[1], None, True  # back to the last set, one change at a time
                continue
            lam_last = np.r_[lam_x, lam_g]
            seen.add(var.tobytes() + row.tobytes())
            var2, row2 = self._update(var, row, step, lam_x, lam_g, single, blocked)
            if np.array_equal(var2, var) and np.array_equal(row2, row):
                if not met:
                    raise QpFailed("Active_Set_Not_Settled")
                return QpStep(step[:self.k.n], lam_x, lam_g, var, row, dw0)
            if var2.tobytes() + row2.tobytes() in seen:
                single = True
                var2, row2 = self._update(var, row, step, lam_x, lam_g, single, blocked)
            last, var, row = (var, row), var2, row2
        raise QpFailed("Active_Set_Not_Settled")

    def _newton(self, var: np.ndarray, row: np.ndarray, dw0: float):
        k, n, m = self.k, self.k.n, self.k.m
        fixed = np.r_[var != 0, row == 0]  # a fixed variable's step, an inactive row's multiplier: given
        target = np.zeros(n + m)
        at = np.where(var < 0, self.lbw, self.ubw)
        target[:n][var != 0] = (at - self.w)[var != 0]
        rhs = np.r_[-self.grad, np.where(row > 0, self.ubg, self.lbg) - self.g]
        rhs -= self.K.dot(target)  # the given values' terms moved to the right
        rhs[fixed] = target[fixed]
        keep = ~fixed
        sign = np.r_[np.ones(n), -np.ones(m)]
        masked = self.data * (keep[k.rows] & keep[k.cols])
        masked[k.diag] += np.where(keep, 0.0, sign)
        for dw in [d for d in DELTA_W if d >= dw0]:
            reg = masked.copy()
            reg[k.diag] += np.where(keep, np.r_[np.full(n, dw), np.full(m, -DELTA_C)], 0.0)
            try:
                pivots = k.factorise(reg)
            except (RuntimeError, ValueError):
                continue
            if np.count_nonzero(pivots < 0) != m or not np.all(np.isfinite(pivots)):
                continue
            s, met = self._refined(keep, np.where(keep, 0.0, sign), rhs)
            if not np.all(np.isfinite(s)):
                continue
            z = -(self.K.dot(s)[:n] + self.grad)  # H dw + J' lam + grad f + z = 0
            lam_x = np.where(var != 0, z, 0.0)
            lam_g = np.where(row != 0, s[n:], 0.0)
            return s, lam_x, lam_g, dw, met
        return None

    def _refined(self, keep: np.ndarray, fixed: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, bool]:
        """The factor's solution of A s = rhs refined against A (the unregularised matrix), and whether it meets it.

        A: the KKT matrix with the rows and columns not kept replaced by the identity's (``fixed``: +1 for a
        variable's, -1 for a row's, 0 where kept), applied as keep (K (keep s)) + fixed s. The best of at most
        ``refine`` steps, stopping at a residual of ``REFINED`` of the right-hand side or when it grows tenfold;
        met: to ``DEPENDENT`` of the right-hand side (else the active set is dependent).
        """
        k = self.k

        def A(v: np.ndarray) -> np.ndarray:
            return np.where(keep, self.K.dot(np.where(keep, v, 0.0)), 0.0) + fixed * v

        s = k.factor.solve(rhs)
        res = rhs - A(s)
        size = REFINED * max(1.0, float(np.max(np.abs(rhs))))
        best, best_err = s, float(np.max(np.abs(res)))
        for _ in range(self.opts.refine):
            err = float(np.max(np.abs(res)))
            if not err > size or err > 10 * best_err:
                break
            s = s + k.factor.solve(res)
            res = rhs - A(s)
            if float(np.max(np.abs(res))) < best_err:
                best, best_err = s, float(np.max(np.abs(res)))
        return best, best_err <= DEPENDENT * max(1.0, float(np.max(np.abs(rhs))))

    def _update(self, var, row, step, lam_x, lam_g, single: bool, blocked: np.ndarray):
        """The next active sets: bounds and rows the step crosses join, multipliers of the wrong sign leave.

        ``single``: only the largest violation joins, or else the largest wrong multiplier leaves; ``blocked``
        (variables, then rows) never join.
        """
        n, tol = self.k.n, self.opts.tol
        w1 = self.w + step[:n]
        g1 = self.g + self.K.dot(np.r_[step[:n], np.zeros(self.k.m)])[n:]
        free_w, free_g = (var == 0) & ~blocked[:n], (row == 0) & ~blocked[n:]
        join = np.r_[np.where(free_w, np.maximum(self.lbw - w1, w1 - self.ubw), 0.0),
                     np.where(free_g, np.maximum(self.lbg - g1, g1 - self.ubg), 0.0)]
        side = np.r_[np.where(w1 < self.lbw, -1, 1), np.where(g1 < self.lbg, -1, 1)]
        wrong = np.r_[np.where(var == -1, lam_x, 0.0) - np.where(var == 1, lam_x, 0.0),
                      np.where(row == -1, lam_g, 0.0) - np.where(row == 1, lam_g, 0.0)]
        state = np.r_[var, row]
        if single:
            if np.max(join, initial=0.0) > tol:
                i = int(np.argmax(join))
                state[i] = side[i]
            elif np.max(wrong, initial=0.0) > tol:
                state[int(np.argmax(wrong))] = 0
        else:
            state[join > tol] = side[join > tol]
            state[wrong > tol] = 0
        return state[:n], state[n:]


def _active(lo: np.ndarray, hi: np.ndarray, x: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """The starting active set.

    2 where lo = hi, else the side whose multiplier is larger than the distance to its bound (-1 / +1: an
    interior point's multipliers are small, not zero, at the inactive bounds), else 0.
    """
    out = np.where((lam < 0) & (x - lo <= -lam), -1, np.where((lam > 0) & (hi - x <= lam), 1, 0))
    out[lo == hi] = 2
    return out


def solve_sqp(tr: HasNlp, w0: np.ndarray, p: np.ndarray, bounds: tuple[np.ndarray, ...],
              multipliers: tuple, options: SqpOptions | None = None) -> Attempt:
    """SQP steps from (w0, multipliers) on ``tr``'s NLP with ``bounds`` = (lbw, ubw, lbg, ubg) (module docstring).

    Returns the ``Attempt`` (``bistiff.nlp.attempt``) of the last iterate with its status (``SQP_STATUSES``), the
    parameters and the multipliers.
    """
    budget.check("solving")
    opts = SqpOptions() if options is None else options
    k = kkt(tr)
    check, values = k.functions(opts.compiled)
    lbw, ubw, lbg, ubg = (np.asarray(b, float) for b in bounds)
    w = np.clip(np.asarray(w0, float), lbw, ubw)
    lam_x, lam_g = (np.asarray(v, float).ravel() for v in multipliers)
    var, row = _active(lbw, ubw, w, lam_x), None
    p = np.asarray(p, float)
    t = time.perf_counter()
    level = DELTA_W.index(k.dw)
    dw = DELTA_W[level - 1] if level > 1 else k.dw
    status, first, it = CAPPED, None, 0
    while True:
        grad, g, fw, grad_lag = check(w, p, lam_g)
        f = float(fw[0])
        if row is None:
            row = _active(lbg, ubg, g, lam_g)
        primal = max(float(np.max(np.maximum(lbg - g, g - ubg), initial=0.0)),
                     float(np.max(np.maximum(lbw - w, w - ubw), initial=0.0)))
        scale = max(1.0, (np.abs(lam_g).sum() + np.abs(lam_x).sum()) / max(1, k.n + k.m) / 100.0)
        stat = grad_lag + lam_x
        error = max(primal, float(np.max(np.abs(stat))) / scale)
        first = error if first is None else first
        if not np.isfinite(error) or error > 1e6 * max(first, 1.0):
            status = "Diverging_Iterates"
            break
        if error <= opts.tol:
            status = "Solve_Succeeded"
            break
        if it >= opts.max_iter:
            status = REAL_TIME if opts.real_time else status
            break
        (data,) = values(w, p, lam_g)
        try:
            qp = _Qp(k, data, grad, w, g, (lbw, ubw, lbg, ubg), opts).solve(var, row, dw)
        except QpFailed as failed:
            status = failed.status
            break
        lam_x, lam_g, var, row, dw = qp.lam_x, qp.lam_g, qp.var, qp.row, qp.dw
        k.dw = dw
        w = np.clip(w + qp.step, lbw, ubw)
        it += 1
    return Attempt(w=w, p=p, f=f, status=status, iterations=it, wall=time.perf_counter() - t,
                   multipliers=(lam_x, lam_g))
