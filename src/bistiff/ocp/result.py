"""Optimal-control results: immutable, queried by name, never by slicing a flat decision vector."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from bistiff.actuators.base import System
from bistiff.errors import SolveFailed
from bistiff.hybrid.modes import Mode
from bistiff.simulate.inputs import Controls, Schedule, write_controls_csv
from bistiff.simulate.trajectory import Trajectory

__all__ = ["OcpResult", "SolveFailed", "StageSolution", "REPLAY_SAMPLES"]

REPLAY_SAMPLES = 10  # samples per control interval of a replay (what the figures and exports show)


@dataclass(frozen=True)
class StageSolution:
    """One stage of an optimal trajectory: its mode, timing and collocation values."""

    mode: Mode | None
    t_start: float  # s, absolute
    duration: float  # s
    X: np.ndarray  # (nx, N + 1) states at the interval boundaries
    Xc: np.ndarray  # (nx, N d) states at the collocation points
    U: np.ndarray  # (nu, N) controls, constant per interval
    _tau: np.ndarray | None = field(default=None, repr=False)  # collocation points on [0, 1]

    @property
    def N(self) -> int:
        """Number of intervals."""
        return self.U.shape[1]

    @property
    def grid(self) -> np.ndarray:
        """Times of the interval boundaries (N + 1,), s."""
        return self.t_start + self.duration * np.arange(self.N + 1) / self.N

    def at_normalised(self, s: np.ndarray) -> np.ndarray:
        """States (nx, K) from the collocation polynomials at normalised stage times ``s`` in [0, 1], exactly.

        A time on an interval's start is that node's state (the polynomial of the interval it starts).
        """
        s = np.asarray(s, float)
        j = np.clip(np.floor(s * self.N + 1e-9).astype(int), 0, self.N - 1)
        local = s * self.N - j
        d = self.Xc.shape[1] // self.N
        nx = self.X.shape[0]
        # every interval's polynomial values (nx, N, d + 1): its start node, then its collocation points
        Z = np.concatenate([self.X[:, :-1, None], self.Xc.reshape(nx, self.N, d)], axis=2)
        out = np.einsum("xkd,kd->xk", Z[:, j, :], _lagrange_basis(np.concatenate([[0.0], self._tau]), local))
        on_node = np.abs(local) < 1e-12
        out[:, on_node] = self.X[:, j[on_node]]
        out[:, s >= 1.0 - 1e-12] = self.X[:, [-1]]
        return out

    def sample_normalised(self, per_interval: int = 8,
                          tau: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """States from the collocation polynomials at normalised stage times s in [0, 1].

        (s (K,), X (nx, K)). ``tau`` are the collocation points (default: from the stored Xc count).
        """
        d = self.Xc.shape[1] // self.N
        tau = self._tau if tau is None else tau
        pts = np.concatenate([[0.0], tau])
        taus = np.linspace(0.0, 1.0, per_interval + 1)
        L = _lagrange_basis(pts, taus)
        ss, xs = [], []
        for j in range(self.N):
            Z = np.column_stack([self.X[:, j], self.Xc[:, j * d:(j + 1) * d]])
            vals = Z @ L.T
            vals[:, -1] = self.X[:, j + 1]
            s = (j + taus) / self.N
            if j > 0:
                s, vals = s[1:], vals[:, 1:]
            ss.append(s)
            xs.append(vals)
        return np.concatenate(ss), np.hstack(xs)


@dataclass(frozen=True)
class OcpResult:
    """The solution of an OcpProblem by a method: what Ipopt said, and the trajectory it found."""

    status: str  # Ipopt's return status, e.g. "Solve_Succeeded"
    success: bool
    iterations: int
    solve_seconds: float  # wall time of the Ipopt call(s)
    objective: float
    v_tcp: float  # m/s, TCP speed at t_f of the optimised trajectory
    effort: float  # integral of the scaled squared inputs
    stages: tuple[StageSolution, ...]
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    tau: np.ndarray  # collocation points on [0, 1]
    x0: np.ndarray  # the initial state (free components such as the VSA's k0 as optimised)
    history: tuple[dict, ...] = ()  # every Ipopt call on the way (strategy steps), for the record
    reported_step: str = ""  # the strategy step whose solution this is ("free durations", "fixed durations")
    durations_optimised: bool = True  # False when the durations were pinned or the free-duration step failed
    # per limit kind (bistiff.ocp.problem.LIMIT_KINDS), the largest magnitude per joint over the collocation
    # points of the solution (whether or not the problem limits it), e.g. the clutch torques held
    peaks: dict = field(default_factory=dict)
    # Ipopt's multipliers of the reported call (lam_x, lam_g): a neighbouring problem's dual warm start
    # (``bistiff.ocp.warm``); None for results made otherwise (e.g. a rest_first padding)
    multipliers: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def max_clutch_torque(self) -> float | None:
        """The largest torque any engaged clutch transmits at a collocation point (Nm); None without clutches."""
        vals = [v for k in ("brake_torque", "coupling_torque") for v in self.peaks.get(k, ())]
        return max(vals) if vals else None

    @property
    def mode_sequence(self) -> tuple[Mode | None, ...]:
        """The mode of every stage."""
        return tuple(s.mode for s in self.stages)

    @property
    def durations(self) -> tuple[float, ...]:
        """Stage durations, s."""
        return tuple(s.duration for s in self.stages)

    @property
    def switch_times(self) -> tuple[float, ...]:
        """Absolute times at which a new mode starts, s."""
        return tuple(b.t_start for a, b in zip(self.stages, self.stages[1:], strict=False) if b.mode != a.mode)

    @property
    def t_f(self) -> float:
        """The horizon, s (free when the problem has t_f_bounds)."""
        last = self.stages[-1]
        return last.t_start + last.duration

    def rest_first(self, pad: float, *, exact: bool = True) -> OcpResult:
        """The same motion started ``pad`` seconds later, after resting at the initial state with zero input.

        Only meaningful when the initial state is an equilibrium under zero input (at rest, springs relaxed,
        hanging: the problems' default); then the padded motion reaches the same final state at the same
        cost, which makes it an upper bound (and a start) for a longer horizon. ``exact``: the rest is a stage
        of its own (in the first stage's mode), so the horizon is exactly ``t_f + pad``; else it is prepended
        to the first stage on that stage's interval length (one stage per mode, as an initial guess for a
        problem of the same stages wants; the horizon then within half an interval of ``t_f + pad``).
        """
        if not pad > 0:
            raise ValueError(f"pad = {pad}: must be > 0 s")
        s0 = self.stages[0]
        h0 = s0.duration / s0.N
        n_pad = max(1, round(pad / h0))
        d = s0.Xc.shape[1] // s0.N
        x0 = s0.X[:, :1]
        rest = StageSolution(mode=s0.mode, t_start=0.0, duration=pad if exact else n_pad * h0,
                             X=np.repeat(x0, n_pad + 1, axis=1), Xc=np.repeat(x0, n_pad * d, axis=1),
                             U=np.zeros((s0.U.shape[0], n_pad)), _tau=s0._tau)
        shift = rest.duration
        moved = tuple(replace(st, t_start=st.t_start + shift) for st in self.stages)
        if exact:
            stages = (rest, *moved)
        else:
            first = replace(moved[0], t_start=0.0, duration=s0.duration + shift, X=np.hstack([rest.X[:, :-1], s0.X]),
                            Xc=np.hstack([rest.Xc, s0.Xc]), U=np.hstack([rest.U, s0.U]))
            stages = (first, *moved[1:])
        record = {"step": "rest then shorter", "source_t_f": self.t_f, "pad": shift}
        return replace(self, stages=stages, iterations=0, solve_seconds=0.0, history=(record,),
                       reported_step="rest then shorter", durations_optimised=False, multipliers=None)

    def with_motor_velocity(self, system: System, omega0: ArrayLike | None = None) -> OcpResult:
        """The result of a system without a motor-lag state as a start for ``system``, the same with one.

        The motor velocities omega (``System.lag_slice``) are the commands held (each interval's on its nodes
        and collocation points, the last one's at the stage end); the initial state's are ``omega0`` (default
        zero: the motor at rest). No multipliers (the problem is another); a result with a lag state is
        returned as is.
        """
        sl = system.lag_slice()
        if self.x0.size == system.nx:
            return self
        if self.x0.size + (sl.stop - sl.start) != system.nx:
            raise ValueError(f"with_motor_velocity: a result of {self.x0.size} states is no start for the "
                             f"{system.nx}-state system")
        stages = []
        for st in self.stages:
            d = st.Xc.shape[1] // st.N
            nodes = np.hstack([st.U, st.U[:, -1:]])
            stages.append(replace(st, X=np.insert(st.X, [sl.start] * st.U.shape[0], nodes, axis=0),
                                  Xc=np.insert(st.Xc, [sl.start] * st.U.shape[0], np.repeat(st.U, d, axis=1), axis=0)))
        omega = np.zeros(system.nu) if omega0 is None else np.asarray(omega0, float)
        return replace(self, stages=tuple(stages), x0=system.with_motor_velocity(self.x0, omega), multipliers=None,
                       state_names=tuple(system.state_names))

    def without_motor_velocity(self, system: System) -> OcpResult:
        """A result of ``system`` (with a motor-lag state) as one of the same system without it.

        Its motion and commands kept, the motor velocities dropped: what a plant that lags by itself (a controller's
        loop, ``bistiff.control.plant_loop``) plays to make that motion. No multipliers (the problem is another).
        """
        sl = system.lag_slice()
        if sl.stop == sl.start:
            return self
        keep = np.r_[0:sl.start, sl.stop:system.nx]
        return replace(self, stages=tuple(replace(st, X=st.X[keep], Xc=st.Xc[keep]) for st in self.stages),
                       x0=system.without_motor_velocity(self.x0), multipliers=None,
                       state_names=tuple(n for n in self.state_names if n not in system.lag_names()))

    def after_first_stage(self) -> OcpResult:
        """The plan without its first stage, timed from that stage's end (what remains once it has been played)."""
        T0 = self.stages[0].duration
        return replace(self, stages=tuple(replace(st, t_start=st.t_start - T0) for st in self.stages[1:]))

    def controls(self) -> Controls:
        """The optimised piecewise-constant controls on their grid, for replay.

        Built once per result (a closed loop reads them at every sample); the result is immutable, so is this.
        """
        cached = self.__dict__.get("_controls")
        if cached is None:
            cached = self._build_controls()
            object.__setattr__(self, "_controls", cached)  # not a field: ``replace`` builds its own
        return cached

    def _build_controls(self) -> Controls:
        times = [self.stages[0].t_start]
        values: list[np.ndarray] = []
        for s in self.stages:
            grid = s.grid
            times.extend(grid[1:])
            values.extend(s.U.T)
        return Controls(np.array(times), np.array(values))

    def schedule(self) -> Schedule | None:
        """The switching schedule of the stages' modes (None without clutches)."""
        modes = [s.mode for s in self.stages]
        if any(m is None for m in modes):
            return None
        entries: list[tuple[float, Mode]] = []
        for st, m in zip(self.stages, modes, strict=True):
            if m is not None and (not entries or entries[-1][1] != m):
                entries.append((st.t_start, m))
        return Schedule(tuple(entries))

    def replay(self, system: System, *, x0: ArrayLike | None = None,
               samples_per_interval: int = REPLAY_SAMPLES) -> Trajectory:
        """The controls and schedule run in the event-driven simulator: the check of every optimum.

        On ``system`` from ``x0`` (default the solution's initial state), ``samples_per_interval`` samples
        recorded per control interval.
        """
        from bistiff.simulate.ideal import simulate

        start = self.x0 if x0 is None else np.asarray(x0, float)
        return simulate(system, start, self.controls(), self.schedule(), samples_per_interval=samples_per_interval)

    def control_rows(self) -> list[dict]:
        """One row per control interval: t_start, t_end, mode, u1..um (the controls CSV)."""
        rows = []
        for s in self.stages:
            g = s.grid
            for j in range(s.N):
                row: dict[str, float | str] = {"t_start": float(g[j]), "t_end": float(g[j + 1])}
                if s.mode is not None:
                    row["mode"] = s.mode.name
                for i in range(s.U.shape[0]):
                    row[f"u{i + 1}"] = float(s.U[i, j])
                rows.append(row)
        return rows

    def write_controls_csv(self, path: str | Path, *, t_f: float | None = None) -> None:
        """Write the controls CSV (t_start,t_end[,mode],u1..um); written to a temporary name, then renamed.

        ``t_f``: the problem's fixed horizon, where the last interval ends exactly (``simulate.inputs``).
        """
        write_controls_csv(path, self.control_rows(), t_f=t_f)

    def sample(self, name: str, *, grid: str = "dense", per_interval: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """One state or input by name, as (t (K,), values (K,)), in the spirit of rockit's ``sol.sample``.

        grid
            "control": the interval boundaries of every stage; "dense": ``per_interval`` points per interval
            from the collocation polynomials (inputs: their constant value on each interval). Each stage
            boundary appears twice, before and after its jump.
        """
        if grid not in ("control", "dense"):
            raise ValueError(f"grid = {grid!r}: must be 'control' or 'dense'")
        if name in self.state_names:
            i, is_state = self.state_names.index(name), True
        elif name in self.input_names:
            i, is_state = self.input_names.index(name), False
        else:
            raise KeyError(f"no state or input {name!r}; states are {', '.join(self.state_names)}, inputs "
                           f"{', '.join(self.input_names)}")
        ts, vs = [], []
        for s in self.stages:
            sn, X = s.sample_normalised(per_interval if grid == "dense" else 1, self.tau)
            ts.append(s.t_start + s.duration * sn)
            if is_state:
                vs.append(X[i])
            else:  # the constant input of the interval a sample starts or lies in (the stage's end: the last)
                k = np.minimum(np.floor(sn * s.N + 1e-9).astype(int), s.N - 1)
                vs.append(s.U[i, k])
        return np.concatenate(ts), np.concatenate(vs)

    def to_dict(self) -> dict:
        """Plain-data view (Ipopt's status, the objective, speed, durations, strategy history), for summary.json."""
        return {
            "ipopt_status": self.status, "success": self.success, "iterations": self.iterations,
            "solve_seconds": self.solve_seconds, "objective": self.objective, "v_tcp": self.v_tcp,
            "effort": self.effort, "mode_sequence": [m.name if m else "" for m in self.mode_sequence],
            "durations": list(self.durations), "switch_times": list(self.switch_times),
            "reported_step": self.reported_step, "durations_optimised": self.durations_optimised,
            "history": list(self.history),
        }


def _lagrange_basis(pts: np.ndarray, at: np.ndarray) -> np.ndarray:
    L = np.ones((at.size, pts.size))
    for j, pj in enumerate(pts):
        for m, pm in enumerate(pts):
            if m != j:
                L[:, j] *= (at - pm) / (pj - pm)
    return L

