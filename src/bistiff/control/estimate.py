"""On-line estimation of a plant's parameter errors from its measured motion: an adaptive MPC's model.

The model is the uncertain BSA (``BsaSystem(..., uncertain=True)``: the relative errors e of every link's mass,
inertia and centre of mass and every joint's stiffness and spring inertia as constant states). Between two
inner samples k, k + 1 (dt apart, in one clutch mode, no switch between them) the measured states predict each
other through one RK4 step of the model's own flow, the motors moving at the velocity their measured angles
show, (theta_k+1 - theta_k) / dt (so a lagged motor needs no model of its lag):

    x_k+1 = Phi_p(x_k, e) + noise,    J_k = dPhi_p / de

over the states the motion shows (the spring and link angles and rates; the motor angles are the input). The
estimate is the maximum a posteriori one of these measurements with the prior e ~ N(0, diag(prior_std^2)) and
the measurement noise ``noise_std`` (at least ``RESIDUAL_FLOOR``: the one-step prediction's own error), found
by Gauss-Newton steps over every pair so far, each re-linearising them all at the last estimate, one per
``update`` (one per MPC re-plan), clipped to ``LIMIT``. Directions the motion has not excited keep the prior's
value (zero). A spring-torque sensor (``add_torque``: a torque sensor at each spring, or the motor current with
the rotor's inertia and friction compensated) adds the readings tau = K (1 + e_stiffness) (theta - psi) + noise
(``torque_std``, at least ``TORQUE_FLOOR``), the model's own spring-torque measure at the measured state: what
shows a spring's stiffness while it is wound against its brake, when no state depends on it.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from bistiff.actuators.base import System
from bistiff.actuators.bsa import BsaSystem
from bistiff.actuators.parametric import ErrorParameters
from bistiff.control.replan import Replanner
from bistiff.hybrid.modes import Mode
from bistiff.nlp.kkt import Buffered
from bistiff.ocp.result import OcpResult
from bistiff.shooting.integrator import rk4

__all__ = ["ErrorEstimator", "Adaptation", "torque_sensor", "RESIDUAL_FLOOR", "TORQUE_FLOOR", "LIMIT", "CHUNK"]

RESIDUAL_FLOOR = 2e-5  # rad, rad/s: above the one-step prediction's largest error at the true errors (a lagged
# motor's velocity varies within a step; with the shipped study's 10 ms lag: tests/control/test_estimate.py)
TORQUE_FLOOR = 1e-3  # Nm: a spring-torque reading's noise at least this (a noiseless sensor, a finite weight)
CHUNK = 64  # pairs per evaluation of the mapped prediction
LIMIT = 0.5  # |e| at most: an estimate is clipped to a parameter between half and 1.5 times its model's value


class ErrorEstimator:
    """The MAP estimate of an uncertain model's error states from measured pairs (module docstring)."""

    def __init__(self, model: BsaSystem, dt: float, prior_std: np.ndarray, noise_std: float = 0.0,
                 compiled: bool = False, torque_std: float = 0.0):
        if not model.uncertain:
            raise ValueError("model: an uncertain BsaSystem (uncertain=True), whose error states are estimated")
        self.model, self.dt = model, float(dt)
        self.n_e = model.design_slice().stop - model.design_slice().start
        prior = np.asarray(prior_std, float).ravel()
        if prior.size != self.n_e or not np.all(prior > 0):
            raise ValueError(f"prior_std: {prior.size} values for {self.n_e} error states, each > 0")
        self.nx = model.design_slice().start  # the plant's states (the model's without its error states)
        names = model.state_names
        self.rows = np.array([i for i in range(self.nx) if not names[i].startswith("theta")])  # what is measured
        self.theta = np.array([names.index(f"theta{i + 1}") for i in range(model.n)])
        self.prior = np.diag(1.0 / prior ** 2)  # the prior's information
        self.w = 1.0 / max(float(noise_std), RESIDUAL_FLOOR) ** 2
        self.w_torque = 1.0 / max(float(torque_std), TORQUE_FLOOR) ** 2
        self._torques: list[tuple[np.ndarray, np.ndarray]] = []  # (measured state, spring-torque reading)
        self.e = np.zeros(self.n_e)
        self._pairs: dict[Mode, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
        self._stacked: dict[Mode | None, tuple[np.ndarray, ...]] = {}  # ``_rows``: the readings as arrays
        self._maps: dict[Mode | None, Buffered] = {}  # None: the torque readings'
        self.compiled = bool(compiled)  # the mapped prediction as machine code (``bistiff.nlp.compiled``)

    @property
    def pairs(self) -> int:
        """Measurement pairs so far."""
        return sum(len(v) for v in self._pairs.values())

    @property
    def torques(self) -> int:
        """Spring-torque readings so far (``add_torque``)."""
        return len(self._torques)

    def _step(self, mode: Mode) -> ca.Function:
        """(x, e, u) -> (the RK4 step's state, its Jacobian in e) over dt in ``mode``."""
        x, e, u = ca.SX.sym("x", self.nx), ca.SX.sym("e", self.n_e), ca.SX.sym("u", self.model.nu)
        x1 = rk4(self.model.flow(mode).f, ca.vertcat(x, e), u, self.dt, 1)[:self.nx]
        return ca.Function("estimate_step_" + mode.name.replace("-", "_"), [x, e, u],
                           [x1, ca.densify(ca.jacobian(x1, e))])

    def _torque(self) -> ca.Function:
        """(x, e) -> (the model's spring torques, their Jacobian in e)."""
        x, e = ca.SX.sym("x", self.nx), ca.SX.sym("e", self.n_e)
        tau = self.model.measures(None)["spring_torque"](ca.vertcat(x, e), ca.DM.zeros(self.model.nu))
        return ca.Function("estimate_torque", [x, e], [tau, ca.densify(ca.jacobian(tau, e))])

    def _mapped(self, mode: Mode | None) -> Buffered:
        """``_step`` mapped over ``CHUNK`` pairs (one e for all), built once per mode, through its buffers.

        Compiled (``bistiff.nlp.compiled``) if the estimator is: the same values to the last bit.
        """
        if mode not in self._maps:
            from bistiff.nlp.compiled import compiled

            fn = (self._torque() if mode is None else self._step(mode)).map(CHUNK)  # None: the torque readings'
            self._maps[mode] = Buffered(compiled(fn) if self.compiled else fn)
        return self._maps[mode]

    def build(self, modes, torque: bool = False) -> None:
        """The predictions of these modes (and with ``torque`` the torque readings') built now, not when used."""
        for mode in [*modes, *([None] if torque else [])]:
            if mode is None or isinstance(mode, Mode):
                self._mapped(mode)

    def add_torque(self, x: np.ndarray, tau: np.ndarray) -> None:
        """One spring-torque reading ``tau`` (Nm, per joint) at the measured state ``x``."""
        self._torques.append((np.asarray(x, float).ravel()[:self.nx], np.asarray(tau, float).ravel()))

    def add(self, x0: np.ndarray, x1: np.ndarray, mode: Mode) -> None:
        """One pair of measured states dt apart in ``mode`` (no switch between them)."""
        x0, x1 = np.asarray(x0, float).ravel()[:self.nx], np.asarray(x1, float).ravel()[:self.nx]
        self._pairs.setdefault(mode, []).append((x0, x1, (x1[self.theta] - x0[self.theta]) / self.dt))

    def _rows(self, mode: Mode | None) -> tuple[np.ndarray, ...]:
        """The readings of ``mode`` as arrays, one row a reading, the new ones stacked on.

        A mode's pairs (x0, x1, u); None's: the torque readings (x, tau).
        """
        items = self._torques if mode is None else self._pairs[mode]
        have = self._stacked.get(mode)
        done = 0 if have is None else have[0].shape[0]
        if done < len(items):
            new = [np.array([p[j] for p in items[done:]]) for j in range(len(items[0]))]
            self._stacked[mode] = tuple(new) if have is None else \
                tuple(np.concatenate([a, b]) for a, b in zip(have, new, strict=True))
        return self._stacked[mode]

    def update(self) -> np.ndarray:
        """One Gauss-Newton step of the MAP estimate over every pair so far, from the last estimate.

        Clipped to ``LIMIT``; each call (each re-plan) refines it as the pairs grow.
        """
        A, g = self.prior.copy(), self.prior @ self.e  # the prior's information and gradient at e
        for mode in self._pairs:
            x0s, x1s, us = self._rows(mode)
            self._information(A, g, self._mapped(mode), x0s, us, x1s, self.rows, self.w)
        if self._torques:
            xs, taus = self._rows(None)
            self._information(A, g, self._mapped(None), xs, None, taus, np.arange(self.model.n), self.w_torque)
        self.e = np.clip(self.e - np.linalg.solve(A, g), -LIMIT, LIMIT)
        return self.e.copy()


    def _information(self, A: np.ndarray, g: np.ndarray, F: Buffered, xs: np.ndarray, us: np.ndarray | None,
                     measured: np.ndarray, rows: np.ndarray, w: float) -> None:
        """Add to A, g the Gauss-Newton terms (weight w) of ``measured`` (one row a reading) against F at e.

        F(x, e[, u]) -> (prediction, its Jacobian in e), mapped over ``CHUNK`` readings; ``rows``: its outputs
        that are measured.
        """
        n_e, P = self.n_e, len(xs)
        for i in range(0, P, CHUNK):
            m = min(CHUNK, P - i)
            take = np.minimum(np.arange(i, i + CHUNK), i + m - 1)  # the last reading repeated to fill the chunk
            # the inputs' nonzeros column by column: reading after reading
            pred, J = F(xs[take].ravel(), np.tile(self.e, CHUNK), *([] if us is None else [us[take].ravel()]))
            ny = pred.size // CHUNK
            r = (measured[i:i + m] - pred.reshape(CHUNK, ny)[:m]).T[rows]  # (rows, readings)
            # CHUNK Jacobians side by side: reading p's column i at p * n_e + i
            J = J.reshape(CHUNK, n_e, ny).transpose(2, 0, 1)[rows, :m]
            A += w * np.einsum("rpi,rpj->ij", J, J)
            g -= w * np.einsum("rpi,rp->i", J, r)


def torque_sensor(plant: System):
    """The plant's true spring torques at its state, x -> (n,) Nm (what a spring-torque sensor reads, noiseless)."""
    fn, u0 = plant.measures(None)["spring_torque"], np.zeros(plant.nu)
    return lambda x: np.asarray(fn(x, u0), float).ravel()


class Adaptation:
    """What an estimating MPC adds (``MpcOptions.estimate``): the model with its errors as parameters, the estimator.

    ``problem`` and ``plan`` are the MPC's problem and plan on ``ErrorParameters`` of the uncertain model (errors
    zero: the nominal optimum, its NLP the nominal's size; the plan re-solved warm there once, before the motion,
    for its multipliers); ``observe`` feeds each measured state, ``updated`` gives the model at the estimate from
    every pair so far (a re-plan's system).
    """

    def __init__(self, replanner: Replanner, plan: OcpResult, dt: float, *, noise_std: float, sensor=None,
                 seed: int = 0):
        """The estimator of the nominal MPC's ``replanner``.

        Its problem, method and options; ``MpcOptions``' prior, ``compiled`` and ``torque_noise``. ``dt``: the inner
        samples' spacing; ``noise_std``: the states' measurement noise; ``sensor``: the plant's torques at its state
        (``torque_sensor``) or None.
        """
        from bistiff.ocp.warm import resolve

        problem, method, options, mpc = replanner.problem, replanner.method, replanner.options, replanner.mpc
        system = problem.system
        if not isinstance(system, BsaSystem) or system.design is not None or system.motor_lag > 0 or \
                system.uncertain:
            raise ValueError("mpc estimate: a plain BsaSystem's plan (no design, error or motor-lag states)")
        prior, compiled, torque_std = mpc.estimate_prior, mpc.kkt_compiled, mpc.torque_noise or 0.0
        cache = system.cache("uncertain model")  # one per system: its NLPs and solvers are built once
        if "model" not in cache:
            cache["model"] = ErrorParameters(BsaSystem(system.chain_params, system.params, uncertain=True))
        self.model: ErrorParameters = cache["model"]
        n = system.n
        self.estimator = ErrorEstimator(self.model.model, dt, np.repeat(np.asarray(prior, float), n), noise_std,
                                        compiled, torque_std)
        self.estimator.build(problem.modes, sensor is not None)  # before the motion: a re-plan's time is its solve's
        # a spring-torque sensor: the plant's torques at its state (``torque_sensor``), its noise, the readings
        self.sensor, self.torque_std = sensor, float(torque_std)
        self.rng = np.random.default_rng([seed, 1])  # the readings' noise, apart from the states'
        self.readings: list[np.ndarray] = []
        self.problem = problem.with_(system=self.model, x0=problem.rest_or_x0())
        plans = cache.setdefault("plans", {})  # the plan's re-solve, kept: a study's runs share one plan
        key = (id(plan), repr(problem), repr(method), repr(options))
        if key not in plans or plans[key][0] is not plan:
            plans[key] = (plan, resolve(self.problem, plan, method, options, throw=True))
        self.plan = plans[key][1]
        self.last: tuple[np.ndarray, object] | None = None  # the last measurement and its mode
        self.observe_seconds = 0.0  # the inner loop's time in ``observe`` (not a re-plan's: not in its step time)

    def sense(self, x: np.ndarray) -> None:
        """The torque sensor's reading of the plant's state at an inner sample (none without a sensor)."""
        if self.sensor is not None:
            start = time.perf_counter()
            tau = self.sensor(x)
            self.readings.append(tau + self.rng.normal(0.0, self.torque_std, tau.size) if self.torque_std > 0
                                 else tau)
            self.observe_seconds += time.perf_counter() - start

    def observe(self, x_hat: np.ndarray, mode: object, usable: bool, k: int | None = None) -> None:
        """A measured state at an inner sample (``k``: its index, for the torque reading of that sample).

        The pair with the last one is used if both are ``usable`` (the same mode, no switch or clutch ramp
        between them); a torque reading in any case.
        """
        start = time.perf_counter()
        if usable and self.last is not None and self.last[1] == mode and isinstance(mode, Mode):
            self.estimator.add(self.last[0], x_hat, mode)
        if self.sensor is not None and k is not None:
            self.estimator.add_torque(x_hat, self.readings[k])
        self.last = (x_hat, mode) if usable else None
        self.observe_seconds += time.perf_counter() - start

    def summary(self) -> dict:
        """The final estimate per error state, the pairs used and the inner loop's time in ``observe`` (s, in all)."""
        e = self.estimator.e
        return {"estimate": dict(zip(self.model.error_names, e.tolist(), strict=True)),
                "pairs": self.estimator.pairs, "torque_readings": self.estimator.torques,
                "observe_seconds": self.observe_seconds}

    def updated(self) -> ErrorParameters:
        """The model at the estimate from every pair so far (one Gauss-Newton step further: ``update``)."""
        return self.model.at(self.estimator.update())
