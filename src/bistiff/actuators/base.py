"""The interface every robot + actuator system offers to the simulator, the optimiser and the analysis.

A system is built once: its symbols ``x`` (state) and ``u`` (input) and, per mode, a flow map
f_p(x, u) and a jump map g_p(x^-) into that mode, all as expanded SX CasADi Functions. Systems without
clutches have a single mode whose jump map is the identity.

Functions shared by all systems (each takes (x, u); u is unused where the quantity is a state function):
    energy(x, u)       -> [link_kinetic, spring_kinetic, gravity_potential, spring_potential_1..n]  (J)
    motor_power(x, u)  -> power each actuator's motor(s) put into the system, per joint (W)
    spring_power(x, u) -> [P_out, dE_s, P_in] per joint (W), Section II-D
    tcp(x, u)          -> [TCP position (2), TCP velocity (2), TCP speed]
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from bistiff.actuators.constants import ConstantStates, DesignParameter
from bistiff.errors import expect
from bistiff.hybrid.modes import Mode, all_modes
from bistiff.model.chain import Chain
from bistiff.model.functions import sx_function
from bistiff.model.spatial import SpatialChain, SpatialChainParams
from bistiff.params import ActuatorKind, ChainParams, DesignSpace

__all__ = ["System", "Flow", "DesignParameter", "clear_system_caches", "flow_call"]

LOAD_TOL = 1e-9  # Nm: a gravity torque below this loads no joint (``System.gravity_torques``)
_CACHED: weakref.WeakSet = weakref.WeakSet()  # the systems that hold caches (``System.cache``)


def clear_system_caches(name: str) -> None:
    """Drop the cache ``name`` of every live system (``bistiff.clear_caches``)."""
    for system in list(_CACHED):
        system.__dict__.get("_caches", {}).pop(name, None)


def flow_call(fn: ca.Function, flow: Any, *args: Any) -> Any:
    """``fn(*args)``, with the flow parameters ``flow`` after them where ``fn`` takes them.

    ``flow`` is one vector (an NLP's symbol or a system's values): the jumps and measures of ``ErrorParameters``
    take it, ``SmoothFriction``'s do not.
    """
    return fn(*args, flow) if fn.n_in() > len(args) else fn(*args)


@dataclass(frozen=True)
class Flow:
    """A mode of a system: its flow map and the jump map applied on entering it."""

    mode: Mode | None
    f: ca.Function  # (x, u) -> xdot
    g: ca.Function  # x^- -> x^+
    extra: ca.Function  # (x, u) -> constraint torques lam (n_c) or empty


class System(ConstantStates):
    """Base class: subclasses set the symbols and expressions in ``__init__`` and call ``_finish``."""

    kind: ActuatorKind
    x: ca.SX
    u: ca.SX
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]

    def __init__(self, chain: ChainParams | SpatialChainParams, design: DesignSpace | None = None, *,
                 motor_lag: float = 0.0, uncertain: bool = False):
        expect("chain", chain, (ChainParams, SpatialChainParams),
               "a ChainParams (bistiff.paper_chain(), or ChainParams(links=...)) or a SpatialChainParams")
        expect("design", design, (DesignSpace, type(None)), "a DesignSpace or None")
        if uncertain and design is not None:
            raise ValueError("uncertain = true with a design: a model has design states or error states, not both")
        self.chain_params = chain
        self.n = chain.n
        self.uncertain = bool(uncertain)
        links = ca.vertcat(*(self._error(k) for k in ("mass", "inertia", "com"))) if uncertain else None
        self.chain: Chain | SpatialChain = Chain(chain, links) if isinstance(chain, ChainParams) else \
            SpatialChain(chain, links)
        self.design = design
        self.design_parameters: tuple[DesignParameter, ...] = ()
        if isinstance(motor_lag, bool) or not isinstance(motor_lag, (int, float)) or not 0 <= motor_lag <= 1:
            raise ValueError(f"motor_lag = {motor_lag!r}: must be a number of seconds in [0, 1]")
        self.motor_lag = float(motor_lag)

    def _motor_states(self, u: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
        """(omega, dtheta, omega's rate) for the motor velocity input ``u`` (n,).

        Without a motor lag the motors are ideal velocity sources: dtheta = u, no state. With ``motor_lag`` tau
        > 0 the motor velocity is a state omega following its command u by d omega / dt = (u - omega) / tau
        (the first-order lag of ``Controls(lag=...)`` as a state: an optimiser then plans the commands of a
        lagged motor), kept by every jump; it sits before the design states.
        """
        if self.motor_lag == 0:
            return ca.SX(0, 1), u, ca.SX(0, 1)
        omega = ca.SX.sym("omega", self.n)
        return omega, omega, (u - omega) / self.motor_lag

    def lag_names(self) -> tuple[str, ...]:
        """Names of the motor-velocity states (``omega1, ...``; none without a motor lag)."""
        return tuple(f"omega{i + 1}" for i in range(self.n)) if self.motor_lag > 0 else ()

    def lag_slice(self) -> slice:
        """Where the motor-velocity states sit in x (just before the design states; empty without a lag)."""
        end = self.design_slice().start
        return slice(end - len(self.lag_names()), end)

    def with_motor_velocity(self, x: ArrayLike, omega: ArrayLike) -> np.ndarray:
        """A state of the same system without the lag (its design states last) with the motor velocities inserted.

        ``x`` without a motor lag is returned as is (``omega`` unused).
        """
        x = np.asarray(x, float).ravel()
        if self.motor_lag == 0:
            return x.copy()
        sl = self.lag_slice()
        w = np.asarray(omega, float).ravel()
        if x.size != self.nx - self.n or w.size != self.n:
            raise ValueError(f"with_motor_velocity: a state of {self.nx - self.n} values and {self.n} motor "
                             f"velocities, not {x.size} and {w.size}")
        return np.concatenate([x[:sl.start], w, x[sl.start:]])

    def without_motor_velocity(self, x: ArrayLike) -> np.ndarray:
        """A state of this system with its motor velocities removed (``with_motor_velocity``'s inverse)."""
        x = np.asarray(x, float).ravel()
        sl = self.lag_slice()
        return np.concatenate([x[:sl.start], x[sl.stop:]])

    @property
    def spatial(self) -> bool:
        """Whether the chain is spatial (a URDF arm: 3-D TCP, z up) rather than planar (2-D, y up)."""
        return isinstance(self.chain_params, SpatialChainParams)

    @property
    def gravity(self) -> float:
        """The magnitude of gravity (m/s^2)."""
        g = self.chain_params.gravity
        return float(np.linalg.norm(g)) if isinstance(g, tuple) else float(g)

    def gravity_torques(self, q: ArrayLike) -> np.ndarray:
        """g(q) = h(q, 0): the torque each joint needs to hold the chain at rest at q (Nm)."""
        e = [np.zeros(self.chain.parameters.numel())] if self.uncertain else []  # the nominal model's
        return np.asarray(self.chain.h(np.asarray(q, float), np.zeros(self.n), *e), float).ravel()

    # --- to be provided by subclasses -----------------------------------------------------------
    def link_motion(self) -> tuple[ca.SX, ca.SX]:
        """Link angles and rates as expressions in (x, u)."""
        raise NotImplementedError

    def spring_terms(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """(spring_kinetic, spring_potential per joint, P_out per joint, dE_s per joint) in (x, u)."""
        raise NotImplementedError

    @property
    def has_spring(self) -> bool:
        """Whether an elastic element sits between motor and link (every actuator but the rigid chain)."""
        return getattr(self, "spring_torque", None) is not None

    @property
    def has_clutches(self) -> bool:
        """Whether the system has clutches whose torques it measures (the BSA)."""
        return False

    def measures(self, mode: Any = None) -> dict[str, ca.Function]:
        """What the system measures in a mode, per limit kind: ``(x, u) -> values`` (n,) that a limit bounds.

        Every system: ``link_speed`` (dq); with a spring (``spring_torque`` set): ``spring_torque`` and
        ``spring_energy`` (the potential per joint). Systems with clutches add their clutch torques
        (``BsaSystem.measures``). Built once per mode and kept with the system.
        """
        cache = self.cache("measures")
        if mode not in cache:
            cache[mode] = self._measures(mode)
        return cache[mode]

    def flow_parameters(self) -> tuple[float, ...]:
        """The values of the symbolic parameters this system's flows take after (x, u).

        None for the physical systems. A system whose flows take some (``SmoothFriction``'s smoothing width)
        shares its flows and its transcriptions with its copies at other values: they are NLP parameters.
        """
        return ()

    def _measures(self, mode: Any) -> dict[str, ca.Function]:
        _, dq = self.link_motion()
        out = {"link_speed": ca.Function("link_speed", [self.x, self.u], [dq])}
        spring = getattr(self, "spring_torque", None)  # set by the systems with a spring
        if spring is not None:
            out["spring_torque"] = ca.Function("spring_torque", [self.x, self.u], [spring])
            out["spring_energy"] = ca.Function("spring_energy", [self.x, self.u], [self.spring_terms()[1]])
        return out

    def _motor_power_expr(self) -> ca.SX:
        raise NotImplementedError

    def _build_flow(self, mode: Mode | None) -> Flow:
        """The Flow of one mode (``None`` for systems without clutches); called once per mode, on first use."""
        raise NotImplementedError

    hybrid: bool = False  # whether the system has clutch modes (a BSA) or a single flow
    design: DesignSpace | None = None  # what the optimiser may choose of the actuator (``_designed``)
    design_parameters: tuple[DesignParameter, ...] = ()

    # --- shared ----------------------------------------------------------------------------------
    def cache(self, name: str) -> dict:
        """A dict of things built for this system (NLPs, numeric functions), kept with it and freed with it.

        A module-level WeakKeyDictionary keyed by the system cannot do this: its values (a transcription
        holds its system) keep the keys alive, and a sweep over many designs grew by gigabytes.
        """
        _CACHED.add(self)
        return self.__dict__.setdefault("_caches", {}).setdefault(name, {})


    @property
    def nx(self) -> int:
        """Number of states."""
        return self.x.shape[0]

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return self.u.shape[0]

    def index(self, name: str) -> int:
        """Position of a state by name (``system.index("q2")``); KeyError names the states."""
        try:
            return self.state_names.index(name)
        except ValueError:
            raise KeyError(f"no state {name!r}; states are {', '.join(self.state_names)}") from None

    def input_index(self, name: str) -> int:
        """Position of an input by name (``system.input_index("dtheta1")``)."""
        try:
            return self.input_names.index(name)
        except ValueError:
            raise KeyError(f"no input {name!r}; inputs are {', '.join(self.input_names)}") from None

    @property
    def modes(self) -> tuple[Mode | None, ...]:
        """The system's modes (``(None,)`` without clutches; 2^n of them for a BSA, so enumerate with care)."""
        return all_modes(self.n) if self.hybrid else (None,)

    @cached_property
    def _flow_cache(self) -> dict[Mode | None, Flow]:
        return {}

    def flow(self, mode: Mode | str | None = None) -> Flow:
        """The Flow of a mode (by Mode or name); systems without clutches take None.

        Each mode's functions are built on first use and kept: a chain of n BSA joints has 2^n modes, of
        which a problem uses a handful.
        """
        if isinstance(mode, str):
            mode = Mode.parse(mode, self.n)
        valid = isinstance(mode, Mode) and mode.n == self.n if self.hybrid else mode is None
        if not valid:
            raise ValueError(f"mode {mode}: not a mode of the {self.kind} system")
        cache = self._flow_cache
        if mode not in cache:
            cache[mode] = self._build_flow(mode)
        return cache[mode]

    @cached_property
    def energy_names(self) -> tuple[str, ...]:
        """Names of the ``energy`` outputs, in order."""
        return ("link_kinetic", "spring_kinetic", "gravity_potential") + tuple(
            f"spring_potential_{i + 1}" for i in range(self.n))

    @cached_property
    def energy(self) -> ca.Function:
        """``(x, u) -> E`` (n + 3,): link kinetic, spring kinetic, gravity potential, spring potentials (J)."""
        q, dq = self.link_motion()
        e_kin, e_grav = self.chain.energy(q, dq, *([self.chain.parameters] if self.uncertain else []))
        s_kin, s_pot, _, _ = self.spring_terms()
        return sx_function("energy", [self.x, self.u], [ca.vertcat(e_kin, s_kin, e_grav, s_pot)],
                           ["x", "u"], ["E"])

    def total_energy(self, x: ArrayLike, u: ArrayLike | None = None) -> float:
        """Total mechanical energy (J) at a numeric state."""
        return float(ca.sum1(self.energy(x, self._u0() if u is None else u)))

    @cached_property
    def motor_power(self) -> ca.Function:
        """``(x, u) -> P`` (n,): power each actuator's motor(s) put into the system (W)."""
        return sx_function("motor_power", [self.x, self.u], [self._motor_power_expr()], ["x", "u"], ["P"])

    @cached_property
    def spring_power(self) -> ca.Function:
        """``(x, u) -> (P_out, dE_s, P_in)``, each (n,): spring output power, stored-energy rate, input (W)."""
        _, _, p_out, des = self.spring_terms()
        return sx_function("spring_power", [self.x, self.u], [p_out, des, p_out + des],
                           ["x", "u"], ["P_out", "dE_s", "P_in"])

    @cached_property
    def tcp(self) -> ca.Function:
        """``(x, u) -> (p, v, speed)``: TCP position (m), velocity (m/s) and speed (m/s); 2-D planar, 3-D spatial."""
        q, dq = self.link_motion()
        p, _ = self.chain.tcp(q)
        v, speed = self.chain.tcp_velocity(q, dq)
        return sx_function("tcp", [self.x, self.u], [p, v, speed], ["x", "u"], ["p", "v", "speed"])

    @cached_property
    def link_angles(self) -> ca.Function:
        """``(x, u) -> (q (n,), dq (n,))``: link angles (rad) and rates (rad/s)."""
        q, dq = self.link_motion()
        return sx_function("link_angles", [self.x, self.u], [q, dq], ["x", "u"], ["q", "dq"])

    def tcp_speed(self, x: ArrayLike, u: ArrayLike | None = None) -> float:
        """TCP speed (m/s) at a numeric state (and input, for systems whose link rates are inputs)."""
        return float(self.tcp(x=x, u=self._u0() if u is None else u)["speed"])

    def _u0(self) -> np.ndarray:
        return np.zeros(self.nu)

    def rest_state(self) -> np.ndarray:
        """At rest, springs relaxed, hanging straight down (the design states at the actuator's values)."""
        x = np.zeros(self.nx)
        lo, hi = self.state_bounds()
        sl = self.design_slice()
        nominal = np.log([v for p in self.design_parameters for v in p.nominal])
        x[sl] = np.clip(nominal, lo[sl], hi[sl])
        return x

    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper input bounds, each (nu,)."""
        raise NotImplementedError

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper state bounds, each (nx,) (infinite where unbounded; the design states' bounds)."""
        lo, hi = np.full(self.nx, -np.inf), np.full(self.nx, np.inf)
        sl = self.design_slice()
        # an error state: a relative error, the parameter between 0.1 and 10 times its model's value
        lo[sl] = [np.log(p.bounds[0]) for p in self.design_parameters for _ in range(self.n)] + \
            [-0.9] * (len(self._errors) * self.n)
        hi[sl] = [np.log(p.bounds[1]) for p in self.design_parameters for _ in range(self.n)] + \
            [9.0] * (len(self._errors) * self.n)
        return lo, hi

    def free_initial_states(self) -> tuple[int, ...]:
        """Indices of initial-state components that the optimiser may choose (VSA: the stiffness; a design).

        Not an uncertain model's error states: they are the problem's (its x0, e.g. an estimate), pinned.
        """
        return tuple(range(self.nx)[self.design_slice()])[:len(self.design_parameters) * self.n]

    def describe(self) -> dict:
        """Parameters, for provenance."""
        from bistiff.params import as_dict

        out: dict[str, Any] = {"kind": self.kind, "chain": as_dict(self.chain_params)}
        if self.motor_lag > 0:
            out["motor_lag"] = self.motor_lag
        if self.uncertain:
            out["error_states"] = list(self.error_keys)
        return out if self.design is None else {**out, "design": as_dict(self.design)}

    def with_motor_lag(self, tau: float) -> System:
        """The same system whose motors follow their commands through a first-order lag ``tau`` (s) as a state.

        BSA and SEA (velocity-source motors); ``tau`` = 0 is the system without the lag.
        """
        params = getattr(self, "params", None)
        if self.kind not in (ActuatorKind.BSA, ActuatorKind.SEA) or params is None:
            raise ValueError(f"motor_lag: the {self.kind} system has no motor-lag state (BSA and SEA only)")
        build: Any = type(self)  # BsaSystem / SeaSystem: (chain, params, design, *, motor_lag[, uncertain])
        return build(self.chain_params, params, self.design, motor_lag=tau,
                     **({"uncertain": True} if self.uncertain else {}))
