"""The real-time iteration's QP given to HPIPM (Riccati, the stage structure kept) against the condensed one.

Part of ``benchmarks/studies/shooting.py`` (``hpipm`` in ``shooting.json``). At the shooting optimum of Simulation
1's whole horizon (40 + 20 intervals, two RK4 steps), the QP of one real-time iteration in HPIPM's form: the
stages are the chain's transitions (an interval: the node's state and its two commands; a jump: the state
alone), the state augmented by the two stage durations (constant along the chain: they enter each interval's
dynamics through its c), the start a bound on the first state, the horizon row a general constraint on the last.
The Hessian must keep the stage structure, so the condensed QP's convexification (its eigenvalues floored after
condensing) is not available: here each interval's and each end node's block is projected on the PSD cone (its
eigenvalues floored at ``FLOOR``), a different Hessian; the condensed QP of the same projected blocks (the
chain's sensitivities, ``bistiff.ocp.rti``) is solved by daqp and by the prepared solution for the comparison.
Timed: HPIPM through CasADi's ``conic`` and its function buffer (no conversion), its default options.
"""

from __future__ import annotations

import timeit

import numpy as np

FLOOR = 1e-8  # the blocks' eigenvalue floor


def _psd(M: np.ndarray) -> np.ndarray:
    e, V = np.linalg.eigh(0.5 * (M + M.T))
    return (V * np.maximum(e, FLOOR)) @ V.T


def _stage_qp(rti, prep, dx0: np.ndarray) -> dict:
    """HPIPM's QP (module docstring): its dense H, g, A, row bounds, variable bounds and layout."""
    blk, ms = prep.blocks, rti.ms
    nz, nu, S = rti.nz, ms.nu, ms.problem.n_stages
    N, nx = rti.blocks.Ny - 1, nz + S
    interval = -np.ones(N, int)
    interval[rti.src] = np.arange(rti.blocks.K)  # transition -> its interval (-1: a jump)
    stage = np.repeat(np.arange(S), np.asarray(ms.intervals) + 1)
    nus = [nu if interval[b] >= 0 else 0 for b in range(N)]
    xoff, uoff, o = [], [], 0
    for b in range(N + 1):
        xoff.append(o)
        o += nx
        if b < N:
            uoff.append(o)
            o += nus[b]
    H, g = np.zeros((o, o)), np.zeros(o)
    A, r = np.zeros((N * nx + 1, o)), np.zeros(N * nx + 1)
    lo, hi = np.full(o, -1e8), np.full(o, 1e8)  # HPIPM's "infinity"
    for b in range(N):
        k, s, r0 = interval[b], stage[b], b * nx
        A[r0:r0 + nz, xoff[b]:xoff[b] + nz] = blk.PhiT[b].T
        A[r0 + nz:r0 + nx, xoff[b] + nz:xoff[b] + nx] = np.eye(S)
        A[r0:r0 + nx, xoff[b + 1]:xoff[b + 1] + nx] -= np.eye(nx)
        r[r0:r0 + nz] = blk.res[b]
        if k >= 0:
            idx = np.r_[np.arange(xoff[b], xoff[b] + nz), np.arange(uoff[b], uoff[b] + nu), [xoff[b] + nz + s]]
            H[np.ix_(idx, idx)] += _psd(blk.H_int[k])
            A[r0:r0 + nz, uoff[b]:uoff[b] + nu] = blk.BT[k].T
            A[r0:r0 + nz, xoff[b] + nz + s] = blk.c[k]
            cols = rti.ucol[k] + np.arange(nu)
            lo[uoff[b]:uoff[b] + nu], hi[uoff[b]:uoff[b] + nu] = prep.lo[cols], prep.hi[cols]
    for s, e in enumerate(rti.ends):
        idx = np.arange(xoff[e], xoff[e] + nz)
        H[np.ix_(idx, idx)] += _psd(blk.H_end[s])
    g[xoff[N]:xoff[N] + nz] = blk.grad_f
    A[-1, xoff[N] + nz:xoff[N] + nx] = 1.0
    r[-1] = prep.r_sum
    lo[:nz] = hi[:nz] = dx0
    lo[nz:nx], hi[nz:nx] = prep.lo[:S], prep.hi[:S]
    return {"H": H, "g": g, "A": A, "r": r, "lo": lo, "hi": hi, "N": N, "nx": nx, "nus": nus, "xoff": xoff,
            "uoff": uoff, "interval": interval}


def _hpipm(q: dict):
    """HPIPM on ``q`` through CasADi's conic and its buffer: the solution, the call to time and its statistics.

    The buffer holds pointers into numpy's arrays: the call keeps them alive (freed, a later call would read and
    write freed memory: HPIPM then failed in some runs, 92 or 100 iterations instead of 5)."""
    import casadi as ca
    import scipy.sparse as sp

    Hs, As = sp.csc_matrix(q["H"]), sp.csc_matrix(q["A"])

    def pattern(M):
        return ca.Sparsity(M.shape[0], M.shape[1], M.indptr.tolist(), M.indices.tolist())

    N = q["N"]
    qp = ca.conic("rti_hpipm", "hpipm", {"h": pattern(Hs), "a": pattern(As)},
                  {"N": N, "nx": [q["nx"]] * (N + 1), "nu": [*q["nus"], 0], "ng": [0] * N + [1],
                   "error_on_fail": False})
    nvar, rows = q["H"].shape[0], q["A"].shape[0]
    ins = {"h": Hs.data.copy(), "g": q["g"], "a": As.data.copy(), "lba": q["r"], "uba": q["r"], "lbx": q["lo"],
           "ubx": q["hi"], "x0": np.zeros(nvar), "lam_x0": np.zeros(nvar), "lam_a0": np.zeros(rows)}
    outs = {"x": np.zeros(nvar), "cost": np.zeros(1), "lam_a": np.zeros(rows), "lam_x": np.zeros(nvar)}
    buf, run = qp.buffer()
    keep = {k: np.ascontiguousarray(v, float) for k, v in ins.items()}
    for i, n in enumerate(qp.name_in()):
        if n in keep:
            buf.set_arg(i, keep[n].data)
    for i, n in enumerate(qp.name_out()):
        buf.set_res(i, outs[n].data)  # every output: the interface writes them all
    def call():
        run()
        return keep, outs  # held by the closure as long as the call is

    call()
    return outs["x"].copy(), call, buf.stats


def hpipm_timing(rti, prep, dx0: np.ndarray) -> dict:
    """HPIPM against the condensed QP of the same projected blocks (module docstring)."""
    nz, nv, S = rti.nz, rti.nv, rti.ms.problem.n_stages
    q = _stage_qp(rti, prep, dx0)
    x, run, stats = _hpipm(q)
    v = np.zeros(nv)
    v[:S] = x[nz:nz + S]
    for b, k in enumerate(q["interval"]):
        if k >= 0:
            v[rti.ucol[k] + np.arange(rti.ms.nu)] = x[q["uoff"][b]:q["uoff"][b] + rti.ms.nu]
    blk, P = prep.blocks, prep.P
    Q = rti.condensed(P, np.array([_psd(h) for h in blk.H_int]), np.array([_psd(h) for h in blk.H_end]))
    g0 = Q[:nv, nv] + P[-1, :, :nv].T @ blk.grad_f
    from bistiff.ocp.rti import GUESS_TOL

    data = rti.qp.prepare(0.5 * (Q[:nv, :nv] + Q[:nv, :nv].T), g0, Q[:nv, nv + 1:], prep.r_sum, prep.lo, prep.hi,
                          lower=prep.lo >= -GUESS_TOL, upper=prep.hi <= GUESS_TOL)
    ref = rti.qp.solve(data, dx0, predicted=False)

    def best(fn) -> float:
        return min(timeit.repeat(fn, number=5, repeat=5)) / 5 * 1e3

    return {"variables": int(q["H"].shape[0]), "stages": q["N"], "condensed_variables": int(nv),
            "hpipm_ms": best(run),
            "hpipm_iterations": int(stats().get("iter_count", -1)),
            "hpipm_status": str(stats().get("return_status", "")),
            "hpipm_success": bool(stats().get("success")),
            "daqp_condensed_ms": best(lambda: rti.qp.solve(data, dx0, predicted=False)),
            "predicted_ms": best(lambda: rti.qp.solve(data, dx0)), "predicted": rti.qp.solve(data, dx0).path,
            "max_diff": float(np.abs(v - ref.x).max()), "step_size": float(np.abs(ref.x).max())}


def table(d: dict) -> str:
    """The QP of one step three ways (ms)."""
    h = d["hpipm"]
    return "\n".join([
        "| the same QP (blocks projected) | variables | solve (ms) | |", "|---|---|---|---|",
        f"| HPIPM, stage-structured (Riccati, interior point) | {h['variables']} ({h['stages']} stages) | "
        f"{h['hpipm_ms']:.3f} | {h['hpipm_iterations']} iterations; its step differs from daqp's by "
        f"{h['max_diff']:.1e} (the step's size {h['step_size']:.1e}) |",
        f"| daqp, condensed (dense, active set) | {h['condensed_variables']} | {h['daqp_condensed_ms']:.3f} | |",
        f"| the prepared solution, condensed (its KKT check holding) | {h['condensed_variables']} | "
        f"{h['predicted_ms']:.3f} | |"])
