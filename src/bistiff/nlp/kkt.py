"""The KKT function and fixed sparsity pattern of a CasADi NLP, with its QDLDL factor (``bistiff.nlp.sqp``).

``kkt(problem)`` builds once per problem (kept weakly with it): a cheap ``check`` function (the objective's and
the Lagrangian's gradients, the rows), the ``values`` of the KKT matrix's upper triangle (the Hessian of the
Lagrangian and J') on a pattern with the full diagonal, and the factor whose ordering and symbolic part are
made on that pattern at once.
"""

from __future__ import annotations

import weakref
from typing import Any, Protocol

import casadi as ca
import numpy as np
import scipy.sparse as ssp

import bistiff.budget as budget

__all__ = ["HasNlp", "Kkt", "Symmetric", "Buffered", "kkt", "prepare", "DELTA_W"]

DELTA_W = (1e-9, 1e-6, 1e-4, 1e-2, 1.0, 1e2)  # the Hessian's regularisations, tried in turn until the inertia is right


class HasNlp(Protocol):
    """What the SQP reads of a problem (a ``bistiff.ocp`` transcription has both).

    CasADi's NLP dict (x, p, f, g) and whether to expand it to SX. Its KKT function and factor are kept with it
    (weakly).
    """

    nlp: dict
    expand: bool


class Buffered:
    """A CasADi function evaluated into numpy arrays through its function buffer (no DM conversions)."""

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self.args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._buffer, self._eval = fn.buffer()
        for i, a in enumerate(self.args):
            self._buffer.set_arg(i, a.data)
        for i, a in enumerate(self.outs):
            self._buffer.set_res(i, a.data)

    def __call__(self, *args: np.ndarray) -> tuple[np.ndarray, ...]:
        """The outputs' nonzeros (copies) at these inputs' nonzeros."""
        for a, v in zip(self.args, args, strict=True):
            a[:] = v
        self._eval()
        return tuple(o.copy() for o in self.outs)


class Symmetric:
    """The full symmetric matrix of an upper triangle's values on the KKT pattern (one csc, values replaced)."""

    def __init__(self, rows: np.ndarray, cols: np.ndarray, size: int):
        off = np.flatnonzero(rows != cols)
        self.source = np.r_[np.arange(rows.size), off]  # full entry -> upper entry
        full = ssp.csc_matrix((np.arange(self.source.size, dtype=float), (np.r_[rows, cols[off]],
                               np.r_[cols, rows[off]])), shape=(size, size))
        self.order = full.data.astype(np.int64)  # csc position -> entry, as built
        self.matrix = full

    def set(self, upper: np.ndarray) -> Symmetric:
        """The matrix of these upper-triangle values (in place)."""
        self.matrix.data[:] = upper[self.source[self.order]]
        return self

    def dot(self, v: np.ndarray) -> np.ndarray:
        """The matrix times ``v``."""
        return self.matrix @ v


class Kkt:
    """A transcription's KKT function and fixed pattern (upper triangle, full diagonal) with its QDLDL factor.

    ``check`` (w, p, lam_g) -> (grad f, g, f, grad of the Lagrangian), cheap; ``values`` (w, p, lam_g) -> the KKT
    matrix's upper-triangle nonzeros (the Hessian of the Lagrangian and J'), only where a step is taken.
    """

    def __init__(self, tr: HasNlp):
        nlp = tr.nlp
        w, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        lam = type(w).sym("lam_g", g.shape[0])
        self.n, self.m = w.shape[0], g.shape[0]
        lag = f + ca.dot(lam, g)
        H = ca.hessian(lag, w)[0]
        J = ca.jacobian(g, w)
        zero = type(w)
        K = ca.triu(ca.blockcat([[H, J.T], [zero(self.m, self.n), zero(self.m, self.m)]]))
        sp = K.sparsity() + ca.Sparsity.diag(self.n + self.m)
        K = ca.project(K, sp)
        fns = (ca.Function("kkt_check", [w, p, lam], [ca.gradient(f, w), g, f, ca.gradient(lag, w)]),
               ca.Function("kkt", [w, p, lam], [K.nz[:]]))
        self.check, self.values = (Buffered(fn.expand() if tr.expand else fn) for fn in fns)
        self.indices = np.asarray(sp.row(), np.int32)
        self.indptr = np.asarray(sp.colind(), np.int32)
        self.rows = self.indices.astype(np.int64)
        self.cols = np.repeat(np.arange(self.n + self.m), np.diff(self.indptr))
        self.diag = np.flatnonzero(self.rows == self.cols)  # the position of each diagonal entry, in order
        self.upper = ssp.csc_matrix((np.zeros(self.rows.size), self.indices, self.indptr),
                                    shape=(self.n + self.m,) * 2)
        self.sym_k = Symmetric(self.rows, self.cols, self.n + self.m)
        self._compiled: tuple[Buffered, Buffered] | None = None  # check and values as machine code (``functions``)
        self.factor: Any = None  # qdldl.Solver, made at the first factorisation (its ordering and symbolic part)
        self.dw = DELTA_W[0]  # the last regularisation that gave the right inertia: where the next step starts

    @property
    def compiled(self) -> bool:
        """Whether ``check`` and ``values`` have been compiled (``functions(compiled=True)``)."""
        return self._compiled is not None

    def functions(self, compiled: bool = False) -> tuple[Buffered, Buffered]:
        """(check, values): CasADi's, or ``compiled`` as machine code (``bistiff.nlp.compiled``; the same values).

        The machine code is made at the first call that asks for it, and kept.
        """
        if not compiled:
            return self.check, self.values
        if self._compiled is None:
            from bistiff.nlp.compiled import compiled as machine_code

            with budget.phase("compiling the KKT functions"):
                c, v = (Buffered(machine_code(b.fn)) for b in (self.check, self.values))
            self._compiled = (c, v)
        return self._compiled

    def factorise(self, data: np.ndarray) -> np.ndarray:
        """Factorise the upper triangle ``data``; the pivots (QDLDL's D), to count the inertia."""
        import qdldl

        self.upper.data[:] = data
        if self.factor is None:
            self.factor = qdldl.Solver(self.upper, upper=True)
        else:
            self.factor.update(self.upper, upper=True)
        return self.factor.factors()[1]


_CACHE: weakref.WeakKeyDictionary[HasNlp, Kkt] = weakref.WeakKeyDictionary()


def kkt(tr: HasNlp) -> Kkt:
    """``tr``'s KKT function, pattern and factor, built at the first call and kept with ``tr``."""
    if tr not in _CACHE:
        with budget.phase("building the NLP"):
            k = Kkt(tr)
            unit = np.zeros(k.rows.size)  # the ordering and symbolic factorisation, on a matrix of the pattern
            unit[k.diag] = np.r_[np.ones(k.n), -np.ones(k.m)]
            k.factorise(unit)
            _CACHE[tr] = k
    return _CACHE[tr]


def prepare(tr: HasNlp, compiled: bool = False) -> None:
    """Build ``tr``'s KKT function and factor before the first solve (an MPC builds its solvers before it runs).

    ``compiled``: compile its functions too (``Kkt.functions``).
    """
    kkt(tr).functions(compiled)
