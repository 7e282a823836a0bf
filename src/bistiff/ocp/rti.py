"""The real-time iteration on the multiple-shooting NLP: a convex QP per step, prepared before the measurement.

One step of a Newton-type method on ``bistiff.ocp.shooting``'s NLP (variables w = durations, nodes, commands;
parameters x0, t_f), split as the real-time iteration splits it:

- ``prepare(w, lam, t_f)``, before the measurement: the NLP's blocks at the linearisation point, interval by
  interval (``bistiff.ocp.shooting_blocks``: each interval's integrator, its Jacobian and its Lagrangian Hessian,
  the jumps', the terminal cost's; compiled when asked and a C compiler is present), and the nodes y condensed
  out of the QP along the chain, node by node: delta y = M delta v + m0 + m_x delta x0, with v = durations and
  commands (what the robot is given), each node's row of (M, m0, m_x) the previous one's through the interval's
  A plus its B, c and residual. The condensed Hessian sum_k L_k^T H_k L_k (L_k the interval's local variables'
  sensitivities) is one matrix product over all intervals, then convexified (its eigenvalues floored at
  ``floor`` times the largest magnitude: the exact Hessian of -v_TCP^2 and of the dynamics is indefinite); the
  QP's gradient is written as g0 + G_x delta x0;
- ``feedback(x_measured)``, after it: delta x0 = x_measured - z0, the QP's solution prepared for the guessed active
  set evaluated there and checked (``bistiff.ocp.parametric_qp``), else one dense QP solve (``solver``: CasADi's
  ``conic`` plugin, daqp by default; built once in the constructor, nothing rebuilt per step), the command: ``Step``
  (the new iterate and multipliers computed when asked for, after the command is out: the multipliers by the
  backward recursion lam_b = r_b + A_b^T lam_{b+1} of the QP's stationarity in the nodes).

The QP's v-block Hessian correction C (the convexification) is the full QP's: the condensed QP is exactly the
sparse QP with Hessian H + diag(0, C) (tested against a dense KKT solve of that QP).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from bistiff.ocp.parametric_qp import ParametricQp, QpData
from bistiff.ocp.shooting import Shooting
from bistiff.ocp.shooting_blocks import Blocks, ShootingBlocks

__all__ = ["RealTimeIteration", "Prepared", "Step", "GUESS_TOL"]

GUESS_TOL = 1e-6  # a variable this close to a bound at the linearisation point is guessed on it (the check
# catches a wrong guess; an interior-point optimum sits some 1e-8 inside its bounds)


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
    P: np.ndarray  # (Ny, nz, nv + 1 + nz) per node its change per delta v, its constant, its change per delta x0
    lo: np.ndarray  # (nv,) bounds of delta v
    hi: np.ndarray
    r_sum: float  # the horizon row's right-hand side in delta v
    blocks: Blocks  # what the multipliers' update needs
    qp: QpData  # the QP prepared for the feedback (its solution on the guessed active set)
    z0: np.ndarray  # (nz,) the first node at the linearisation point
    u0: np.ndarray  # (nu,) its first commands
    dx0: np.ndarray  # (nz,) the feedback's measured offset (written by ``feedback``, as the three below)
    dv: np.ndarray  # (nv,) its step of the durations and commands
    nu: np.ndarray  # (1,) the horizon row's new multiplier
    command: np.ndarray  # (nu,) its command
    fed: np.ndarray  # (1,) how many feedbacks were made of this preparation

    @property
    def M(self) -> np.ndarray:
        """(ny, nv) the nodes' change per delta v."""
        return self.P[:, :, :self.H.shape[0]].reshape(-1, self.H.shape[0])

    @property
    def m0(self) -> np.ndarray:
        """(ny,) the nodes' change at delta v = 0, delta x0 = 0 (the residuals' correction)."""
        return self.P[:, :, self.H.shape[0]].ravel()

    @property
    def m_x(self) -> np.ndarray:
        """(ny, nz) the nodes' change per delta x0."""
        return self.P[:, :, self.H.shape[0] + 1:].reshape(self.P.shape[0] * self.P.shape[1], -1)


class Step:
    """A step's result: the command to apply now and the QP's status.

    The new iterate ``w`` and multipliers ``lam`` are computed when first asked for (after the command is out: not
    in the feedback phase).
    """

    def __init__(self, prep: Prepared, rti: RealTimeIteration, status: str, path: str = "solver"):
        self.prep, self._rti, self.status = prep, rti, status
        self.path = path  # "predicted" (the QP's solution prepared ahead held), "solver" or "failed" (no step)
        self._fed = int(prep.fed[0])

    def _fresh(self, arr: np.ndarray) -> np.ndarray:
        """One of the preparation's arrays the feedback wrote, while they still hold this step's."""
        if self.prep.fed[0] != self._fed:
            raise RuntimeError("this step's preparation was fed back again: its arrays hold the later step")
        return arr

    @property
    def dv(self) -> np.ndarray:
        """(nv,) the step of the durations and commands (the preparation's array: copy it to keep it)."""
        return self._fresh(self.prep.dv)

    @property
    def dx0(self) -> np.ndarray:
        """(nz,) the measured offset from the linearisation point."""
        return self._fresh(self.prep.dx0)

    @property
    def command(self) -> np.ndarray:
        """(nu,) the command to apply now."""
        return self._fresh(self.prep.command)

    @property
    def lam_sum(self) -> float:
        """The horizon row's new multiplier."""
        return float(self._fresh(self.prep.nu)[0])

    @cached_property
    def dY(self) -> np.ndarray:
        """(Ny, nz) the nodes' step, node by node."""
        P, nv = self.prep.P, self.dv.size
        return P[:, :, :nv] @ self.dv + P[:, :, nv] + P[:, :, nv + 1:] @ self.dx0

    @cached_property
    def dy(self) -> np.ndarray:
        """The nodes' step."""
        return self.dY.ravel()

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
        rti, blk, dY = self._rti, self.prep.blocks, self.dY
        nz, nu = rti.nz, rti.ms.nu
        xi = np.concatenate([dY[rti.src], self.dv[rti.ucol[:, None] + np.arange(nu)], self.dv[rti.tcol][:, None]],
                            axis=1)
        r = np.zeros_like(dY)
        np.add.at(r, rti.src, np.einsum("kij,kj->ki", blk.H_int[:, :nz, :], xi))
        r[rti.ends] += np.einsum("sij,sj->si", blk.H_end, dY[rti.ends])
        r[-1] += blk.grad_f
        r = -r
        lam_y = np.empty_like(r)
        lam_y[-1] = r[-1]
        for b in range(r.shape[0] - 2, -1, -1):
            lam_y[b] = r[b] + blk.PhiT[b] @ lam_y[b + 1]
        return np.concatenate([lam_y.ravel(), [self.lam_sum]])


class RealTimeIteration:
    """The real-time iteration on ``shooting``'s NLP (module docstring).

    ``floor``: the convexified Hessian's smallest eigenvalue, relative to its largest magnitude; ``solver``: the
    conic plugin of the dense QP (``qpoases``, ``daqp``, ...); ``duration_step``: a trust region on the stage
    durations (s per step; a re-plan moves a switch by at most this); ``compiled``: the blocks as machine code
    when a C compiler is present (``self.compiled`` says whether they are).
    """

    def __init__(self, shooting: Shooting, *, floor: float = 1e-6, solver: str = "daqp",
                 duration_step: float = 0.005, compiled: bool = False):
        self.ms, self.floor, self.duration_step = shooting, float(floor), float(duration_step)
        self.blocks = ShootingBlocks(shooting, compiled=compiled)
        self.compiled = self.blocks.compiled
        S, nz, nu = shooting.problem.n_stages, shooting.nz, shooting.nu
        self.nw, self.nz, self.ng = int(shooting.nlp["x"].numel()), nz, int(shooting.ng)
        K, Ny = self.blocks.K, self.blocks.Ny
        self.y = np.arange(S, S + nz * Ny)  # the nodes, after the durations
        self.v = np.concatenate([np.arange(S), np.arange(S + nz * Ny, self.nw)])  # durations, then commands
        self.u0 = slice(S, S + nu)  # the first commands in v (after the durations)
        nv = self.nv = self.v.size
        stage = np.repeat(np.arange(S), shooting.intervals)  # each interval's stage
        first = np.concatenate([[0], np.cumsum(np.asarray(shooting.intervals) + 1)[:-1]])  # each stage's first node
        self.src = first[stage] + np.concatenate([np.arange(n) for n in shooting.intervals])  # each interval's node
        self.ends = first + np.asarray(shooting.intervals)  # each stage's last node
        self.ucol, self.tcol = S + nu * np.arange(K), stage  # each interval's commands and duration in v
        self.ncol = nv + 1 + nz  # a node's sensitivity: to delta v, its constant, to delta x0
        self._L = np.zeros((K, nz + nu + 1, self.ncol))  # the intervals' local variables' sensitivities
        for i in range(nu):
            self._L[np.arange(K), nz + i, self.ucol + i] = 1.0
        self._L[np.arange(K), -1, self.tcol] = 1.0
        self.lo_w, self.hi_w = shooting.bounds()
        self.qp = ParametricQp(np.concatenate([np.ones(S), np.zeros(nv - S)]), solver=solver)  # the horizon row

    def _chain(self, blk: Blocks) -> np.ndarray:
        """Each node's sensitivities (Ny, nz, ncol) along the chain (module docstring)."""
        nz, nv = self.nz, self.nv
        P = np.zeros((self.blocks.Ny, nz, self.ncol))
        P[0, :, nv + 1:] = np.eye(nz)  # the start row z0 - x0 (zero at the linearisation point)
        D = np.zeros((self.blocks.Ny - 1, nz, self.ncol))
        trans = self.src  # the transitions of the intervals start at their nodes
        for i in range(self.ms.nu):
            D[trans, :, self.ucol + i] = blk.BT[:, i, :]
        D[trans, :, self.tcol] = blk.c
        D[:, :, nv] = -blk.res
        for b in range(self.blocks.Ny - 1):
            np.matmul(blk.PhiT[b].T, P[b], out=P[b + 1])
            P[b + 1] += D[b]
        return P

    def prepare(self, w: np.ndarray, lam: np.ndarray, t_f: float, flow=None) -> Prepared:
        """The condensed, convexified QP at ``(w, lam)`` for the horizon ``t_f`` (module docstring).

        ``flow``: the system's flow parameters (default its own; an estimating MPC's model at its latest estimate).
        """
        nv, S = self.nv, self.ms.problem.n_stages
        w, lam = np.asarray(w, float), np.asarray(lam, float)
        blk = self.blocks.evaluate(w, lam, flow)
        P = self._chain(blk)
        Q = self.condensed(P, blk.H_int, blk.H_end)
        Hc = 0.5 * (Q[:nv, :nv] + Q[:nv, :nv].T)
        C = self._convexification(Hc)
        wv = w[self.v]
        lo, hi = self.lo_w[self.v] - wv, self.hi_w[self.v] - wv
        # a trust region on the durations: a step moves a switch by duration_step at most
        lo[:S], hi[:S] = np.maximum(lo[:S], -self.duration_step), np.minimum(hi[:S], self.duration_step)
        g0 = Q[:nv, nv] + P[-1, :, :nv].T @ blk.grad_f
        G_x, r_sum = Q[:nv, nv + 1:].copy(), -float(w[:S].sum() - t_f)
        # the active set guessed: the bounds the linearisation point sits on (a plan's commands on their limits)
        qp = self.qp.prepare(Hc + C, g0, G_x, r_sum, lo, hi, lower=lo >= -GUESS_TOL, upper=hi <= GUESS_TOL)
        return Prepared(w=w, lam=lam, t_f=t_f, H=Hc + C, C=C, g0=g0, G_x=G_x, P=P, lo=lo, hi=hi, r_sum=r_sum,
                        blocks=blk, qp=qp, z0=w[self.y[:self.nz]].copy(), u0=wv[self.u0].copy(),
                        dx0=np.empty(self.nz), dv=np.empty(nv), nu=np.empty(1), command=np.empty(self.ms.nu),
                        fed=np.zeros(1, dtype=np.int64))

    def condensed(self, P: np.ndarray, H_int: np.ndarray, H_end: np.ndarray) -> np.ndarray:
        """The QP's Hessian (ncol, ncol) in (delta v, its constant, delta x0): sum_k L_k^T H_k L_k.

        Over the intervals and the end nodes, from the nodes' sensitivities ``P`` and the blocks' Hessians.
        """
        L = self._L.copy()
        L[:, :self.nz, :] = P[self.src]
        Q = L.reshape(-1, self.ncol).T @ np.matmul(H_int, L).reshape(-1, self.ncol)
        E = P[self.ends]
        return Q + E.reshape(-1, self.ncol).T @ np.matmul(H_end, E).reshape(-1, self.ncol)

    def _convexification(self, Hc: np.ndarray) -> np.ndarray:
        """What the floor adds to ``Hc``.

        Zero, found by one Cholesky factorisation, when ``Hc`` is far enough from singular (every eigenvalue above
        the floor times the Frobenius norm, which bounds the largest); else the eigenvalues' floor.
        """
        scale = max(float(np.linalg.norm(Hc)), 1e-12)
        try:
            np.linalg.cholesky(Hc - self.floor * scale * np.eye(Hc.shape[0]))
            return np.zeros_like(Hc)
        except np.linalg.LinAlgError:
            pass
        eig, vec = np.linalg.eigh(Hc)
        low = self.floor * max(float(np.abs(eig).max()), 1e-12)
        return (vec * (np.maximum(eig, low) - eig)) @ vec.T

    def feedback(self, prep: Prepared, x_measured: np.ndarray) -> Step:
        """The QP of ``prep`` at the measured state: the step, the command to apply now (module docstring).

        Into ``prep``'s own arrays, allocated in the preparation (no array is allocated here when the prepared
        solution holds): a second feedback of the same preparation replaces the first one's step.
        """
        prep.fed[0] += 1
        np.subtract(x_measured, prep.z0, out=prep.dx0)
        path, status = self.qp.solve_into(prep.qp, prep.dx0, prep.dv, prep.nu)
        np.add(prep.u0, prep.dv[self.u0], out=prep.command)  # a view: no array's memory allocated
        return Step(prep, self, status, path)
