"""bistiff's own NLPs given to the fatrop that ships in the CasADi wheel (a Riccati-structured interior point).

fatrop needs the OCP structure: per node k a state x_k and a control u_k, gap-closing rows x_{k+1} = F(x_k, u_k)
and path rows on (x_k, u_k) only. ``stagewise`` reorders a transcription's decision vector and rows node by node:
an interval's node has x = [X_j, h_j] and u = [Xc_j, U_j]; its gap-closing rows are the continuity and the step
chain; its path rows the collocation defects. One stage's horizon row (N h_0 = t_f) is a path row of the first
node. Several stages' horizon row couples every stage's step (issue 32): there the elapsed time tau is carried
as a state (x = [X_j, h_j, tau_j], tau_{j+1} = tau_j + h_j, tau_0 = 0, tau_end = t_f in place of the horizon
row), and each stage ends in a node x = [X_N, tau] whose control v is the next stage's step
(gap-closing: the jump map, h_0' = v, tau' = tau). Same optimum as bistiff's NLP (the same rows and one more
equation per node); the objective's rows go to the last node.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from bistiff.ocp import IpoptOptions
from bistiff.ocp.attempt import bounds, row_bounds

__all__ = ["stagewise", "Stagewise", "fatrop_solver", "fatrop_run", "fatrop_scan"]


class Stagewise:
    """A transcription's NLP reordered node by node for fatrop (``stagewise``).

    ``order``: per position of the new decision vector z, the bistiff variable there (>= 0) or -m, the m-th new
    variable (``new[m - 1]``: tau or v);
    ``nlp``: x = z, p, f, g (rows in fatrop's order); ``nx``, ``nu``, ``ng`` per node; ``lbx`` ... ``ubg``.
    """

    def __init__(self, tr, problem):
        self.tr, self.problem = tr, problem
        self.elapsed = len(tr.layouts) > 1
        tags = {(stage, kind): (first, n) for stage, kind, first, n in tr.row_tags}
        self.order: list[int] = []  # bistiff index, or -m for the new variable new[m - 1]
        self.new: list[tuple] = []  # per new variable: ("tau", node) or ("v", stage)
        self.rows: list[tuple] = []  # ("g", bistiff row) or a new row: ("tau", node, with step), ("v", k), ("end",)
        self.nx: list[int] = []
        self.nu: list[int] = []
        self.ng: list[int] = []
        placed: set[int] = set()
        K = len(tr.layouts)
        for k, L in enumerate(tr.layouts):
            defects, continuity = tags[(k, "defects")][0], tags[(k, "continuity")][0]
            chain = tags.get((k, "equal steps"), (None, 0))[0]
            for j in range(L.N):
                xs = [*self._X(L, j), L.h.start + j]
                us = [*range(L.Xc.start + j * tr.nx * tr.d, L.Xc.start + (j + 1) * tr.nx * tr.d),
                      *range(L.U.start + j * tr.nu, L.U.start + (j + 1) * tr.nu)]
                dyn = [("g", i) for i in range(continuity + j * tr.nx, continuity + (j + 1) * tr.nx)]
                dyn += [("g", chain + j)] if j < L.N - 1 else []
                path = [("g", i) for i in range(defects + j * tr.nx * tr.d, defects + (j + 1) * tr.nx * tr.d)]
                path += [("g", tr.i_horizon)] if not self.elapsed and j == 0 else []
                self._node(xs, us, dyn, path, step=L.h.start + j, last=False)
            if k < K - 1:  # the stage's end: its control is the next stage's step, through the jump map
                jump = tags[(k + 1, "jump")][0]
                self.new.append(("v", k))
                self._node(self._X(L, L.N), [-len(self.new)],
                           [*(("g", i) for i in range(jump, jump + tr.nx)), ("v", k)], [], step=None, last=False)
            else:
                placed |= {r[1] for r in self.rows if r[0] == "g"} | {tr.i_horizon}
                rest = [i for i in range(tr.lbg.size) if i not in placed]
                self._node(self._X(L, L.N), [], [], [("end",)] * self.elapsed + [("g", i) for i in rest], step=None,
                           last=True)
        kinds = {kind for stage, kind, first, n in tr.row_tags if any(first <= i < first + n for i in rest)}
        if not kinds <= {"objective"}:  # limits at every collocation point are path rows of no single node
            raise NotImplementedError(f"stagewise: rows of kinds {sorted(kinds)} are not placed by node")
        self._symbols()

    def _X(self, L, j: int) -> list[int]:
        return list(range(L.X.start + j * self.tr.nx, L.X.start + (j + 1) * self.tr.nx))

    def _node(self, xs: list[int], us: list[int], dyn: list[tuple], path: list[tuple], step: int | None,
              last: bool) -> None:
        """Append a node: its state (with tau), control, gap-closing rows (with tau's) and path rows."""
        node = len(self.nx)
        if self.elapsed:
            self.new.append(("tau", node))
            xs = [*xs, -len(self.new)]
            dyn = dyn if last else [*dyn, ("tau", node, step)]
        self.order += xs + us
        self.rows += dyn + path
        self.nx.append(len(xs))
        self.nu.append(len(us))
        self.ng.append(len(path))

    def _symbols(self) -> None:
        tr = self.tr
        nz = len(self.order)
        z = ca.SX.sym("z", nz)
        where = {}  # bistiff index or ("tau", node) / ("v", k) -> position in z
        for pos, i in enumerate(self.order):
            where[i if i >= 0 else self.new[-i - 1]] = pos
        w = ca.vertcat(*[z[where[i]] for i in range(tr.nw)])
        F = ca.Function("nlp", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["f"], tr.nlp["g"]]).expand()
        p = ca.SX.sym("p", tr.nlp["p"].numel())
        f, g = F(w, p)
        def tau(node):
            return z[where[("tau", node)]]

        def row(r):
            if r[0] == "g":
                return g[r[1]]
            if r[0] == "tau":  # tau_{n+1} - tau_n - h_n (an interval) or - 0 (a stage's end)
                _, node, step = r
                return tau(node + 1) - tau(node) - (z[where[step]] if step is not None else 0)
            if r[0] == "v":  # the next stage's first step = this end node's control
                nxt = tr.layouts[r[1] + 1]
                return z[where[nxt.h.start]] - z[where[("v", r[1])]]
            return tau(len(self.nx) - 1) - p[0]  # ("end",): the elapsed time is t_f

        self.where = where
        self.rows_of = ca.Function("g", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["g"]])  # bistiff's rows, its order
        self.nlp = {"x": z, "p": p, "f": f, "g": ca.vertcat(*[row(r) for r in self.rows])}
        lbg, ubg = row_bounds(self.tr, self.problem)
        self.lbg = np.array([lbg[r[1]] if r[0] == "g" else (lbg[tr.i_horizon] if r[0] == "end" else 0.0)
                             for r in self.rows])
        self.ubg = np.array([ubg[r[1]] if r[0] == "g" else (ubg[tr.i_horizon] if r[0] == "end" else 0.0)
                             for r in self.rows])
        self.lbx, self.ubx = self.bounds()

    def bounds(self, durations: tuple[float, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """z's bounds: bistiff's (``attempt.bounds``; with ``durations`` the steps pinned), tau_0 = 0."""
        lbw, ubw = bounds(self.tr, self.problem, durations)
        lbx, ubx = self._z(lbw, -np.inf), self._z(ubw, np.inf)
        if self.elapsed:
            lbx[self.where[("tau", 0)]] = ubx[self.where[("tau", 0)]] = 0.0
        return lbx, ubx

    def _z(self, w: np.ndarray, fill: float) -> np.ndarray:
        """bistiff's vector w in z's order, the new variables at ``fill``."""
        return np.array([w[i] if i >= 0 else fill for i in self.order], float)

    def start(self, w0: np.ndarray) -> np.ndarray:
        """z at bistiff's w0: tau the elapsed time of w0's steps, v the next stage's first step."""
        z = self._z(w0, 0.0)
        for entry in (n for n in self.new if n[0] == "v"):
            z[self.where[entry]] = w0[self.tr.layouts[entry[1] + 1].h.start]
        steps = {r[1]: r[2] for r in self.rows if r[0] == "tau"}  # node -> its step's bistiff index, or None
        t = 0.0
        for entry in (n for n in self.new if n[0] == "tau"):
            z[self.where[entry]] = t
            step = steps.get(entry[1])
            t += w0[step] if step is not None else 0.0
        return z

    def bistiff(self, z: np.ndarray) -> np.ndarray:
        """z in bistiff's order (the new variables dropped)."""
        w = np.empty(self.tr.nw)
        w[[i for i in self.order if i >= 0]] = [z[pos] for pos, i in enumerate(self.order) if i >= 0]
        return w


def stagewise(tr, problem) -> Stagewise:
    """``tr``'s NLP (for ``problem``'s bounds, durations free) in fatrop's node order."""
    return Stagewise(tr, problem)


def fatrop_solver(sw: Stagewise, max_iter: int, options: IpoptOptions | None = None) -> ca.Function:
    """CasADi's fatrop plugin on ``sw``'s structure, its barrier and tolerance set as bistiff's Ipopt's."""
    opts = options or IpoptOptions()
    return ca.nlpsol("fatrop", "fatrop", sw.nlp,
                     {"structure_detection": "manual", "N": len(sw.nx) - 1, "nx": sw.nx, "nu": sw.nu, "ng": sw.ng,
                      "equality": list(sw.lbg == sw.ubg), "print_time": False,
                      "fatrop": {"mu_init": opts.mu_init, "tol": opts.tol, "max_iter": max_iter, "print_level": 0}})


def fatrop_run(sw: Stagewise, solver: ca.Function, w0: np.ndarray, par: np.ndarray) -> dict:
    """One fatrop solve from bistiff's w0: wall, status, iterations, v_TCP and the worst row violation."""
    tr = sw.tr
    t = time.perf_counter()
    sol = solver(x0=np.clip(sw.start(w0), sw.lbx, sw.ubx), p=par, lbx=sw.lbx, ubx=sw.ubx, lbg=sw.lbg, ubg=sw.ubg)
    wall = time.perf_counter() - t
    st = solver.stats()
    w = sw.bistiff(np.asarray(sol["x"]).ravel())
    g = np.asarray(sw.rows_of(w, par)).ravel()
    lbg, ubg = row_bounds(tr, sw.problem)
    violation = float(np.max(np.maximum(lbg - g, 0) + np.maximum(g - ubg, 0)))
    # fatrop reports a return flag (0: converged), not an Ipopt status name
    status = "fatrop converged" if st["success"] else f"fatrop return flag {st['fatrop']['return_flag']}"
    return {"wall_s": wall, "status": status, "iterations": int(st["iter_count"]), "v_tcp": float(tr.speed_fn(w)),
            "search_direction_s": st["fatrop"]["compute_sd_time"], "max_violation": violation}


def fatrop_scan(sw: Stagewise, solver: ca.Function, candidates: list[tuple[float, ...]], par: np.ndarray) -> dict:
    """solve()'s switching-time scan with fatrop: each candidate's pinned-duration problem on ``sw`` (the coarse
    grid), from the rollout there as bistiff's scan starts (steps pinned by equal bounds, as Ipopt's scan pins
    them). Wall, how many converged, the iterations of each, and the best converged candidate."""
    from bistiff.ocp.guesses import rollout_guess

    t = time.perf_counter()
    iterations, converged, best = [], 0, None
    for cand in candidates:
        lbx, ubx = sw.bounds(cand)
        z0 = np.clip(sw.start(rollout_guess(sw.tr, sw.problem, cand, coarse=True)), lbx, ubx)
        sol = solver(x0=z0, p=par, lbx=lbx, ubx=ubx, lbg=sw.lbg, ubg=sw.ubg)
        st = solver.stats()
        iterations.append(int(st["iter_count"]))
        converged += bool(st["success"])
        if st["success"] and (best is None or float(sol["f"]) < best[0]):
            best = (float(sol["f"]), cand)
    return {"wall_s": time.perf_counter() - t, "status": f"{converged} of {len(candidates)} converged",
            "iterations": sum(iterations), "per_candidate_iterations": iterations,
            "best": None if best is None else list(best[1]), "v_tcp": float("nan")}  # a scan picks durations
