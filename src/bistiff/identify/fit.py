"""Output-error identification by multiple shooting, Gauss-Newton with Levenberg-Marquardt damping.

Each recording is cut into segments of ``segment`` samples; the state at each segment's start is an unknown
(the first one is the recording's initial state, estimated), as are the free parameters p. The model is driven
by the recorded commands (``Predictor``): the residuals are the measured channels minus their prediction at
every sample, each divided by its channel's noise level, and each segment's end must meet the next segment's
start (the continuity defects, equality constraints), so a long recording does not diverge while the fit
converges. Each iteration solves the linearised equality-constrained least squares

    min ||r + J dw||^2 + mu ||D dw||^2   s.t.   d + C dw = 0

(a sparse KKT system), with D the unknowns' scales, accepts the step when the exact penalty
0.5 ||r||^2 + rho ||d||_1 falls (rho twice the largest multiplier) and otherwise raises mu. Bounds on the
parameters are kept by clipping (a fit that ends on one says so).

At the optimum the recordings are chained into single-shooting sensitivities of every residual to each
recording's initial state and to p; the initial states are marginalised out of the Fisher information
(a Schur complement), whose inverse is the covariance of p. Its scaled eigen-decomposition gives the singular
values of the scaled Jacobian and the combinations of parameters the data cannot separate.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from bistiff.identify.model import ParameterSet, Predictor
from bistiff.identify.recording import Recording

__all__ = ["FitOptions", "Fit", "fit", "simulate_recording", "start_state", "information"]

RHO = 1.0  # the defects' weight in the merit at first (raised to twice the multipliers)
NULL = 1e-9  # an eigenvalue of the scaled information this small against the largest: not identified


@dataclass(frozen=True)
class FitOptions:
    """How the fit runs: samples per shooting segment, iterations, the convergence tolerance on the merit."""

    segment: int = 50
    max_iter: int = 60
    tol: float = 1e-10  # relative change of the merit at convergence
    mu0: float = 1e-3


@dataclass
class Fit:
    """The result: the unknowns, their covariance, the scaled information, status and residuals."""

    params: ParameterSet
    p: np.ndarray
    status: str  # "converged", "max_iter", "bound" (a parameter ended on its bound)
    iterations: int
    cost: float  # 0.5 ||r||^2 at the optimum
    seconds: float
    covariance: np.ndarray
    information: np.ndarray  # the scaled Fisher information of p (initial states marginalised)
    x0: list[np.ndarray]  # each recording's estimated initial state
    residuals: dict[str, dict[str, float]] = field(default_factory=dict)  # recording -> channel -> RMS (raw units)
    at_bound: list[str] = field(default_factory=list)


def start_state(pred: Predictor, k: int, params: ParameterSet, p: np.ndarray,
                plan: list[tuple] | None = None) -> np.ndarray:
    """A state at sample k from the measurements, projected onto the mode's constraint there.

    Positions as measured, velocities measured or by finite differences of the positions, the motor velocity
    as commanded, the rest zero. ``plan``: the recording's ``Predictor.intervals`` at p, when the caller has it.
    """
    rec, names = pred.rec, pred.maps.state_names
    z = np.zeros(pred.maps.nz)
    for i, nm in enumerate(names):
        if nm in rec.measured:
            z[i] = rec.measured[nm][k]
        elif nm.startswith("d") and nm[1:] in rec.measured:
            j = min(max(k, 1), rec.samples - 2)
            z[i] = (rec.measured[nm[1:]][j + 1] - rec.measured[nm[1:]][j - 1]) / (rec.t[j + 1] - rec.t[j - 1])
        elif nm.startswith("omega"):
            z[i] = rec.u[k, int(nm[5:]) - 1]
    theta, _, latency, _ = params.theta(p)
    plan = pred.intervals(latency) if plan is None else plan
    return pred.maps.consistent(plan[min(k, rec.samples - 2)][0], z, theta)


def simulate_recording(pred: Predictor, p: np.ndarray, z0: np.ndarray) -> np.ndarray:
    """The predicted channels at every sample of the recording from z0 (single shooting), (N, channels)."""
    plan = pred.intervals(pred.params.theta(p)[2])
    Z = pred.shoot(z0[None, :], np.array([0, pred.rec.samples - 1]), p, plan, sensitivities=False)[0]
    return pred.predict(Z, p)[0]


class _Problem:
    """The stacked multiple-shooting problem of several recordings."""

    def __init__(self, params: ParameterSet, preds: list[Predictor], sigma: dict[str, float], seg: int):
        self.params, self.preds, self.seg = params, preds, seg
        self.nz, self.np = params.maps.nz, len(params.free)
        self.bounds = [np.linspace(0, p.rec.samples - 1, max(2, int(np.ceil((p.rec.samples - 1) / seg)) + 1))
                       .round().astype(int) for p in preds]
        self.weights = [np.array([1.0 / sigma[c.rstrip("0123456789")] for c in p.channels]) for p in preds]
        offs, o = [], self.np
        for b in self.bounds:
            offs.append(o)
            o += (len(b) - 1) * self.nz
        self.offsets, self.nw = offs, o
        # the segment of every sample (a node's sample is its segment's first; the last sample the last's)
        self.seg_of = [np.minimum(np.searchsorted(b, np.arange(p.rec.samples), side="right") - 1, len(b) - 2)
                       for b, p in zip(self.bounds, preds, strict=True)]

    def nodes(self, w: np.ndarray, r: int) -> np.ndarray:
        return w[self.offsets[r]:self.offsets[r] + (len(self.bounds[r]) - 1) * self.nz].reshape(-1, self.nz)

    def evaluate(self, w: np.ndarray, jacobian: bool = True):
        """Residuals r, defects d and (with ``jacobian``) their sparse Jacobians J, C."""
        p, nz, npar = w[:self.np], self.nz, self.np
        theta = self.params.theta(p)
        rs, ds, J_parts, C_parts = [], [], [], []
        row_r = row_d = 0
        for r, pred in enumerate(self.preds):
            nodes, b, wt = self.nodes(w, r), self.bounds[r], self.weights[r]
            Z, S, P, end, end_S, end_P = pred.shoot(nodes, b, p, pred.intervals(theta[2]), sensitivities=jacobian)
            y, dyz, dyt = pred.predict(Z, p)
            rs.append((wt * (y - pred.y)).ravel())
            defects = end[:-1] - nodes[1:]
            ds.append(defects.ravel())
            if jacobian:
                N, nc = y.shape
                Jz = wt[None, :, None] * np.einsum("kcz,kzy->kcy", dyz, S)
                Jp = wt[None, :, None] * (np.einsum("kcz,kzp->kcp", dyz, P) + dyt @ theta[1])
                rows = row_r + np.arange(N * nc).reshape(N, nc)
                zcols = self.offsets[r] + self.seg_of[r][:, None] * nz + np.arange(nz)[None, :]  # (N, nz)
                J_parts.append((np.repeat(rows[:, :, None], nz, 2).ravel(),
                                np.repeat(zcols[:, None, :], nc, 1).ravel(), Jz.ravel()))
                J_parts.append((np.repeat(rows[:, :, None], npar, 2).ravel(),
                                np.tile(np.arange(npar), N * nc), Jp.ravel()))
                segs = len(b) - 2
                if segs > 0:
                    drows = row_d + np.arange(segs * nz).reshape(segs, nz)
                    cols = self.offsets[r] + np.arange(segs)[:, None] * nz + np.arange(nz)[None, :]
                    C_parts.append((np.repeat(drows[:, :, None], nz, 2).ravel(),
                                    np.repeat(cols[:, None, :], nz, 1).ravel(), end_S[:-1].ravel()))
                    C_parts.append((drows.ravel(), (cols + nz).ravel(), -np.ones(segs * nz)))
                    C_parts.append((np.repeat(drows[:, :, None], npar, 2).ravel(),
                                    np.tile(np.arange(npar), segs * nz), end_P[:-1].ravel()))
            row_r += rs[-1].size
            row_d += ds[-1].size
        r_vec, d_vec = np.concatenate(rs), np.concatenate(ds)
        if not jacobian:
            return r_vec, d_vec, None, None
        return r_vec, d_vec, _csr(J_parts, row_r, self.nw), _csr(C_parts, row_d, self.nw)


def _csr(parts, rows: int, cols: int):
    if not parts:
        return sp.csr_matrix((rows, cols))
    i, j, v = (np.concatenate(x) for x in zip(*parts, strict=True))
    return sp.csr_matrix((v, (i, j)), shape=(rows, cols))


def _merit(r: np.ndarray, d: np.ndarray, rho: float) -> float:
    """The exact penalty 0.5 ||r||^2 + rho ||d||_1 (its minimiser is the constrained one for rho > |lambda|)."""
    return 0.5 * float(r @ r) + rho * float(np.abs(d).sum())


def _predicted(J, C, r, d, dw, rho: float) -> float:
    """The merit's decrease the linearisation predicts for the step dw."""
    r1, d1 = r + J @ dw, d + C @ dw if C.shape[0] else d
    return _merit(r, d, rho) - _merit(r1, d1, rho)


def _step(J, C, r, d, D2, mu) -> tuple[np.ndarray, np.ndarray]:
    """The damped Gauss-Newton step and the continuity constraints' multipliers."""
    H = (J.T @ J + mu * sp.diags(D2)).tocsc()
    if not C.shape[0]:
        return spla.spsolve(H, -(J.T @ r)), np.zeros(0)
    K = sp.bmat([[H, C.T], [C, None]], format="csc")
    sol = spla.spsolve(K, np.concatenate([-(J.T @ r), -d]))
    return sol[:J.shape[1]], sol[J.shape[1]:]


def _solve(prob: _Problem, w: np.ndarray, opts: FitOptions, lo: np.ndarray, hi: np.ndarray) -> tuple:
    D2 = np.concatenate([[1.0 / q.scale ** 2 for q in prob.params.free], np.ones(prob.nw - prob.np)])
    mu, status, it, rho = opts.mu0, "max_iter", 0, RHO
    r, d, J, C = prob.evaluate(w)
    for it in range(1, opts.max_iter + 1):
        while True:
            dw, lam = _step(J, C, r, d, D2, mu)
            rho = max(RHO, 2.0 * float(np.abs(lam).max(initial=0.0)))  # the current multipliers' (not the start's)
            merit = _merit(r, d, rho)
            trial = w + dw
            trial[:prob.np] = np.clip(trial[:prob.np], lo, hi)
            r_t, d_t, _, _ = prob.evaluate(trial, jacobian=False)
            m_t = _merit(r_t, d_t, rho)
            if np.isfinite(m_t) and m_t <= merit * (1 + 1e-12):
                break
            mu *= 10
            if mu > 1e12 or _predicted(J, C, r, d, dw, rho) < opts.tol * merit:
                # at the noise floor no step lowers the merit: converged if the continuity holds to round-off and
                # the model predicts no decrease of the cost
                gn = _step(J, C, r, d, D2, opts.mu0 * 1e-6)[0]
                flat = _predicted(J, C, r, d * 0.0, gn, 0.0) < 1e-8 * max(0.5 * float(r @ r), 1e-300)
                return w, it, "converged" if flat and np.abs(d).max(initial=0.0) < 1e-8 else \
                    "stalled (no step lowers the merit)"
        change = (merit - m_t) / max(merit, 1e-300)
        w, mu = trial, max(mu / 3, 1e-9)
        r, d, J, C = prob.evaluate(w)
        if change < opts.tol and np.abs(d).max(initial=0.0) < 1e-8:
            status = "converged"
            break
    return w, it, status


def fit(params: ParameterSet, recordings: list[Recording], *, sigma: dict[str, float],
        bounds: dict[str, tuple[float, float]], options: FitOptions | None = None,
        p0: np.ndarray | None = None) -> Fit:
    """Fit the free parameters of ``params`` to the recordings (module docstring).

    ``sigma``: the noise level of each channel family (q, theta, tau_spring, ...); ``bounds``: per free name
    its (lo, hi) in physical units.
    """
    opts = options or FitOptions()
    t0 = time.perf_counter()
    preds = [Predictor(params, rec) for rec in recordings]
    prob = _Problem(params, preds, sigma, opts.segment)
    p = params.start() if p0 is None else np.asarray(p0, float)
    lo = np.array([q.unknown(bounds[q.name][0]) for q in params.free])
    hi = np.array([q.unknown(bounds[q.name][1]) for q in params.free])
    p = np.clip(p, lo, hi)
    w = np.zeros(prob.nw)
    w[:prob.np] = p
    for r, pred in enumerate(preds):  # nodes from the measurements
        plan = pred.intervals(params.theta(p)[2])  # once per recording, not per node
        prob.nodes(w, r)[:] = [start_state(pred, k, params, p, plan) for k in prob.bounds[r][:-1]]
    w, it, status = _solve(prob, w, opts, lo, hi)
    p = w[:prob.np]
    at_bound = [q.name for q, v, a, b in zip(params.free, p, lo, hi, strict=True)
                if min(v - a, b - v) <= 1e-9 * max(1.0, abs(v))]
    if status == "converged" and at_bound:
        status = "bound"
    r, _, _, _ = prob.evaluate(w, jacobian=False)
    cov, info = _covariance(prob, w)
    res = {pred.rec.name: {c: float(np.sqrt(np.mean((simulate_recording(pred, p, prob.nodes(w, i)[0])[:, j]
                                                       - pred.y[:, j]) ** 2)))
                           for j, c in enumerate(pred.channels)} for i, pred in enumerate(preds)}
    return Fit(params=params, p=p, status=status, iterations=it, cost=0.5 * float(r @ r),
               seconds=time.perf_counter() - t0, covariance=cov, information=info,
               x0=[prob.nodes(w, i)[0].copy() for i in range(len(preds))], residuals=res, at_bound=at_bound)


def _covariance(prob: _Problem, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The covariance of p and its scaled information at the fit's optimum (``information``)."""
    return information(prob.params, w[:prob.np], prob.preds, [prob.nodes(w, r)[0] for r in range(len(prob.preds))],
                       prob.weights)


def information(params: ParameterSet, p: np.ndarray, preds: list[Predictor], x0: list[np.ndarray],
                weights: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The covariance of p and its scaled Fisher information, the initial states marginalised.

    Each recording (``preds``) simulated from its initial state ``x0`` with single-shooting sensitivities; its
    residuals weighted by ``weights`` (1 / noise per channel). Also what a planned recording would tell
    (``bistiff identify``'s excitation design), at the values it is planned for.
    """
    npar, nz = len(p), params.maps.nz
    theta = params.theta(p)
    F = np.zeros((npar, npar))
    for r, pred in enumerate(preds):
        plan = pred.intervals(theta[2])
        Z, S, P = pred.shoot(np.asarray(x0[r])[None, :], np.array([0, pred.rec.samples - 1]), p, plan)[:3]
        _, dyz, dyt = pred.predict(Z, p)
        wt = weights[r][None, :, None]
        G = np.concatenate([wt * np.einsum("kcz,kzy->kcy", dyz, S),
                            wt * (np.einsum("kcz,kzp->kcp", dyz, P) + dyt @ theta[1])], axis=2)
        G = G.reshape(-1, nz + npar)
        Fr = G.T @ G
        Fzz, Fzp, Fpp = Fr[:nz, :nz], Fr[:nz, nz:], Fr[nz:, nz:]
        F += Fpp - Fzp.T @ np.linalg.pinv(Fzz, rcond=1e-12) @ Fzp
    scale = np.array([q.scale for q in params.free])
    info = scale[:, None] * F * scale[None, :]
    vals, vecs = np.linalg.eigh(info)
    keep = vals > NULL * max(vals.max(initial=0.0), 1e-300)
    inv = (vecs[:, keep] / vals[keep]) @ vecs[:, keep].T  # the pseudo-inverse: identified directions only
    return scale[:, None] * inv * scale[None, :], info
