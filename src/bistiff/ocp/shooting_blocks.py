"""The multiple-shooting NLP's derivatives interval by interval: the blocks a structured real-time iteration needs.

``bistiff.ocp.shooting``'s NLP has the structure of a chain: node b+1 follows from node b through one interval's
integrator (or a stage's jump map), and only the last node enters the objective. Its constraints' Jacobian and
its Lagrangian's Hessian are therefore blocks, one per interval, per jump and for the terminal cost: what this
module evaluates, each from one small CasADi function mapped over its stage's intervals (the functions of the
same flows, jumps and TCP the NLP is built of: no second copy of the model), never the NLP's whole matrices.

Per interval k of stage s (mode m_s, N_s intervals, local variables xi_k = (z_k, u_k, T_s), h = T_s / N_s):
F_k = F_{m_s}(z_k, u_k, h), its Jacobian [A_k, B_k, c_k] in xi_k and the Hessian of -lam_{k+1}^T F_k in xi_k
(the row z_{k+1} - F_k's term of the Lagrangian f + lam^T g). Per jump into stage s+1: G(z), its Jacobian and the
Hessian of -lam^T G. The terminal cost f = -v_TCP^2 at the last node: its value, gradient and Hessian.

``compiled = True``: the per-interval functions as machine code (``bistiff.nlp.compiled``: generated C, compiled
once per machine and cached; the same values) when a C compiler is present; ``self.compiled`` says which path
runs (the interpreted one otherwise, or when asked for).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from bistiff.model.functions import sx_function

__all__ = ["ShootingBlocks", "Blocks"]


@dataclass(frozen=True)
class Blocks:
    """The blocks at one linearisation point, node-chain ordered (module docstring).

    ``PhiT[b]`` is (d z_{b+1} / d z_b)^T for the transition from node b (an interval's A or a jump's Jacobian,
    transposed: CasADi's column-major memory read row-major), ``res[b]`` that transition's row value z_{b+1} - F
    (or - G); the intervals' ``BT`` (transposed), ``c`` (per unit of the stage's duration) and Hessians ``H_int``
    (in (z, u, T_s)); the stages' last nodes' Hessians ``H_end`` (a jump's, the terminal cost's on the last) and
    the terminal gradient ``grad_f``.
    """

    PhiT: np.ndarray  # (Ny - 1, nz, nz)
    res: np.ndarray  # (Ny - 1, nz)
    BT: np.ndarray  # (K, nu, nz)
    c: np.ndarray  # (K, nz)
    H_int: np.ndarray  # (K, nz + nu + 1, nz + nu + 1)
    H_end: np.ndarray  # (S, nz, nz)
    grad_f: np.ndarray  # (nz,)


class ShootingBlocks:
    """The block functions of a ``Shooting`` NLP (module docstring).

    Each function is built once per system, mode and RK4 step count (kept with the system: the re-plans of a
    study's samples share them), and compiled once per machine.
    """

    def __init__(self, shooting, *, compiled: bool = False):
        self.ms, self.compiled = shooting, bool(compiled)
        ms, nz, nu = shooting, shooting.nz, shooting.nu
        fns = [self._kept(("interval", m, ms.substeps), lambda m=m: self._interval(m)) for m in ms.problem.modes]
        jumps = [self._kept(("jump", m), lambda m=m: self._jump(m)) for m in ms.problem.modes[1:]]
        terminal = self._kept(("terminal",), self._terminal)
        self._maps = [f.map(n, "serial") for f, n in zip(fns, ms.intervals, strict=True)]
        self._jumps, self._terminal_fn = jumps, terminal
        self.K, self.S = sum(ms.intervals), ms.problem.n_stages
        self.Ny = self.K + self.S
        self.nz, self.nu = nz, nu
        # where each stage's nodes, commands and row multipliers sit in w and lam (node-major, as Shooting packs)
        S = self.S
        self._z_at, self._u_at, k = [], [], S
        for n in ms.intervals:
            self._z_at.append((k, k + nz * (n + 1)))
            k += nz * (n + 1)
        for n in ms.intervals:
            self._u_at.append((k, k + nu * n))
            k += nu * n

    def _kept(self, key: tuple, build) -> ca.Function:
        """The function of ``key`` kept with the system (built, and compiled when asked, at its first use)."""
        from bistiff.errors import CompilerMissing
        from bistiff.nlp.compiled import compiled as compile_fn

        cache = self.ms.system.cache("shooting_blocks")
        full = (*key, self.compiled)
        if full not in cache:
            fn = build()
            if self.compiled:
                try:
                    fn = compile_fn(fn)
                except CompilerMissing:
                    self.compiled = False  # the interpreted blocks: the same values, slower
                    return self._kept(key, build)
            cache[full] = fn
        return cache[full]

    def _interval(self, mode) -> ca.Function:
        """(z, u, h, lam, e) -> (F, dF/d(z, u, h), Hessian of -lam^T F in (z, u, h)): one interval of a mode.

        e: the system's flow parameters (empty for most).
        """
        ms = self.ms
        z, u, h, lam = ca.SX.sym("z", ms.nz), ca.SX.sym("u", ms.nu), ca.SX.sym("h"), ca.SX.sym("lam", ms.nz)
        e = ca.SX.sym("e", ms.n_flow)
        F = ms.step(mode)(z, u, h, e)  # the NLP's own interval map, as an expression
        xi = ca.vertcat(z, u, h)
        H = ca.hessian(-ca.dot(lam, F), xi)[0]
        return sx_function(f"rti_interval_{mode.name.replace('-', '_')}_{ms.substeps}", [z, u, h, lam, e],
                           [F, ca.densify(ca.jacobian(F, xi)), ca.densify(H)], ["z", "u", "h", "lam", "e"],
                           ["F", "J", "H"])

    def _jump(self, mode) -> ca.Function:
        """(z, lam, e) -> (G, dG/dz, Hessian of -lam^T G): the jump map into a mode."""
        ms = self.ms
        z, lam, e = ca.SX.sym("z", ms.nz), ca.SX.sym("lam", ms.nz), ca.SX.sym("e", ms.n_flow)
        G = ms.jump(mode, z, e)
        return sx_function(f"rti_jump_{mode.name.replace('-', '_')}", [z, lam, e],
                           [G, ca.densify(ca.jacobian(G, z)), ca.densify(ca.hessian(-ca.dot(lam, G), z)[0])],
                           ["z", "lam", "e"], ["G", "J", "H"])

    def _terminal(self) -> ca.Function:
        """Z -> (f, grad f, Hessian of f): the terminal cost -v_TCP^2 at the last node."""
        ms = self.ms
        z = ca.SX.sym("z", ms.nz)
        f = -ms.system.tcp(x=z, u=ca.DM.zeros(ms.nu))["speed"] ** 2
        return sx_function("rti_terminal", [z], [f, ca.gradient(f, z), ca.densify(ca.hessian(f, z)[0])], ["z"],
                           ["f", "g", "H"])

    def evaluate(self, w: np.ndarray, lam: np.ndarray, flow=None) -> Blocks:
        """The blocks at variables ``w`` (durations, nodes, commands) and row multipliers ``lam`` (module docstring).

        ``flow``: the flow parameters (default the system's). Each function writes into numpy's memory through
        CasADi's function buffers (no conversion of its outputs).
        """
        nz, nu, S = self.nz, self.nu, self.S
        nxi = nz + nu + 1
        w, lam = np.ascontiguousarray(w, float), np.ascontiguousarray(lam, float)
        e = np.ascontiguousarray(self.ms.system.flow_parameters() if flow is None else flow, float).ravel()
        F, JT, H_int = np.empty((self.K, nz)), np.empty((self.K, nxi, nz)), np.empty((self.K, nxi, nxi))
        PhiT, res = np.empty((self.Ny - 1, nz, nz)), np.empty((self.Ny - 1, nz))
        H_end, grad_f = np.empty((S, nz, nz)), np.empty(nz)
        b = k = 0  # the transition (node) and interval counters
        for s, n in enumerate(self.ms.intervals):
            (z0, z1), (u0, u1) = self._z_at[s], self._u_at[s]
            h = np.full(n, w[s] / n)
            # the rows z_{j+1} - F_j of this stage: the multipliers of rows b + 1 .. b + n
            self._run(self._maps[s], [w[z0:z1 - nz], w[u0:u1], h, lam[nz * (b + 1):nz * (b + 1 + n)], np.tile(e, n)],
                      [F[k:k + n], JT[k:k + n], H_int[k:k + n]])
            res[b:b + n] = w[z0 + nz:z1].reshape((n, nz)) - F[k:k + n]
            PhiT[b:b + n] = JT[k:k + n, :nz]
            b, k = b + n, k + n
            if s + 1 < S:
                z_next = w[self._z_at[s + 1][0]:self._z_at[s + 1][0] + nz]
                G, JGT = np.empty(nz), np.empty((nz, nz))
                self._run(self._jumps[s], [w[z1 - nz:z1], lam[nz * (b + 1):nz * (b + 2)], e], [G, JGT, H_end[s]])
                PhiT[b], res[b] = JGT, z_next - G
                b += 1
            else:
                self._run(self._terminal_fn, [w[z1 - nz:z1]], [np.empty(1), grad_f, H_end[s]])
        # H_int's entries in T_s, not in h = T_s / n: the chain rule per stage
        scale = np.repeat(1.0 / np.asarray(self.ms.intervals, float), self.ms.intervals)
        H_int[:, -1, :] *= scale[:, None]
        H_int[:, :, -1] *= scale[:, None]
        return Blocks(PhiT=PhiT, res=res, BT=JT[:, nz:nz + nu].copy(), c=JT[:, -1] * scale[:, None], H_int=H_int,
                      H_end=H_end, grad_f=grad_f)

    @staticmethod
    def _run(fn: ca.Function, args: list[np.ndarray], outs: list[np.ndarray]) -> None:
        """``fn`` on numpy's memory: its inputs read from ``args``, its outputs written into ``outs`` (column-major)."""
        buf, run = fn.buffer()
        for i, a in enumerate(args):
            buf.set_arg(i, a.data)
        for i, o in enumerate(outs):
            buf.set_res(i, o.data)
        run()
