"""Multi-stage direct collocation of a fixed mode sequence with free stage durations (Section III-A).

Stage k (mode p_k, duration T_k, N_k intervals of length h_k = T_k / N_k) has, per interval j, the state at
its start X[k][:, j], states at the d collocation points Xc[k][:, j d : (j+1) d] and a constant control
U[k][:, j]. On the normalised interval tau in [0, 1] the state is the Lagrange polynomial through
(0, X) and (tau_c, Xc); with CasADi's collocation coefficients (C, D, B):

    [X, Xc] C = h f_p(Xc, U)           (defects at the collocation points)
    X[:, j+1] = [X, Xc] D              (continuity)
    X[k+1][:, 0] = g_{p_{k+1}}(X[k][:, N_k])   (the jump map into the next mode, eq. 7)

Stage k's step length is a decision variable per interval, h[k][j], chained equal (h[k][j+1] = h[k][j]),
and sum_k N_k h[k][0] = t_f. A single duration variable per stage would put one dense column into the
KKT matrix; the chain keeps it banded. Fixed durations are the same NLP with the step lengths' bounds
pinned (lbx = ubx), so one solver serves fixed, free and scanned durations alike. Parameters of the NLP
(so one solver also serves many horizons): t_f and the target speed.
The NLP is built once per (system, mode sequence, method, objective kind) and cached.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import casadi as ca
import numpy as np

from bistiff.actuators.base import System
from bistiff.hybrid.modes import Mode
from bistiff.ocp.problem import Collocation, IpoptOptions

__all__ = ["Transcription", "transcription_for"]


@dataclass(frozen=True)
class StageLayout:
    """Where stage k's variables sit in the flat decision vector."""

    N: int
    h: slice  # the N step lengths
    X: slice  # nx * (N + 1), column-major
    Xc: slice  # nx * N * d
    U: slice  # nu * N


class Transcription:
    def __init__(self, system: System, modes: tuple[Mode | None, ...], method: Collocation, objective: str,
                 min_duration: float, options: IpoptOptions):
        self.system, self.modes, self.method = system, modes, method
        self.objective, self.min_duration = objective, min_duration
        nx, nu, d = system.nx, system.nu, method.degree
        self.nx, self.nu, self.d = nx, nu, d
        Ns = method.per_stage(len(modes))
        self.tau = np.array(ca.collocation_points(d, method.scheme))
        C, D, _ = ca.collocation_coeff(self.tau)
        self.C, self.D = np.array(C), np.array(D).ravel()

        p_tf = ca.MX.sym("t_f")
        p_target = ca.MX.sym("target")

        lo_u, hi_u = system.input_bounds()
        lo_x, hi_x = system.state_bounds()
        u_scale = np.where(np.isfinite(hi_u), np.maximum(np.abs(lo_u), np.abs(hi_u)), 1.0)

        w, lbw, ubw = [], [], []
        g, lbg, ubg = [], [], []
        layouts: list[StageLayout] = []
        offset = 0
        effort = 0
        prev_end = None
        durations = []
        g_chain = []

        def add(sym, lo, hi):
            nonlocal offset
            w.append(ca.vec(sym))
            n = sym.numel()
            lbw.append(np.broadcast_to(lo, sym.shape).ravel(order="F") if np.ndim(lo) else np.full(n, lo))
            ubw.append(np.broadcast_to(hi, sym.shape).ravel(order="F") if np.ndim(hi) else np.full(n, hi))
            sl = slice(offset, offset + n)
            offset += n
            return sl

        for k, (mode, N) in enumerate(zip(modes, Ns, strict=True)):
            h = ca.MX.sym(f"h{k}", 1, N)
            sh = add(h, min_duration / N, np.inf)
            durations.append(N * h[0])
            if N > 1:
                g_chain.append(ca.vec(h[1:] - h[:-1]))
            X = ca.MX.sym(f"X{k}", nx, N + 1)
            Xc = ca.MX.sym(f"Xc{k}", nx, N * d)
            U = ca.MX.sym(f"U{k}", nu, N)
            sX = add(X, lo_x[:, None], hi_x[:, None])
            sXc = add(Xc, lo_x[:, None], hi_x[:, None])
            sU = add(U, lo_u[:, None], hi_u[:, None])
            layouts.append(StageLayout(N=N, h=sh, X=sX, Xc=sXc, U=sU))

            F = self._interval_function(mode, u_scale).map(N)
            defects, x_end, q = F(X[:, :N], Xc, U, h)
            g.append(ca.vec(defects))
            g.append(ca.vec(X[:, 1:] - x_end))
            effort = effort + ca.sum2(q)
            if prev_end is not None:
                jump = system.flow(mode).g
                g.append(X[:, 0] - jump(prev_end)[0])
            prev_end = X[:, N]
        g += g_chain
        n_def = sum(gg.numel() for gg in g)
        lbg.append(np.zeros(n_def))
        ubg.append(np.zeros(n_def))
        self.i_horizon = n_def  # index of sum(durations) - t_f in g
        g.append(sum(durations) - p_tf)
        lbg.append([0.0])
        ubg.append([0.0])
        x_f = prev_end
        _, _, speed = system.tcp(x_f, ca.MX.zeros(nu))
        if objective == "max_tcp_speed":
            J = -speed**2
        else:
            J = effort
            g.append(speed - p_target)
            lbg.append([0.0])
            ubg.append([0.0])
        self.layouts = layouts
        self.nw = offset
        self.lbw, self.ubw = np.concatenate(lbw), np.concatenate(ubw)
        self.lbg, self.ubg = np.concatenate([np.ravel(a) for a in lbg]), np.concatenate([np.ravel(a) for a in ubg])
        W = ca.vertcat(*w)
        P = ca.vertcat(p_tf, p_target)
        nlp = {"x": W, "p": P, "f": J, "g": ca.vertcat(*g)}
        self.solver = ca.nlpsol("ocp", "ipopt", nlp, {"expand": True, **options.as_dict()})
        self.speed_fn = ca.Function("speed", [W], [speed])
        self.effort_fn = ca.Function("effort", [W, P], [effort])

    def _interval_function(self, mode, u_scale) -> ca.Function:
        """One interval: (X0, Xc, U, h) -> (defects (nx x d), X_end, effort)."""
        s = self.system
        nx, nu, d = self.nx, self.nu, self.d
        f = s.flow(mode).f
        X0 = ca.SX.sym("X0", nx)
        Xc = ca.SX.sym("Xc", nx, d)
        U = ca.SX.sym("U", nu)
        h = ca.SX.sym("h")
        Z = ca.horzcat(X0, Xc)
        dZ = Z @ ca.DM(self.C)
        defects = ca.horzcat(*[dZ[:, c] - h * f(Xc[:, c], U) for c in range(d)])
        x_end = Z @ ca.DM(self.D)
        effort = h * ca.sumsqr(U / ca.DM(u_scale))
        return ca.Function("interval", [X0, Xc, U, h], [defects, x_end, effort])

    def unpack(self, w: np.ndarray) -> list[dict]:
        """Per stage: duration, X (nx, N+1), Xc (nx, N d), U (nu, N)."""
        out = []
        for L in self.layouts:
            out.append({
                "T": float(np.sum(w[L.h])),
                "X": w[L.X].reshape((self.nx, L.N + 1), order="F"),
                "Xc": w[L.Xc].reshape((self.nx, L.N * self.d), order="F"),
                "U": w[L.U].reshape((self.nu, L.N), order="F"),
            })
        return out

    def pack(self, stages: list[dict]) -> np.ndarray:
        w = np.zeros(self.nw)
        for L, st in zip(self.layouts, stages, strict=True):
            w[L.h] = st["T"] / L.N
            w[L.X] = np.asarray(st["X"]).ravel(order="F")
            w[L.Xc] = np.asarray(st["Xc"]).ravel(order="F")
            w[L.U] = np.asarray(st["U"]).ravel(order="F")
        return w


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def clear_cache() -> None:
    """Forget everything built so far (``bistiff.clear_caches``)."""
    _CACHE.clear()


def transcription_for(system: System, modes, method: Collocation, objective: str, min_duration: float,
                      options: IpoptOptions) -> Transcription:
    """Build once, reuse: keyed by the system object and everything that changes the NLP's structure."""
    per_system = _CACHE.setdefault(system, {})
    key = (modes, method, objective, min_duration, repr(options))
    if key not in per_system:
        per_system[key] = Transcription(system, modes, method, objective, min_duration, options)
    return per_system[key]
