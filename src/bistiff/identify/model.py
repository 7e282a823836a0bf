"""The parameters an identification fits: names, nominal values, the model's parameter vector, simulation.

Parameters are named with the words of the ``[robustness]`` table: ``mass``, ``inertia``, ``com`` (per link),
``stiffness``, ``spring_inertia`` (per joint), ``motor_lag`` and ``clutch_latency`` (s, one each). The five per
link/joint families are the relative errors e of the uncertain BSA (value = nominal (1 + e), its flows' input
after x and u: ``ErrorParameters``); the motor lag is the time constant of the motor velocity as a state of the
shooting integrator (``bistiff.shooting.integrator``), the clutch latency the delay of every clutch command, which
moves each switch inside its sample interval smoothly. A fit's unknowns p are the free parameters: e for the
families, seconds for the lag and the latency.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from bistiff.actuators.bsa import BsaSystem
from bistiff.actuators.parametric import ErrorParameters
from bistiff.errors import ConfigError
from bistiff.identify.recording import CHANNELS, Recording
from bistiff.model.functions import sx_function
from bistiff.params import ChainParams
from bistiff.shooting.integrator import IntervalMaps

__all__ = ["FAMILIES", "PER_LINK", "TIMES", "Parameter", "ParameterSet", "Predictor", "substeps_for"]

PER_LINK = ("mass", "inertia", "com")
FAMILIES = (*PER_LINK, "stiffness", "spring_inertia")  # the uncertain BSA's error states, in their order
TIMES = ("motor_lag", "clutch_latency")  # s
SCALE_S = 0.01  # the scale of a time parameter (s) in the scaled Jacobian and the damping
SUBSTEP = 5e-4  # s, the longest RK4 step of the interval maps (``substeps_for``)
_MAPS: dict[tuple, IntervalMaps] = {}  # (chain, actuator, lag, substeps, compiled) -> the interval maps


def substeps_for(recordings: list[Recording], shortest_lag: float | None = None) -> int:
    """RK4 steps per sample interval: the longest interval in steps of at most ``SUBSTEP`` (2 at 1 kHz).

    With a motor lag in the model, steps of at most twice its shortest value (RK4 is stable on a decay up to
    2.78 times its time constant).
    """
    longest = max(float(np.max(np.diff(r.t))) for r in recordings)
    step = SUBSTEP if shortest_lag is None else min(SUBSTEP, 2.0 * shortest_lag)
    return max(2, int(np.ceil(longest / step - 1e-9)))


@dataclass(frozen=True)
class Parameter:
    """One scalar parameter: its family, link or joint (0-based; None for a time) and nominal value (SI)."""

    family: str
    index: int | None
    nominal: float

    @property
    def name(self) -> str:
        """``mass1``, ``stiffness2``, ``motor_lag``."""
        return self.family if self.index is None else f"{self.family}{self.index + 1}"

    @property
    def relative(self) -> bool:
        """Fitted as a relative error (the families), not in seconds."""
        return self.family in FAMILIES

    def value(self, p: float) -> float:
        """The physical value of the unknown p."""
        return self.nominal * (1 + p) if self.relative else p

    def unknown(self, value: float) -> float:
        """The unknown p of a physical value."""
        return value / self.nominal - 1 if self.relative else value

    @property
    def scale(self) -> float:
        """The unknown's scale (1 for a relative error, 10 ms for a time)."""
        return 1.0 if self.relative else SCALE_S


class ParameterSet:
    """Every parameter of a BSA robot, which are free, and the values of the others (known, else nominal).

    ``fixed``: name -> physical value of the parameters not fitted (a known value; the lag and latency
    default to 0); ``free``: the names fitted, in this order. ``lag``: the model has the lagged motor velocity
    as a state (a free lag, or a known one > 0).
    """

    def __init__(self, system: BsaSystem, free: list[str], fixed: dict[str, float], *, compiled: bool = False,
                 substeps: int = 2):
        chain = system.chain_params
        if not isinstance(chain, ChainParams):
            raise ConfigError("identify: a planar chain ([[links]] or robot.preset); not a spatial arm, yet")
        links = chain.links
        nominal: dict[str, list[float]] = {
            "mass": [lk.mass for lk in links], "inertia": [lk.inertia for lk in links],
            "com": [lk.length / 2 if lk.com is None else lk.com for lk in links],
            "stiffness": list(system.params.stiffness), "spring_inertia": list(system.params.spring_inertia)}
        self.all = [Parameter(f, i, float(v)) for f in FAMILIES for i, v in enumerate(nominal[f])] + \
            [Parameter(f, None, 0.0) for f in TIMES]
        self.by_name = {p.name: p for p in self.all}
        self.free = [self.by_name[n] for n in free]
        self.system = system
        self.fixed = dict(fixed)
        self.lag = "motor_lag" in free or self.fixed.get("motor_lag", 0.0) > 0
        key = (chain, system.params, self.lag, int(substeps), bool(compiled))
        if key not in _MAPS:  # the symbolic model and its interval maps, built once per robot
            model = ErrorParameters(BsaSystem(chain, system.params, uncertain=True))
            _MAPS[key] = IntervalMaps(model, lag=self.lag, compiled=compiled, substeps=substeps)
        self.maps = _MAPS[key]
        self.model = self.maps.model

    @property
    def names(self) -> list[str]:
        """The free parameters' names."""
        return [p.name for p in self.free]

    def start(self) -> np.ndarray:
        """The unknowns at the nominal values (a free lag at 5 ms, a free latency at 0)."""
        return np.array([0.005 if p.family == "motor_lag" else 0.0 for p in self.free])

    def theta(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """(theta for the interval maps, dtheta/dp, the latency, dlatency/dp) at the unknowns p."""
        pos = {q.name: i for i, q in enumerate(self.free)}
        ne = self.maps.ne
        theta, dtheta = np.zeros(self.maps.ntheta), np.zeros((self.maps.ntheta, len(self.free)))
        for k, q in enumerate(self.all[:ne]):
            if q.name in pos:
                theta[k], dtheta[k, pos[q.name]] = p[pos[q.name]], 1.0
            elif q.name in self.fixed:
                theta[k] = q.unknown(self.fixed[q.name])
        if self.lag:
            if "motor_lag" in pos:
                theta[ne], dtheta[ne, pos["motor_lag"]] = p[pos["motor_lag"]], 1.0
            else:
                theta[ne] = self.fixed["motor_lag"]
        dl = np.zeros(len(self.free))
        if "clutch_latency" in pos:
            dl[pos["clutch_latency"]] = 1.0
            return theta, dtheta, float(p[pos["clutch_latency"]]), dl
        return theta, dtheta, float(self.fixed.get("clutch_latency", 0.0)), dl

    def values(self, p: np.ndarray) -> dict[str, float]:
        """Every parameter's physical value at the unknowns p (free ones fitted, others fixed or nominal)."""
        pos = {q.name: i for i, q in enumerate(self.free)}
        return {q.name: q.value(p[pos[q.name]]) if q.name in pos else self.fixed.get(q.name, q.nominal)
                for q in self.all}


class Predictor:
    """A recording's motion under the model: the interval maps chained over its samples, with sensitivities.

    ``channels``: the measured columns it predicts, from the state and the parameters (``measure``).
    """

    def __init__(self, params: ParameterSet, rec: Recording):
        self.params, self.rec, self.maps = params, rec, params.maps
        names, n = self.maps.state_names, params.model.n
        self.channels = [c for c in (f"{ch}{i + 1}" for ch in CHANNELS for i in range(n)) if c in rec.measured
                         and not (c.startswith("dtheta") and not params.lag)]
        z, th = self.maps.z, self.maps.theta
        out = []
        for c in self.channels:
            base, i = c.rstrip("0123456789"), int(c[len(c.rstrip("0123456789")):]) - 1
            if base == "tau_spring":  # K (1 + e_K) (theta - psi)
                k = params.all.index(params.by_name[f"stiffness{i + 1}"])
                out.append(params.by_name[f"stiffness{i + 1}"].nominal * (1 + th[k]) *
                           (z[names.index(f"theta{i + 1}")] - z[names.index(f"psi{i + 1}")]))
            else:
                out.append(z[names.index(f"omega{i + 1}" if base == "dtheta" else c)])
        y = ca.vertcat(*out)
        self.measure = sx_function("measure", [z, th], [y, ca.jacobian(y, z), ca.jacobian(y, th)],
                                   ["z", "theta"], ["y", "dy_dz", "dy_dtheta"])
        self.y = np.column_stack([rec.measured[c] for c in self.channels])  # (N, channels)
        self._maps: dict[tuple, ca.Function] = {}  # mapped interval maps and measurements, made once

    def intervals(self, latency: float) -> list[tuple]:
        """Per sample interval: (mode, None) or (mode before, mode after, s) where a switch acts inside it."""
        t, rec = self.rec.t, self.rec
        acts = [(tc + latency, before, after) for tc, before, after in rec.switches()]
        out: list[tuple] = []
        mode, i = rec.modes[0], 0
        for k in range(rec.samples - 1):
            if i < len(acts) and acts[i][0] <= t[k]:  # acted at or before this sample (a latency < one sample)
                mode, i = acts[i][2], i + 1
            if i < len(acts) and acts[i][0] <= t[k + 1]:
                s = (acts[i][0] - t[k]) / (t[k + 1] - t[k])
                out.append((acts[i][1], acts[i][2], s))
                mode, i = acts[i][2], i + 1
            else:
                out.append((mode, None, 0.0))
        return out

    def _mapped(self, key: tuple, m: int, jacobians: bool) -> ca.Function:
        """The interval map of a plan entry, mapped over m intervals (made once per entry kind and m)."""
        if (key, m, jacobians) not in self._maps:
            fn = self.maps.step(key[0], jacobians) if key[1] is None else self.maps.switch(key[0], key[1], jacobians)
            self._maps[key, m, jacobians] = fn.map(m)
        return self._maps[key, m, jacobians]

    def shoot(self, nodes: np.ndarray, bounds: np.ndarray, p: np.ndarray, plan: list[tuple], *,
              sensitivities: bool = True) -> tuple:
        """Every segment from its node (segment j: samples bounds[j] to bounds[j + 1]), all segments at once.

        Returns the states at every sample Z (N, nz), their sensitivities to their segment's node S (N, nz, nz)
        and to p P (N, nz, np) (a segment's first sample is its node), and each segment's end: Z_end (J, nz),
        S_end, P_end. Intervals of the same kind at the same position in their segments are one mapped call.
        ``sensitivities = False``: the states alone (S and P are zero), for a trial step.
        """
        theta, dth, _, dl = self.params.theta(p)
        nz, npar, segs = self.maps.nz, len(p), len(bounds) - 1
        t, u, N = self.rec.t, self.rec.u, self.rec.samples
        Z = np.zeros((N, nz))
        S, P = (np.zeros((N, nz, nz)), np.zeros((N, nz, npar))) if sensitivities else (np.zeros((N, 0, 0)),) * 2
        cur, cS = np.array(nodes, float), np.repeat(np.eye(nz)[None], segs, axis=0)
        cP = np.zeros((segs, nz, npar))
        lengths = np.diff(bounds)
        for i in range(int(lengths.max())):
            active = np.flatnonzero(lengths > i)
            ks = bounds[active] + i
            Z[ks] = cur[active]
            if sensitivities:
                S[ks], P[ks] = cS[active], cP[active]
            groups: dict[tuple, list[int]] = {}
            for a, k in zip(active, ks, strict=True):
                groups.setdefault(plan[k][:2], []).append(int(a))
            for key, members in groups.items():
                idx = np.array(members)
                k = bounds[idx] + i
                m, h = idx.size, t[k + 1] - t[k]
                args = [cur[idx].T, u[k].T, theta, h[None, :]]
                if key[1] is not None:
                    args.append(np.array([[plan[kk][2] for kk in k]]))
                out = self._mapped(key, m, sensitivities)(*args)
                if not sensitivities:
                    cur[idx] = np.asarray(out if isinstance(out, ca.DM) else out[0]).T
                    continue
                A = np.asarray(out[1]).reshape(nz, m, nz).transpose(1, 0, 2)
                B = np.asarray(out[2]).reshape(nz, m, -1).transpose(1, 0, 2) @ dth
                if key[1] is not None:
                    B = B + np.asarray(out[3]).T[:, :, None] * (dl[None, None, :] / h[:, None, None])
                cur[idx] = np.asarray(out[0]).T
                cS[idx] = A @ cS[idx]
                cP[idx] = A @ cP[idx] + B
        Z[N - 1] = cur[-1]
        if sensitivities:
            S[N - 1], P[N - 1] = cS[-1], cP[-1]
        return Z, S, P, cur, cS, cP

    def predict(self, Z: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The channels at the states Z (N, nz) and their Jacobians in z (N, ch, nz) and theta (N, ch, ntheta)."""
        theta = self.params.theta(p)[0]
        N, nc = Z.shape[0], len(self.channels)
        key = ("measure", N)
        if key not in self._maps:
            self._maps[key] = self.measure.map(N)
        y, dz, dt = self._maps[key](Z.T, theta)
        return (np.asarray(y).T, np.asarray(dz).reshape(nc, N, -1).transpose(1, 0, 2),
                np.asarray(dt).reshape(nc, N, -1).transpose(1, 0, 2))
